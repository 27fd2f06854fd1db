"""Signal library: every block against a closed form, scipy.signal, the hand-written benchmark
model (`tests/cylinder_model.py`; also the shared reference
`../shared/reference/digital_cylinder.py` where present) or AMESim's own recorded output
(`tests/data/amesim-quartercar`).

Integrated responses are held to ``ERR * rtol * scale`` (LSODA's global error is a small multiple
of its local tolerance); algebraic blocks and sources to round-off.
"""

from __future__ import annotations

import gzip
import importlib.util
import json
import math
import random
from pathlib import Path

import cylinder_model
import numpy as np
import pytest
from scipy import signal

import blockflow
from blockflow.errors import BlockflowError, DiagramError
from blockflow.expressions import compile_expression
from blockflow.registry import block_type

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
AMESIM = Path(__file__).resolve().parent / "data" / "amesim-quartercar"  # see its SOURCE.md
RTOL = 1e-8
ERR = 30.0  # allowed global error in units of rtol * scale (lightly damped TF0: ~20 measured)


def run(blocks: str, connections: str = "[]", t_end=1.0, dt=0.01, extra: str = ""):
    text = f"""
blockflow: 1
name: signal_test
blocks:
{blocks}
connections: {connections}
experiment: {{t_end: {t_end}, print_interval: {dt}, rtol: {RTOL}{extra}}}
"""
    return blockflow.simulate(blockflow.compile_diagram(blockflow.diagram_from_text(text)))


def reference_module():
    path = SHARED / "reference" / "digital_cylinder.py"
    if not path.exists():
        pytest.skip(f"{path} not found: the check against the shared reference is skipped")
    spec = importlib.util.spec_from_file_location("digital_cylinder", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# ---- dynamic blocks vs closed forms -------------------------------------------------------
def test_cons00_lag1_step_response():
    tr = run(
        "  src: {type: CONS00, params: {k: 2}}\n  lag: {type: LAG1, params: {tau: 0.1 s, k: 3}}",
        "[src.out -> lag.in]",
    )
    assert np.all(tr["src.y"] == 2.0)
    exact = 6.0 * (1.0 - np.exp(-tr.t / 0.1))
    assert np.max(np.abs(tr["lag.y"] - exact)) < ERR * RTOL * 6.0


def test_lag2_underdamped_step_response():
    fn, zeta, k, u = 5.0, 0.2, 1.5, 2.0
    tr = run(
        f"  src: {{type: CONS00, params: {{k: {u}}}}}\n"
        f"  lag: {{type: LAG2, params: {{fn: {fn} Hz, zeta: {zeta}, k: {k}}}}}",
        "[src.out -> lag.in]",
    )
    w = 2 * math.pi * fn
    wd = w * math.sqrt(1 - zeta**2)
    t = tr.t
    env = np.exp(-zeta * w * t)
    exact = k * u * (1 - env * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t)))
    assert np.max(np.abs(tr["lag.y"] - exact)) < ERR * RTOL * k * u
    # the velocity state: d/dt of the closed form
    dexact = k * u * env * (w**2 / wd) * np.sin(wd * t)
    assert np.max(np.abs(tr["lag.dx"] - dexact)) < ERR * RTOL * k * u * w


def test_tf0_step_and_impulse_vs_scipy():
    num, den = [2.0, 3.0], [1.0, 0.4, 4.0]
    tr = run(
        "  src: {type: CONS00, params: {k: 1}}\n"
        f"  tf: {{type: TF0, params: {{num: {num}, den: {den}}}}}\n"
        # s * H(s) driven by a unit step gives the impulse response of H (biproper: b0 = 2)
        f"  imp: {{type: TF0, params: {{num: {num + [0.0]}, den: {den}}}}}",
        "[src.out -> tf.in, src.out -> imp.in]",
        t_end=10.0,
    )
    _, step = signal.step((num, den), T=tr.t)
    _, impulse = signal.impulse((num, den), T=tr.t)
    assert np.max(np.abs(tr["tf.y"] - step)) < ERR * RTOL * np.max(np.abs(step))
    assert np.max(np.abs(tr["imp.y"] - impulse)) < ERR * RTOL * np.max(np.abs(impulse))
    assert tr["imp.y"][0] == 2.0  # direct feedthrough b0 u at t = 0
    assert "tf.x[0]" in tr and "tf.x[1]" in tr


