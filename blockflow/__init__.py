"""blockflow: AMESim-style block diagrams (YAML) -> causality-checked, scheduled model -> trace.

import blockflow
trace = blockflow.run("diagrams/fig11_signal_feedback.yaml", {"ps": "7 MPa"})
trace["piston.x"], trace.units["piston.x"]
"""

from __future__ import annotations

from pathlib import Path

from .block import Block, In, Internal, Mode, Out, Param, Port, State
from .diagram import Diagram, diagram_from_text, load_diagram
from .errors import BlockDefinitionError, BlockflowError, DiagramError, SimulationError
from .model import Model, compile_diagram
from .solve import simulate
from .trace import MAX_TRACE_VALUES, Trace, check_trace_size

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
) -> Trace:
    """Load (if a path), compile and simulate a diagram with its own experiment.

    A run whose trace would hold more than ``max_values`` values (samples x recorded variables;
    default ``blockflow.trace.MAX_TRACE_VALUES``, None: no limit) is refused before it starts."""
    d = diagram if isinstance(diagram, Diagram) else load_diagram(diagram, overrides)
    model = compile_diagram(d)
    check_trace_size(model, max_values)
    return simulate(model)
