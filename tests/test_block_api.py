"""The block API for authors: parameter groups and base classes (blockflow/block.py,
blockflow/contract.py).

Blocks defined here are registered only inside the test that runs them.  Every run is checked
against a closed form on both backends; the refusals name what is wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockflow
from blockflow.block import Block, Group, In, Out, Param, Port, State
from blockflow.errors import BlockDefinitionError
from blockflow.registry import block_type

LAG = Group(
    "lag",
    "gain and time constant of the lag",
    (
        Param("k", "", 1.0, "static gain"),
        Param("tau", "s", 1.0, "time constant", gt=0.0),
        Param("law", "", "plain", "plain or doubled gain", kind="choice", choices=("plain", "x2")),
    ),
)


def _gain(lag) -> float:
    """A helper that receives the group itself."""
    return 2.0 * lag.k if lag.law == 1.0 else lag.k


class GroupLag(Block):
    """First-order lag whose parameters arrive as one group.

    AMESim: none (a test block).

    Equations
    ---------
    dx/dt = (K u - x) / tau,  K = k (law plain) or 2 k (law x2),  y = x + offset

    Sign convention
    ---------------
    None (signals).

    Assumptions
    -----------
    Linear.
    """

    code = "ZZTGROUP"
    description = "test: a lag with a parameter group"
    ports = (
        Port(1, "in", "signal", "input", value=In("u", "input")),
        Port(2, "out", "signal", "output", value=Out("y", "output")),
    )
    params = (LAG, Param("offset", "", 0.0, "added to the output"))
    states = (State("x", "", "lag state"),)

    @staticmethod
    def outputs(t, u, x, lag, offset):
        return (x + offset,)

    @staticmethod
    def derivatives(t, u, x, lag, offset):
        return ((_gain(lag) * u - x) / lag.tau,)


class SourceBase(Block):
    """A base that declares the port, a parameter and the function; its blocks only name
    themselves."""

    abstract = True
    ports = (Port(1, "out", "signal", "output", value=Out("y", "the level")),)
    params = (Param("level", "", 2.0, "output level"),)

    @staticmethod
    def outputs(t, level):
        return (level,)


class InheritedSource(SourceBase):
    """Constant source with everything inherited but its name.

    AMESim: none (a test block).

    Equations
    ---------
    y = level

    Sign convention
    ---------------
    None.

    Assumptions
    -----------
    None.
    """

    code = "ZZTINHERIT"
    description = "test: a source whose port, parameter and outputs are its base's"


DIAGRAM = """\
blockflow: 1
name: group_api
blocks:
  src: {type: ZZTINHERIT, params: {level: 3}}
  lag: {type: ZZTGROUP, params: {k: 0.5, tau: 20 ms, law: LAW, offset: 0.25}}
connections:
  - src.out -> lag.in