def test_tf0_realization_matches_scipy_tf2ss():
    cls = block_type("TF0")
    num, den = (0.5, -1.0, 2.0, 7.0), (2.0, 3.0, 5.0, 1.0)
    a_m, b_m, c_m, d_m = signal.tf2ss(num, den)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, u = rng.normal(size=3), float(rng.normal())
        (y,) = cls.outputs(0.0, u, x, num, den)
        (dx,) = cls.derivatives(0.0, u, x, num, den)
        assert y == pytest.approx(float((c_m @ x)[0] + d_m[0, 0] * u), rel=1e-13, abs=1e-13)
        np.testing.assert_allclose(dx, a_m @ x + b_m[:, 0] * u, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("num, den", [("[1, 2, 3]", "[1, 1]"), ("[1]", "[0, 1]"), ("[1]", "[2]")])
def test_tf0_rejects_improper_or_degenerate(num, den):
    # a located diagram problem at load time (before the compiler sees the block)
    with pytest.raises(DiagramError, match="TF0") as info:
        blockflow.diagram_from_text(
            f"blockflow: 1\nblocks:\n  c: {{type: CONS00}}\n"
            f"  tf: {{type: TF0, params: {{num: {num}, den: {den}}}}}\n"
            "connections: [c.out -> tf.in]\nexperiment: {t_end: 1, print_interval: 0.1}\n"
        )
    assert info.value.problems[0].location.line == 4


def test_int0_of_a_ramp():
    # UD00 one stage 0 -> 4 over 4 s is u = t; INT0 with k = 2, y0 = 1 gives 1 + t^2
    tr = run(
        "  ramp: {type: UD00, params: {stages: [[0, 4, 4 s]]}}\n"
        "  int: {type: INT0, params: {k: 2, y0: 1}}",
        "[ramp.out -> int.in]",
        t_end=4.0,
    )
    assert np.max(np.abs(tr["ramp.y"] - tr.t)) < 1e-15
    assert np.max(np.abs(tr["int.y"] - (1.0 + tr.t**2))) < ERR * RTOL * 17.0


# ---- UD00 ---------------------------------------------------------------------------------
STAGES = [(0.0, 1.0, 0.5), (1.0, 1.0, 0.2), (2.0, 0.0, 0.0), (0.5, -1.0, 0.3)]


def ud00_reference(t, t0, y_before, stages, cyclic):
    """Closed form, written independently: the pass and the stage from the cumulative sums."""
    period = sum(d for _, _, d in stages)
    if t < t0:
        return y_before
    tau = t - t0
    if cyclic:
        tau -= period * math.floor(tau / period)
    elif tau >= period:
        return stages[-1][1]
    start = 0.0
    for a, b, d in stages:
        if d > 0 and tau < start + d:
            return a + (b - a) * (tau - start) / d
        start += d
    return stages[-1][1]


@pytest.mark.parametrize("cyclic", [False, True])
def test_ud00_values_at_and_between_boundaries(cyclic):
    t0, y_before = 0.1, -2.0
    stages = "[" + ", ".join(f"[{a}, {b}, {d} s]" for a, b, d in STAGES) + "]"
    tr = run(
        f"  ud: {{type: UD00, params: {{t0: {t0} s, y_before: {y_before}, "
        f"cyclic: {str(cyclic).lower()}, stages: {stages}}}}}",
        t_end=3.0,
        dt=0.0125,
    )
    ref = np.array([ud00_reference(t, t0, y_before, STAGES, cyclic) for t in tr.t])
    # away from boundaries: the closed form to round-off
    period = sum(d for _, _, d in STAGES)
    starts = np.cumsum([0.0] + [d for _, _, d in STAGES])[:-1]
    passes = range(int(3.0 / period) + 1) if cyclic else range(1)
    # (boundary time, value from it on): the start value of each positive-duration stage
    bounds = [
        (t0 + c * period + s, a)
        for c in passes
        for (a, _, d), s in zip(STAGES, starts, strict=True)
        if d > 0
    ]
    if not cyclic:
        bounds.append((t0 + period, STAGES[-1][1]))
    bounds = [(b, v) for b, v in bounds if b < 3.0]
    near = np.array([min(abs(t - b) for b, _ in bounds) < 1e-9 for t in tr.t])
    assert np.max(np.abs(tr["ud.y"][~near] - ref[~near])) < 1e-14
    # at every boundary (samples taken there, right-continuous): exactly the new start value
    for b, value in bounds:
        k = int(np.argmin(np.abs(tr.t - b)))
        assert tr.t[k] == pytest.approx(b, abs=1e-12)
        assert tr["ud.y"][k] == value
        assert tr["ud.y"][k - 1] != value  # the sample before is still the old stage
    # one time event per boundary
    assert tr.stats["time_events"] == len(bounds)
    assert tr["ud.y"][0] == y_before


def test_ud00_run_started_inside_the_profile():
    # the boundaries before t_start are applied at the start: the mode is the running stage
    tr = run(
        "  ud: {type: UD00, params: {t0: 0.1 s, stages: [[0, 1, 1 s], [5, 7, 1 s]]}}",
        t_end=2.0,
        dt=0.1,
        extra=", t_start: 1.35",
    )
    ref = [ud00_reference(t, 0.1, 0.0, [(0, 1, 1), (5, 7, 1)], False) for t in tr.t]
    assert tr.t[0] == 1.35
    np.testing.assert_allclose(tr["ud.y"], ref, rtol=0, atol=1e-14)


def test_ud00_flat_list_and_bad_shape():
    cls = block_type("UD00")
    flat = (0.0, 1.0, 1.0, 1.0, 3.0, 2.0)
    assert cls.time_events(10.0, 0.5, 0.0, flat, 0.0) == (0.5, 1.5, 3.5)
    with pytest.raises(BlockflowError, match="UD00"):
        cls.time_events(10.0, 0.0, 0.0, ((0.0, 1.0),), 0.0)


# ---- STEPPER vs the hand-written benchmark model (and the shared reference) ----------------
def _stepper_run(form, f, t0, t1, t2, pitch):
    return run(
        f"  motor: {{type: STEPPER, params: {{frequency: {f} Hz, step_angle: 1.5 deg, "
        f"moves: [[{t0} s, 240], [{t1!r} s, -240]], form: {form}}}}}\n"
        f"  lead: {{type: GA00, params: {{k: {pitch / (2 * math.pi)!r}}}}}",
        "[motor.out -> lead.in]",
        t_end=t2,
        dt=1e-4,
    )


@pytest.mark.parametrize("f", [400.0, 200.0])
@pytest.mark.parametrize("form", ["staircase", "ramp"])
def test_stepper_reproduces_the_hand_written_x_m(form, f):
    """benchmark.md's input: 240 pulses from t0, back from t1 (the 200 Hz rule keeps the holds)."""
    p = cylinder_model.Params(f=f, form=form)
    tr = _stepper_run(form, f, p.t0, p.t1, p.t2, p.lead)
    x_ref, n_ref = cylinder_model.x_m(tr.t, p), cylinder_model.pulse_count(tr.t, p)
    # measured 8.7e-19 m (a few ulps of 3 mm: theta lead / 2 pi vs n lead step / 2 pi)
    assert np.max(np.abs(tr["lead.y"] - x_ref)) < 5e-18
    assert np.max(np.abs(tr["motor.n"] - n_ref)) < 1e-9
    assert np.max(np.abs(tr["motor.theta"] - n_ref * math.radians(1.5))) < 1e-12
    # staircase: one time event per pulse; ramp: one at each of the 4 corners
    assert tr.stats["time_events"] == (480 if form == "staircase" else 4)
    assert tr.t[-1] == pytest.approx(p.t2) and np.max(n_ref) == 240


@pytest.mark.parametrize("f", [400.0, 200.0])
@pytest.mark.parametrize("form", ["staircase", "ramp"])
def test_stepper_reproduces_reference_x_m(form, f):
    ref = reference_module()
    p = ref.default_params(f=f, staircase=form == "staircase")
    tr = _stepper_run(form, f, p["t0"], p["t1"], p["t2"], p["pitch"])
    x_ref = np.array([ref.x_m(t, p) for t in tr.t])
    n_ref = np.array([ref.pulse_count(t, p) for t in tr.t])
    assert np.max(np.abs(tr["lead.y"] - x_ref)) < 1e-12 * p["xmax"]
    assert np.max(np.abs(tr["motor.n"] - n_ref)) < 1e-9
    assert np.max(np.abs(tr["motor.theta"] - n_ref * math.radians(1.5))) < 1e-12
    assert tr.stats["time_events"] == (480 if form == "staircase" else 4)


def test_stepper_staircase_value_after_each_edge():
    f, n_pulses, ts = 250.0, 7, 0.01
    tr = run(
        f"  m: {{type: STEPPER, params: {{frequency: {f}, moves: [[{ts}, {n_pulses}], "
        "[0.0, -3]]}}",
        t_end=0.2,
        dt=0.001,
    )
    edges = [ts + k / f for k in range(1, n_pulses + 1)]
    # the second move (listed start 0) waits for the first to end at ts + 7/f
    edges += [ts + n_pulses / f + k / f for k in range(1, 4)]
    counts = list(range(1, n_pulses + 1)) + [6, 5, 4]
    assert tr.stats["time_events"] == len(edges)
    for te, n, before in zip(edges, counts, [0] + counts[:-1], strict=True):
        k = int(np.argmin(np.abs(tr.t - te)))
        assert tr.t[k] == pytest.approx(te, abs=1e-12)
        assert tr["m.n"][k] == n  # exactly n from the edge on
        assert tr["m.n"][k - 1] == before
    assert tr["m.n"][-1] == 4.0
    assert tr["m.theta"][-1] == 4.0 * math.radians(1.5)


def test_stepper_ramp_agrees_with_staircase_at_edges():
    cls = block_type("STEPPER")
    moves, f = ((0.02, 12.0), (0.1, -5.0)), 100.0
    ramp = cls.time_events(1.0, f, 0.1, moves, 1.0)
    # corners; the second move (listed at 0.1) waits for the first to end at 0.14
    assert ramp == pytest.approx((0.02, 0.14, 0.14, 0.19), abs=1e-15)
    stair = cls.time_events(1.0, f, 0.1, moves, 0.0)
    assert len(stair) == 17
    modes_r = (0.0, 0.0, 0.0)
    for k, te in enumerate(ramp):
        if te <= 0.05:
            modes_r = cls.at_event(te, -1 - k, *modes_r, f, 0.1, moves, 1.0)
    modes_s = (0.0, 0.0, 0.0)
    for k, te in enumerate(stair[:3]):  # edges at 0.03, 0.04, 0.05
        modes_s = cls.at_event(te, -1 - k, *modes_s, f, 0.1, moves, 0.0)
    t = 0.05
    assert cls.outputs(t, *modes_r, f, 0.1, moves, 1.0)[1] == pytest.approx(3.0, abs=1e-12)
    assert cls.outputs(t, *modes_s, f, 0.1, moves, 0.0)[1] == 3.0


# ---- sources vs AMESim's recorded output ---------------------------------------------------
def amesim_case(name: str, code: str):
    case_dir = AMESIM / "cases"  # in the repository: never skipped
    case = json.loads((case_dir / name).read_text())
    block = next(b for b in case["blocks"] if b["type"] == code)
    csv = (case_dir / case["reference_csv"]).resolve()
    with gzip.open(csv, "rt") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    (port,) = block["ports"].values()
    column = header.index(port["signal"]["name"])
    return case, block["params"], data[:, 0], data[:, column]


@pytest.mark.parametrize("name", ["HEAD_Deel2_Sine.json", "8100769_Deel1_1dof_sine.json"])
def test_sin0_matches_amesim(name):
    case, p, t_am, y_am = amesim_case(name, "SIN0")
    tr = run(
        f"  sine: {{type: SIN0, params: {{f: {p['f [Hz]']} Hz, level0: {p['level0']}, "
        f"a: {p['a']}, phi: {p['phi [degree]']} deg}}}}",
        t_end=case["run"]["tend"],
        dt=case["run"]["print_interval"],
    )
    # AMESim's print times carry accumulated round-off (9.99999999999992 for 10 s): compare the
    # block at AMESim's own instants to round-off, the trace on its exact grid to that offset
    assert len(tr.t) == len(t_am)
    dt_max = np.max(np.abs(tr.t - t_am))
    assert dt_max < 1e-12
    cls = block_type("SIN0")
    phi = math.radians(p["phi [degree]"])
    y_block = [cls.outputs(t, p["f [Hz]"], p["level0"], p["a"], phi)[0] for t in t_am]
    assert np.max(np.abs(np.array(y_block) - y_am)) < 1e-12 * p["a"]
    slope = 2 * math.pi * p["f [Hz]"] * p["a"]
    assert np.max(np.abs(tr["sine.output"] - y_am)) < slope * dt_max + 1e-15


def test_sin0_closed_form_with_phase_and_offset():
    tr = run("  s: {type: SIN0, params: {f: 3 Hz, level0: 0.1, a: 0.02, phi: 30 deg}}")
    exact = 0.1 + 0.02 * np.sin(2 * np.pi * 3.0 * tr.t + np.pi / 6)
    assert np.max(np.abs(tr["s.output"] - exact)) < 1e-15


def test_step0_matches_amesim_and_is_right_continuous():
    case, p, t_am, y_am = amesim_case("HEAD_Deel2_Step.json", "STEP0")
    tr = run(
        f"  step: {{type: STEP0, params: {{out0: {p['out0']}, out1: {p['out1']}, "
        f"t0: {p['t0 [s]']} s}}}}",
        t_end=case["run"]["tend"],
        dt=case["run"]["print_interval"],
    )
    assert tr.stats["time_events"] == 1
    t0 = p["t0 [s]"]
    at = np.abs(tr.t - t0) < 1e-9
    assert at.sum() == 1 and tr["step.out"][at][0] == p["out1"]  # blockflow: value after
    # AMESim records its pre-event value at the step instant; elsewhere both agree exactly
    away = np.abs(t_am - t0) > 1e-9
    np.testing.assert_array_equal(tr["step.out"][~at], y_am[away])
    np.testing.assert_array_equal(tr["step.out"], np.where(tr.t >= t0, p["out1"], p["out0"]))


# ---- algebraic blocks ----------------------------------------------------------------------
U = np.linspace(-3.0, 3.0, 61)


def test_algebra_gain_sat_deadband_product():
    ga, sat, db, prod = (block_type(c) for c in ("GA00", "SAT0", "DB00", "PROD0"))
    for u in U:
        assert ga.outputs(0.0, u, -2.5) == (-2.5 * u,)
        assert sat.outputs(0.0, u, -1.2, 0.7) == (float(np.clip(u, -1.2, 0.7)),)
        expect = u - 0.7 if u > 0.7 else (u + 1.2 if u < -1.2 else 0.0)
        assert db.outputs(0.0, u, -1.2, 0.7) == (expect,)
        assert prod.outputs(0.0, u, 1.5 - u) == (u * (1.5 - u),)


def test_jun3m_all_signs_and_optional_third_input():
    cls = block_type("JUN3M")
    choices = cls.param("signs").choices
    for k, s in enumerate(choices):
        signs = [1.0 if c == "+" else -1.0 for c in s]
        (y,) = cls.outputs(0.0, 1.0, 10.0, 100.0, float(k))
        assert y == signs[0] * 1 + signs[1] * 10 + signs[2] * 100
    # in a diagram, with the third port left free: u1 - u2
    tr = run(
        "  a: {type: SIN0, params: {f: 1 Hz, a: 2}}\n  b: {type: CONS00, params: {k: 0.5}}\n"
        '  err: {type: JUN3M, params: {signs: "+-+"}}',
        "[a.out -> err.in1, b.out -> err.in2]",
    )
    np.testing.assert_array_equal(tr["err.y"], tr["a.output"] - 0.5)


def test_fx00_expression_of_u_and_t():
    tr = run(
        "  a: {type: SIN0, params: {f: 2 Hz}}\n"
        '  f: {type: FX00, params: {expr: "2*u**2 + exp(-t) - (1 if u > 0.5 else 0)"}}',
        "[a.out -> f.in]",
    )
    u = tr["a.output"]
    exact = 2 * u**2 + np.exp(-tr.t) - (u > 0.5)
    assert np.max(np.abs(tr["f.y"] - exact)) < 1e-14


# ---- feedthrough declarations: an input an output depends on must be declared ------------------
PROBE_PARAMS = {"TF0": {"num": (1.0, 2.0), "den": (1.0, 3.0)}}  # biproper: y feeds through


def _default_params(cls):
    values = {}
    for p in cls.params:
        v = PROBE_PARAMS.get(cls.code, {}).get(p.name, p.default)
        if p.kind == "choice":
            v = float(p.choices.index(v))
        elif p.kind == "expression":
            v = compile_expression(str(v))
        values[p.name] = v
    return values


@pytest.mark.parametrize(
    "code",
    ["CONS00", "DB00", "FX00", "GA00", "INT0", "JUN3M", "LAG1", "LAG2", "PROD0"]
    + ["SAT0", "SIN0", "STEP0", "STEPPER", "TF0", "UD00"],
)
def test_feedthrough_declared(code):
    cls = block_type(code)
    params = _default_params(cls)
    states = []
    for s in cls.states:
        size = s.size(params) if callable(s.size) else s.size
        states.append(np.full(size, 0.3) if size > 1 or callable(s.size) else 0.3)
    modes = [params[m.start] if isinstance(m.start, str) else m.start for m in cls.modes]
    names = cls.output_names()
    rnd = random.Random(7)
    changed = {o: set() for o in names}
    for _ in range(20):
        u = [rnd.uniform(-3, 3) for _ in cls.input_names()]
        base = cls.outputs(0.2, *u, *states, *modes, *params.values())
        assert len(base) == len(names)
        for i, iname in enumerate(cls.input_names()):
            du = list(u)
            du[i] += 0.01
            out = cls.outputs(0.2, *du, *states, *modes, *params.values())
            changed.update(
                {
                    o: changed[o] | {iname}
                    for o, a, b in zip(names, base, out, strict=True)
                    if a != b
                }
            )
    for o in names:
        assert changed[o] == set(cls.feedthrough.get(o, ())), o
