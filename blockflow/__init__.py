"""blockflow: AMESim-style block diagrams (YAML) -> causality-checked, scheduled model -> trace.

import blockflow
trace = blockflow.run("diagrams/fig11_signal_feedback.yaml", {"ps": "7 MPa"})
trace["piston.x"], trace.units["piston.x"]
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .errors import BlockDefinitionError, BlockflowError, DiagramError, SimulationError
from .trace import MAX_TRACE_VALUES, Trace, check_trace_size  # the standard library only

if TYPE_CHECKING:
    from pathlib import Path

    from .block import Block, In, Internal, Mode, Out, Param, Port, State
    from .diagram import Diagram, diagram_from_text, load_diagram
    from .model import Model, compile_diagram
    from .solve import simulate

#: public names loaded on first use (``import blockflow`` and the CLI start without numpy, scipy,
#: pint, networkx, yaml: tests/test_lazy_imports.py): name -> the submodule that defines it
_LAZY = {
    **dict.fromkeys(("Block", "In", "Internal", "Mode", "Out", "Param", "Port", "State"), "block"),
    **dict.fromkeys(("Diagram", "diagram_from_text", "load_diagram"), "diagram"),
    **dict.fromkeys(("Model", "compile_diagram"), "model"),
    "simulate": "solve",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__version__ = "0.1.0"

__all__ = [
    "Block",
    "BlockDefinitionError",
    "BlockflowError",
    "Diagram",
    "DiagramError",
    "In",
    "Internal",
    "Mode",
    "Model",
    "Out",
    "Param",
    "Port",
    "SimulationError",
    "State",
    "Trace",
    "compile_diagram",
    "diagram_from_text",
    "load_diagram",
    "run",
    "simulate",
]


def run(
    diagram: str | Path | Diagram,
    overrides: dict[str, str] | None = None,
    *,
    max_values: float | None = MAX_TRACE_VALUES,
    backend: str | None = None,
) -> Trace:
    """Load (if a path), compile and simulate a diagram with its own experiment.

    A run whose trace would hold more than ``max_values`` values (samples x recorded variables;
    default ``blockflow.trace.MAX_TRACE_VALUES``, None: no limit) is refused before it starts.
    ``backend``: ``auto``, ``python`` or ``compiled`` (see ``blockflow.solve.simulate``)."""
    from .compiled.backend import python_bodies
    from .diagram import Diagram, load_diagram
    from .model import compile_diagram
    from .solve import simulate

    d = diagram if isinstance(diagram, Diagram) else load_diagram(diagram, overrides)
    model = compile_diagram(d, inline=python_bodies(d.experiment, backend))
    check_trace_size(model, max_values)
    return simulate(model, backend=backend)
