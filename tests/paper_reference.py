"""Access to the shared hand-written reference model (../shared/reference/digital_cylinder.py)
and the paper's experiment rows, for the tests and the benchmark.  Nothing here is copied from
shared/: the module is imported from where CI puts it.

A clone without ``../shared`` imports this module fine; only the functions that need the shared
model (:func:`reference_module`, :func:`reference_params`, :func:`reference_trace`) skip, with
:data:`MISSING` as the reason.  The analytic hold opening comes from the project's own
hand-written model (``cylinder_model.py``), which needs nothing outside the repository."""

from __future__ import annotations

import functools
import importlib.util
import math
from pathlib import Path

import cylinder_model
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
FIG11 = ROOT / "diagrams" / "fig11_signal_feedback.yaml"
REFERENCE = SHARED / "reference" / "digital_cylinder.py"
HAVE_REFERENCE = REFERENCE.is_file()
MISSING = (
    "../shared/reference/digital_cylinder.py not found: the comparison with the shared reference "
    "model is skipped; tests/cylinder_model.py covers the same physics"
)

#: the paper's experiments (paper.md section 5): row -> (supply, load pressure, pulse frequency)
EXPERIMENTS = {
    "A1": ("5 MPa", "3 MPa", "400 Hz"),
    "A2": ("7 MPa", "3 MPa", "400 Hz"),
    "A3": ("9 MPa", "3 MPa", "400 Hz"),
    "B1": ("9 MPa", "3 MPa", "400 Hz"),
    "B2": ("9 MPa", "5 MPa", "400 Hz"),
    "B3": ("9 MPa", "7 MPa", "400 Hz"),
    "C1": ("5 MPa", "3 MPa", "200 Hz"),
    "C2": ("5 MPa", "3 MPa", "400 Hz"),
    "C3": ("5 MPa", "3 MPa", "600 Hz"),
}


def _si(text: str) -> float:
    value, unit = text.split()
    return float(value) * {"MPa": 1e6, "Hz": 1.0}[unit]


def reference_module():
    """The shared reference module; ``pytest.skip(MISSING)`` when ../shared is not there."""
    if not HAVE_REFERENCE:
        pytest.skip(MISSING)
    return _load_reference()


@functools.cache
def _load_reference():
    path = REFERENCE
    spec = importlib.util.spec_from_file_location("digital_cylinder", path)
    if spec is None or spec.loader is None:
        raise FileNotFoundError(f"{path}: the shared reference model cannot be loaded")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def reference_params(ps: str, pl: str, f: str, form: str) -> dict:
    return reference_module().default_params(
        ps=_si(ps), pL=_si(pl), f=_si(f), staircase=(form == "staircase")
    )


@functools.cache
def reference_trace(
    ps: str, pl: str, f: str, form: str, method: str = "LSODA", rtol: float = 1e-8
) -> tuple[np.ndarray, np.ndarray]:
    """(t, x_p) of the reference on its 0.1 ms grid (what ``digital_cylinder.py --trace`` saves)."""
    dc = reference_module()
    p = reference_params(ps, pl, f, form)
    grid = np.round(np.arange(0.0, p["t2"] + 5e-5, 1e-4), 10)
    r = dc.simulate(p, method=method, rtol=rtol, grid=grid, keep=False)
    return grid, r["grid_y"][0]


def hold_opening(ps: str, pl: str, f: str = "400 Hz") -> float:
    """The analytic steady opening of benchmark.md, (x^2 + c^2)/c^2 = p1/(ps - p1), from the
    hand-written model with fig11's parameter values (no ../shared needed)."""
    p, _ = cylinder_model.from_diagram(FIG11, overrides(ps, pl, f, "ramp"))
    return cylinder_model.hold_opening(p)


def overrides(ps: str, pl: str, f: str, form: str) -> dict[str, str]:
    return {"ps": ps, "pL": pl, "f": f, "form": form}


def unique_rows() -> dict[tuple[str, str, str], list[str]]:
    """Distinct parameter sets with the rows that use them (A3 = B1, A1 = C2)."""
    out: dict[tuple[str, str, str], list[str]] = {}
    for row, values in EXPERIMENTS.items():
        out.setdefault(values, []).append(row)
    return out


def on_grid(t: np.ndarray, x: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Samples of a trace at the grid instants (which the trace contains exactly)."""
    idx = np.searchsorted(t, grid - 1e-12)
    assert np.all(np.abs(t[idx] - grid) < 1e-9), "trace does not contain the grid"
    return x[idx]


def hold_times(f_hz: float, t0: float = 0.05, pulses: int = 240) -> tuple[float, float]:
    """End of the extension hold (t1) and of the retraction hold (t2), as benchmark.md."""
    ramp = pulses / f_hz
    t1 = max(1.0, t0 + ramp + 0.35)
    return t1, max(2.0, t1 + ramp + 0.40)


assert math.isclose(hold_times(200.0)[0], 1.6)
