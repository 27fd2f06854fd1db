"""The quarter-car diagrams against AMESim's own results (``tests/data/amesim-quartercar``,
copied from shared's validation folder; its SOURCE.md names the origin), so these always run.

Each diagram in ``diagrams/quartercar/`` mirrors one AMESim run (blocks, parameters, port
orientations, print interval, tolerance).  The reference CSVs are AMESim's decoded ``.results``
files; every saved AMESim variable is mapped to the blockflow variable it names.

- ``free_euler``: AMESim ran fixed-step explicit Euler (h = 1 ms).  AMESim accumulates its time,
  so its print instants drift by one step after ~12 s; we record every step and compare each
  AMESim sample with our state after the same number of steps: bit for bit (measured 0.0;
  asserted to 1e-15 relative).
- variable-step runs: errors normalised by each signal's max |value| (over both runs), held to
  a tolerance per case and group (``TOL``, each ~2-5x what it measures today): mass states
  (and the spring quantities that are functions of them) 5e-6 .. 4e-5; XVLC01's velocity and
  what it drives algebraically (the force of the spring it feeds, the acceleration of the mass
  behind it) up to 1.2e-3 where the road moves smoothly: AMESim's own XVLC01 velocity carries
  ~1e-3 solver noise (stiff lag state); the inputs to round-off.
  Samples AMESim recorded at an input discontinuity (its accumulated print time lands within
  1e-9 s of the jump, on either side) are left out of every variable but the (continuous)
  mass states.

``python tests/test_quartercar_amesim.py`` prints the table of max errors.
"""

from __future__ import annotations

import gzip
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import blockflow

ROOT = Path(__file__).resolve().parents[1]
# AMESim's decoded results, copied into the repository (tests/data/amesim-quartercar/SOURCE.md)
REF = ROOT / "tests" / "data" / "amesim-quartercar"
DIAGRAMS = ROOT / "diagrams" / "quartercar"

CASES = {
    "1dof_sine": "8100769_Deel1_1dof_sine",
    "free": "b4b2525_Deel1_free",
    "free_euler": "HEAD_Deel1_free_euler",
    "sine": "b4b2525_Deel2_Sine",
    "sine_head": "HEAD_Deel2_Sine",
    "step": "b4b2525_Deel2_Step",
    "step_head": "HEAD_Deel2_Step",
    "random": "b4b2525_Deel2_Random",
}
VARIABLE_STEP = [c for c in CASES if c != "free_euler"]

# AMESim instance name -> block id in our diagrams (the 1-DOF model names its two differently)
INSTANCES = {
    "springdamper01": "suspension",
    "springdamper01_1": "tyre",
    "mass2port": "wheel",
    "mass1port": "body",
    "linearxvfromxcon": "road",
    "sinewave": "sine",
    "step": "step",
    "random": "random",
    "zerospeedsource": "ground",
}
INSTANCES_1DOF = {"springdamper01": "spring", "mass1port": "mass"}
VARIABLES = {
    "force1": "F1",
    "force2": "F2",
    "force": "Fs",
    "va": "v",
    "vb": "v2",
    "xb": "x2",
    "accel": "a",
    "output": "output",
    "out": "out",
    "random": "y",
    "vzero": "v",
}
# max normalised error per case and group; measured (python tests/test_quartercar_amesim.py):
TOL = {
    "1dof_sine": {"states": 5e-5, "springs": 1e-4, "driven": 2e-3, "inputs": 2e-12},
    # measured 1.5e-5, 2.2e-5, 1.2e-3, 4.7e-13
    "free": {"states": 1e-4, "springs": 1e-4, "inputs": 1e-15},  # 3.3e-5, 2.4e-5, 0
    "sine": {"states": 5e-5, "springs": 1e-4, "driven": 2e-3, "inputs": 1e-11},
    # measured 1.7e-5, 2.3e-5, 5.1e-4, 2.3e-12
    "sine_head": {"states": 5e-5, "springs": 1e-4, "driven": 2e-3, "inputs": 1e-11},
    # measured 1.7e-5, 2.5e-5, 4.1e-4, 2.3e-12
    "step": {"states": 1e-4, "springs": 1e-4, "driven": 2e-6, "inputs": 1e-15},
    # measured 3.7e-5, 3.1e-5, 3.3e-7, 0
    "step_head": {"states": 1e-4, "springs": 1e-4, "driven": 1e-6, "inputs": 1e-15},
    # measured 2.8e-5, 1.8e-5, 2.2e-7, 0
    "random": {"states": 5e-5, "springs": 2e-5, "driven": 2e-6, "inputs": 1e-15},
    # measured 1.0e-5, 5.0e-6, 3.9e-7, 0
}


