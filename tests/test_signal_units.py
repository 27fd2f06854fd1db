"""Units of signals: inferred from their sources through the signal blocks, checked where
signals meet (issue 9: "signals have no units", "CONS00 k: 5 MPa feeding a force source
passes")."""

from __future__ import annotations

from pathlib import Path

import pytest

import blockflow
from blockflow.diagram import diagram_from_text, load_diagram
from blockflow.errors import DiagramError
from blockflow.registry import registry
from blockflow.signal_units import FREE, evaluate
from blockflow.units import parse_rule
from blockflow.units import registry as units

ROOT = Path(__file__).resolve().parents[1]
FIG11 = ROOT / "diagrams" / "fig11_signal_feedback.yaml"


def _diagram(blocks: str, connections: str, params: str = "{}") -> str:
    return f"""\
blockflow: 1
parameters: {params}
blocks:
{blocks}
connections:
{connections}
experiment: {{t_end: 0.01 s, print_interval: 1 ms}}
"""


# a force source on a free mass: the smallest plant a force signal can drive
FORCE_PLANT = """\
  load: {type: FORC}
  body: {type: MAS002, params: {m: 1 kg}}
  free_end: {type: F000}
"""
FORCE_WIRES = """\
  - load.p2 -> body.p1
  - body.p2 -> free_end.p1
"""


def _units(text: str) -> dict[tuple[str, str], str]:
    return diagram_from_text(text, "s.yaml").signal_units


def _problem(text: str):
    with pytest.raises(DiagramError) as info:
        diagram_from_text(text, "s.yaml")
    (p,) = info.value.problems
    return p


def test_fig11_signals_carry_their_units():
    d = load_diagram(FIG11)
    # x_m = lead/(2 pi) [m per rad] * theta [rad]; x_f = sigma [1] * x_p [m]; x_v = x_m - x_f
    assert d.unit_of("command", "y") == "m" and d.unit_of("feedback", "y") == "m"
    assert d.unit_of("error", "y") == "m" and d.unit_of("limit", "y") == "m"
    assert d.unit_of("load_value", "y") == "N"  # k: F_load = pL * pi/4 * dL**2
    assert d.unit_of("motor", "theta") == "rad"