experiment: {t_end: 0.1 s, print_interval: 1 ms, rtol: 1e-10}
"""


@pytest.fixture
def registered():
    extra = blockflow.registry._EXTRA
    extra["ZZTGROUP"], extra["ZZTINHERIT"] = GroupLag, InheritedSource
    blockflow.registry.registry.cache_clear()
    yield
    del extra["ZZTGROUP"], extra["ZZTINHERIT"]
    blockflow.registry.registry.cache_clear()


def test_a_group_is_flat_in_the_declarations_and_one_argument_of_the_functions():
    assert [p.name for p in GroupLag.params] == ["k", "tau", "law", "offset"]
    assert GroupLag.argument_names() == ["t", "u", "x", "lag", "offset"]
    args = GroupLag.param_args({"k": 0.5, "tau": 0.02, "law": 1.0, "offset": 0.25})
    assert args[0].k == 0.5 and args[0].tau == 0.02 and args[0].law == 1.0 and args[1] == 0.25
    assert GroupLag.derivatives(0.0, 3.0, 0.0, *args) == ((2 * 0.5 * 3.0) / 0.02,)
    # the named tuple is importable by name (the compiled module imports it)
    assert type(args[0]).__qualname__ == "GroupLag._lag_group"
    assert GroupLag._lag_group is type(args[0])  # noqa: SLF001


@pytest.mark.parametrize("law, gain", [("plain", 0.5), ("x2", 1.0)])
@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_a_block_with_a_group_and_an_inherited_block_run_on_both_backends(
    registered, backend, law, gain
):
    """y = K level (1 - exp(-t/tau)) + offset, K = k or 2 k as the choice says."""
    if backend == "compiled":
        pytest.importorskip("numba")
    d = blockflow.diagram_from_text(DIAGRAM.replace("LAW", law), "group_api.yaml")
    tr = blockflow.simulate(blockflow.compile_diagram(d), backend=backend)
    exact = gain * 3.0 * (1.0 - np.exp(-tr.t / 0.02)) + 0.25
    assert tr["src.y"][0] == 3.0  # the inherited outputs
    err = float(np.max(np.abs(tr["lag.y"] - exact)))
    print(backend, law, err)
    assert err < 1e-7, err


def test_the_python_backend_folds_a_group_into_literals(registered):
    d = blockflow.diagram_from_text(DIAGRAM.replace("LAW", "x2"), "group_api.yaml")
    model = blockflow.compile_diagram(d)
    rhs = next(f for f in model.source.split("\n\n") if f.startswith("def rhs("))
    assert "lag.k" not in rhs and "P_lag_lag" not in rhs and "_gain(" not in rhs
    assert "= 2.0 * 0.5\n" in rhs and "/ 0.02\n" in rhs  # the law's branch and tau, written in


def test_the_library_shares_code_through_base_classes():
    """The four lands are one base's, the jacks another's, MECMAS21 is MAS005 with other
    defaults; the spool land functions take the 14 land parameters as one argument."""
    lands = [block_type(c) for c in ("BAO011", "BAO012", "BRO011", "BRO012")]
    base = lands[0].__mro__[1]
    assert base.__name__ == "SpoolLandBase" and all(issubclass(c, base) for c in lands)
    assert all(c.argument_names()[-1] == "land" for c in lands)
    assert len(lands[0].params) == 14
    mas005, mecmas21 = block_type("MAS005"), block_type("MECMAS21")
    assert issubclass(mecmas21, mas005) and mecmas21.outputs is mas005.outputs
    assert mecmas21.param("m").default == 0.02 and mas005.param("m").default == 1.0
    assert block_type("HJ000").__mro__[1] is block_type("HJ020").__mro__[1]
    assert block_type("RSENANG").__mro__[1] is block_type("RSENSPD").__mro__[1]


# ---- refusals --------------------------------------------------------------------------------


def _define(base: type, **attrs) -> type:
    doc = "Test.\n\nAMESim: none.\n\nEquations\n---------\ny\n\n"
    doc += "Sign convention\n---------------\nNone."
    body = {"__doc__": doc, "code": "ZZTBAD", "description": "test", **attrs}
    return type("Bad", (base,), body)


def test_a_subclass_that_adds_a_port_without_its_functions_is_refused():
    with pytest.raises(BlockDefinitionError) as info:
        _define(
            SourceBase,
            ports=SourceBase.ports + (Port(2, "in", "signal", "extra", value=In("u", "extra")),),
        )
    message = str(info.value)
    assert "outputs() (inherited from SourceBase) arguments must be (t, u, level)" in message
    assert "got (t, level)" in message


def test_a_subclass_with_a_parameter_its_inherited_functions_lack_is_refused():
    with pytest.raises(
        BlockDefinitionError, match=r"inherited from SourceBase.*\(t, level, gain\)"
    ):
        _define(SourceBase, params=SourceBase.params + (Param("gain", "", 1.0, "a gain"),))


def test_group_mistakes_are_refused_when_the_class_is_defined():
    vec = Param("w", "", (1.0,), "a vector", kind="vector")
    bad = Group("g", "", (vec,))

    with pytest.raises(BlockDefinitionError) as info:
        _define(
            Block,
            ports=(Port(1, "out", "signal", "y", value=Out("y", "y")),),
            params=(bad, Param("g", "", 1.0, "clashes with the group")),
            outputs=staticmethod(lambda t, g, g2: (0.0,)),
        )
    message = str(info.value)
    assert "group 'g': parameter 'w' is a vector; a group holds scalar and choice" in message
    assert "hint: declare 'w' in params beside the group" in message
    assert "group 'g' lacks a description" in message
    assert "names must be unique" in message and "'g'" in message
    with pytest.raises(BlockDefinitionError, match="neither a Param nor a Group"):
        _define(
            Block,
            ports=(Port(1, "out", "signal", "y", value=Out("y", "y")),),
            params=("k",),
            outputs=staticmethod(lambda t: (0.0,)),
        )


def test_an_abstract_base_with_a_broken_group_is_refused_too():
    with pytest.raises(BlockDefinitionError, match="group 'empty' has no parameters"):
        type("Base", (Block,), {"abstract": True, "params": (Group("empty", "nothing", ()),)})
    assert math.isfinite(GroupLag.param("tau").gt)  # the module's own classes were accepted


def test_a_subclass_that_flattens_its_bases_group_is_told_to_extend_declared_params():
    class GroupBase(Block):
        abstract = True
        ports = (Port(1, "out", "signal", "output", value=Out("y", "the level")),)
        params = (LAG,)

        @staticmethod
        def outputs(t, lag):
            return (lag.k,)

    extra = Param("gain", "", 1.0, "a gain")
    with pytest.raises(BlockDefinitionError) as info:
        _define(GroupBase, params=GroupBase.params + (extra,))
    message = str(info.value)
    assert "arguments must be (t, k, tau, law, gain); got (t, lag)" in message
    assert "hint: 'lag' is " in message and "GroupBase.declared_params() to keep it" in message
    ok = _define(
        GroupBase,
        params=GroupBase.declared_params() + (extra,),
        outputs=staticmethod(lambda t, lag, gain: (gain * lag.k,)),
    )
    assert ok.argument_names() == ["t", "lag", "gain"] and ok.declared_params()[0] is LAG