@cache
def reference(case: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """AMESim's samples (a repeated final row dropped) by data_path."""
    path = REF / "results" / f"{CASES[case]}_amesim.csv.gz"
    with gzip.open(path, "rt") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    keep = np.concatenate(([True], np.diff(data[:, 0]) > 0))
    data = data[keep]
    return data[:, 0], {name: data[:, k] for k, name in enumerate(header) if k}


def ours(trace: blockflow.Trace, case: str, data_path: str) -> np.ndarray:
    """The blockflow variable an AMESim data_path names (port-2 acceleration is -a)."""
    var, inst = data_path.split("@")
    bid = (INSTANCES_1DOF if case == "1dof_sine" else {}).get(inst, INSTANCES[inst])
    if var == "azero":
        return np.zeros_like(trace.t)
    if var == "ab":
        return -trace[f"{bid}.a"]
    return trace[f"{bid}.{VARIABLES.get(var, var)}"]


def group(case: str, data_path: str) -> str:
    var, inst = data_path.split("@")
    if inst in ("mass1port", "mass2port") and var in ("v", "va", "vb", "x", "xb"):
        return "states"
    fed_by_road = "springdamper01" if case == "1dof_sine" else "springdamper01_1"
    mass_behind = "mass1port" if case == "1dof_sine" else "mass2port"
    if "road" in case_blocks(case) and (
        (inst == "linearxvfromxcon" and var == "v")
        or (inst == fed_by_road and var in ("force1", "force2"))
        or (inst == mass_behind and var in ("accel", "ab"))
    ):
        return "driven"
    if inst in ("linearxvfromxcon", "sinewave", "step", "random", "zerospeedsource"):
        return "inputs"
    return "springs"


def diagram(case: str, **overrides: str) -> blockflow.Diagram:
    return blockflow.load_diagram(DIAGRAMS / f"{case}.yaml", dict(overrides))


def test_the_random_road_is_amesims_recorded_road():
    """random.yaml replays diagrams/quartercar/data/random_road.csv: AMESim's own recorded
    SIGRAND0 output, bit for bit (the generator is not public)."""
    import csv
    import gzip

    x, y = diagram("random").instances["random"].params["table"]
    with gzip.open(REF / "results" / "b4b2525_Deel2_Random_amesim.csv.gz", "rt") as f:
        rows = list(csv.reader(f))
    cols = [rows[0].index("time"), rows[0].index("random@random")]
    amesim = np.array([[float(r[c]) for c in cols] for r in rows[1:]])
    assert np.array_equal(x, amesim[:, 0]) and np.array_equal(y, amesim[:, 1])


@cache
def case_blocks(case: str) -> tuple[str, ...]:
    return tuple(diagram(case).instances)


@cache
def run(case: str, **overrides: str) -> blockflow.Trace:
    return blockflow.run(diagram(case, **overrides))


def errors(case: str, trace: blockflow.Trace | None = None) -> dict[str, tuple[float, str]]:
    """Max normalised error per saved variable: {data_path: (error, group)}."""
    trace = trace or run(case)
    t_ref, ref = reference(case)
    k = np.rint(t_ref / 0.01).astype(int)
    np.testing.assert_allclose(trace.t[k], t_ref, atol=1e-9)
    model_events = blockflow.compile_diagram(diagram(case)).time_events
    at_jump = np.zeros(len(t_ref), bool)
    for te, _, _ in model_events:
        if te > t_ref[0]:  # a jump after the start: AMESim may log either side of it
            at_jump |= np.abs(t_ref - te) < 1e-9
    out = {}
    for name, a in ref.items():
        g = group(case, name)
        keep = ~at_jump if g != "states" else np.ones(len(t_ref), bool)
        b = ours(trace, case, name)[k]
        # the signal's size from both runs, all samples: AMESim may have logged a velocity
        # pulse on the pre-jump side (HEAD step), leaving only its solver noise elsewhere
        scale = max(float(np.max(np.abs(a))), float(np.max(np.abs(b)))) or 1.0
        out[name] = (float(np.max(np.abs(b[keep] - a[keep]))) / scale, g)
    return out


def test_free_euler_is_amesim_bit_for_bit():
    """Fixed-step Euler, h = 1 ms: every saved variable at AMESim's own step count."""
    trace = run("free_euler", **{"experiment.print_interval": "1 ms"})
    t_ref, ref = reference("free_euler")
    steps = np.rint(t_ref / 1e-3).astype(int)
    assert len(ref) == 22
    assert np.max(np.abs(trace.t[steps] - t_ref)) < 1e-9
    worst = {}
    for name, a in ref.items():
        b = ours(trace, "free_euler", name)[steps]
        worst[name] = float(np.max(np.abs(b - a))) / (float(np.max(np.abs(a))) or 1.0)
    assert max(worst.values()) <= 1e-15, worst  # measured 0.0 (bit for bit)


@pytest.mark.parametrize("case", VARIABLE_STEP)
def test_variable_step_case_matches_amesim(case):
    errs = errors(case)
    bad = {n: e for n, (e, g) in errs.items() if e > TOL[case][g]}
    worst = {g: max(e for e, gg in errs.values() if gg == g) for g in TOL[case]}
    print(f"\n{case}: max normalised error per group {worst}")
    assert not bad, f"{case}: errors above tolerance {bad}"
    states = [e for e, g in errs.values() if g == "states"]
    assert len(states) >= 2  # the mapping really compared the mass states


def test_random_road_is_a_sample_and_hold():
    """SIGRAND0 holds each value for rt = 0.1 s: the replay must hold, not interpolate.

    Linear interpolation of the recorded samples (or holding the recorded rows, whose jumps
    AMESim logs one print late once its print time has drifted) misses the mass states by
    orders of magnitude more than the sample-and-hold replay."""
    held = errors("random")
    linear = errors("random", run("random", **{"random.interp": "linear"}))
    rows = errors("random", run("random", **{"random.period": "0 s"}))
    # measured held 9.8e-7, 3.1e-6, 1.4e-6, 1.0e-5; linear / held >= 2.8e4, rows / held more
    for name, tol in (
        ("x@mass1port", 5e-6),
        ("x@mass2port", 1e-5),
        ("v@mass1port", 5e-6),
        ("va@mass2port", 5e-5),
    ):
        assert held[name][0] < tol, (name, held[name][0])
        assert linear[name][0] > 3000 * held[name][0], name
        assert rows[name][0] > 3000 * held[name][0], name


def table() -> str:
    lines = ["| case | mass states | spring quantities | XVLC01 v and driven | inputs |"]
    lines.append("|---|---|---|---|---|")
    for case in CASES:
        if case == "free_euler":
            continue
        errs = errors(case)
        cells = []
        for g in ("states", "springs", "driven", "inputs"):
            vals = [e for e, gg in errs.values() if gg == g]
            cells.append(f"{max(vals):.2e}" if vals else "-")
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())