def test_every_recorded_variable_has_a_unit_in_the_trace_and_csv(tmp_path):
    tr = blockflow.run(FIG11, {"experiment.t_end": "0.02 s"})
    assert tr.units["command.y"] == "m" and tr.units["error.y"] == "m"
    assert tr.units["pa.q"] == "m³/s" and tr.units["cap.p"] == "Pa"
    assert all(tr.units[n] for n in tr.names)
    tr.to_csv(tmp_path / "r.csv")
    header = (tmp_path / "r.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "command.y [m]" in header and "error.y [m]" in header and "pa.q [m³/s]" in header


def test_a_pressure_into_a_force_source_is_a_located_error():
    text = _diagram(
        "  src: {type: CONS00, params: {k: 5 MPa}}\n" + FORCE_PLANT,
        "  - src.out -> load.in\n" + FORCE_WIRES,
    )
    p = _problem(text)
    assert p.code == "signal.dimension-mismatch" and p.location.line == 10  # the connection
    assert "is in N" in p.message and "src.y is in Pa" in p.message


def test_a_plain_number_fits_a_typed_input_and_takes_its_unit(tmp_path):
    text = _diagram(
        "  src: {type: CONS00, params: {k: 5000}}\n" + FORCE_PLANT,
        "  - src.out -> load.in\n" + FORCE_WIRES,
    )
    assert _units(text)[("src", "y")] == "N"
    path = tmp_path / "f.yaml"
    path.write_text(text)
    # 5000 N on 1 kg for 10 ms (the sign is the mass's port-1 convention)
    assert abs(blockflow.run(path).final("body.v")) == pytest.approx(5000 * 0.01, rel=1e-6)


def test_adding_metres_and_pascals_at_a_junction_is_a_located_error():
    text = _diagram(
        "  a: {type: CONS00, params: {k: 2 mm}}\n"
        "  b: {type: CONS00, params: {k: 3 bar}}\n"
        '  sum: {type: JUN3M, params: {signs: "+-+"}}\n',
        "  - a.out -> sum.in1\n  - b.out -> sum.in2\n",
    )
    p = _problem(text)
    assert p.code == "signal.dimension-mismatch" and p.location.line == 6  # the JUN3M block
    assert "u1 in m" in p.message and "u2 in Pa" in p.message
    assert "u1 comes from a.y" in p.hint and "u2 comes from b.y" in p.hint


def test_comparing_with_limits_of_another_dimension_is_an_error():
    text = _diagram(
        "  a: {type: CONS00, params: {k: 2 mm}}\n"
        "  lim: {type: SAT0, params: {lower: -1 bar, upper: 1 bar}}\n",
        "  - a.out -> lim.in\n",
    )
    p = _problem(text)
    assert "u in m" in p.message and "lower in Pa" in p.message


@pytest.mark.parametrize(
    ("blocks", "wires", "var", "unit"),
    [
        # a gain's unit times its input's: 2 mm/rad * rad
        (
            "  a: {type: CONS00, params: {k: 3 rad}}\n  g: {type: GA00, params: {k: 2 mm/rad}}\n",
            "  - a.out -> g.in\n",
            ("g", "y"),
            "m",
        ),
        # the integral of a velocity is a displacement; its state too
        (
            "  v: {type: CONS00, params: {k: 5 mm/s}}\n  x: {type: INT0}\n",
            "  - v.out -> x.in\n",
            ("x", "x"),
            "m",
        ),
        # LAG2's second state is the rate of its output
        (
            "  p: {type: CONS00, params: {k: 1 bar}}\n  f: {type: LAG2}\n",
            "  - p.out -> f.in\n",
            ("f", "dx"),
            "Pa/s",
        ),
        # a product of a pressure and an area is a force (spelt N, not kg*m/s**2)
        (
            "  p: {type: CONS00, params: {k: 1 bar}}\n  a: {type: CONS00, params: {k: 2 cm**2}}\n"
            "  f: {type: PROD0}\n",
            "  - p.out -> f.in1\n  - a.out -> f.in2\n",
            ("f", "y"),
            "N",
        ),
        # a plain number through an integrator stays a plain number
        (
            "  v: {type: CONS00, params: {k: 2}}\n  x: {type: INT0}\n",
            "  - v.out -> x.in\n",
            ("x", "y"),
            "1",
        ),
    ],
)
def test_units_follow_the_blocks(blocks, wires, var, unit):
    assert _units(_diagram(blocks, wires))[var] == unit


def test_an_explicit_unit_where_inference_cannot_decide():
    text = _diagram(
        "  a: {type: CONS00, params: {k: 2}}\n"
        "  f: {type: FX00, params: {expr: u**2}, unit: mm}\n"
        "  b: {type: CONS00, params: {k: 1 mm}}\n"
        '  sum: {type: JUN3M, params: {signs: "+++"}}\n',
        "  - a.out -> f.in\n  - f.out -> sum.in1\n  - b.out -> sum.in2\n",
    )
    assert _units(text)[("f", "y")] == "m" and _units(text)[("sum", "y")] == "m"
    wrong = text.replace("unit: mm", "unit: {y: Pa}")
    assert "u1 in Pa" in _problem(wrong).message


@pytest.mark.parametrize(
    ("unit", "message"),
    [("mmm", "unknown unit 'mmm'"), ("{z: m}", "not a signal output")],
)
def test_a_bad_explicit_unit_is_located(unit, message):
    text = _diagram(
        f"  a: {{type: CONS00, params: {{k: 2}}, unit: {unit}}}\n  l: {{type: LAG1}}\n",
        "  - a.out -> l.in\n",
    )
    p = _problem(text)
    assert p.code == "blocks.bad-unit" and p.location.line == 4 and message in p.message


def test_a_pressure_source_input_wants_pascals():
    text = _diagram(
        "  u: {type: CONS00, params: {k: 3 N}}\n"
        "  src: {type: PS001}\n  tank: {type: TK000}\n  orf: {type: OR000}\n",
        "  - u.out -> src.in\n  - src.p1 -> orf.p1\n  - orf.p2 -> tank.p1\n",
    )
    p = _problem(text)
    assert "is in Pa" in p.message and "u.y is in N" in p.message


def test_rule_evaluation_by_hand():
    u = units()
    names = {"k", "u", "y0"}
    look = {"k": u.Unit("m/rad"), "u": u.Unit("rad"), "y0": FREE}.__getitem__
    assert evaluate(parse_rule("k * u", names), look).dimensionality == u.Unit("m").dimensionality
    assert evaluate(parse_rule("same(k * u, y0)", names), look) == u.Unit("m")
    assert evaluate(parse_rule("u * s", names), {"u": FREE}.get) is FREE  # 's': a unit
    velocity = {"u": u.Unit("m/s")}.get
    assert evaluate(parse_rule("u * s", names), velocity) == u.Unit("m")


def test_every_signal_output_of_the_library_has_a_unit_source():
    """A signal output says where its unit comes from: a rule, a declared unit, or it is one
    whose unit only the diagram can give (FX00 expressions, TABLE0 columns)."""
    only_the_diagram = {("FX00", "y"), ("TABLE0", "y")}
    missing = []
    for code, cls in registry().items():
        if not cls.__module__.startswith("blockflow.libraries"):
            continue  # tests' own blocks
        for port, _, var in cls.output_vars():
            if port is None or port.domain != "signal":
                continue
            if var.unit is None and var.name not in cls.unit_rules:
                missing.append((code, var.name))
    assert sorted(set(missing) - only_the_diagram) == []
