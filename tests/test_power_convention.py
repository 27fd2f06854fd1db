"""Sign conventions as a test: the power every block exchanges at its ports.

For every registered library block, ``outputs`` (and ``derivatives``) are evaluated at random
inputs, states, modes and parameters, and the power flowing *into* the block is summed over its
power ports, with the conventions of ``blockflow/domains.py``:

* mechanical / rotary: the force (torque) at a connection is positive compressing both elements
  it joins; the velocity is positive pointing into the element that *receives* it (an ``In``
  velocity points into this block, an ``Out`` velocity into the neighbour).  So the power into
  the block at a port is ``F v`` when the block receives ``v`` and ``-F v`` when it produces it.
* hydraulic: the flow is positive entering the capacitive element, i.e. the element that
  *receives* the flow.  The power into the block is ``p q`` when it receives ``q`` (a chamber, a
  source) and ``-p q`` when it produces it (an orifice, a piston face).

Each block is in exactly one class (``CLASSES``); a registered block in none fails
``test_every_block_is_classified``, so a new block must be classified:

* ``conservative``: rigid links, piston faces, sensors, zero-power boundaries: the port powers
  sum to zero (to rounding);
* ``dissipative``: orifices, leakages, dampers: the sum is >= 0 (never generates);
* ``edge``: the spool-land metering edges (BAO/BRO): the orifice dissipates, and the axial
  hydraulic force ``Fh`` on the land face does work ``-Fh dh/dt`` on the spool chain that no
  port pays for (the element has no boundary volume); checked as ``P_in + Fh dh/dt = q (p1-p2)``
  and ``>= 0``;
* ``storage``: masses, springs, chambers, jacks, the compliant screw: ``P_in - dE/dt >= 0``
  with the stored energy ``E`` written out per block in ``ENERGY_RATE`` (kinetic, gravity,
  spring, contact and compression energy), and ``= 0`` to rounding when the block's losses are
  switched off (``LOSSLESS``); chambers count the compression work at the current volume
  ``V p (dp/dt) / beta`` (a piston's share of ``dV/dt`` is in the piston's own port power);
* ``source``: ideal sources and actuators fed by signals or a constant (the power they deliver
  is whatever the circuit draws), not checked;
* ``signal``: no power port at all (checked).

``test_probe_catches_*`` show that each check fails for a block with one sign flipped.
Test-only blocks (``ZZT*``, registered by ``tests/conftest.py`` from ``testblocks.py``) are not
library blocks and are left out.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

from blockflow.block import Block, In
from blockflow.domains import NOMINAL_SCALE
from blockflow.errors import ProblemList
from blockflow.params import block_params
from blockflow.registry import registry

G_ACC = 9.80665
N_POINTS = 200

#: (effort role, flow role) of each power domain
POWER_ROLES = {
    "mechanical": ("force", "velocity"),
    "rotary": ("torque", "speed"),
    "hydraulic": ("pressure", "flow"),
}

CLASSES: dict[str, set[str]] = {
    "conservative": {
        "BAP11",  # piston face: F2 v2 - F3 v2 - p A v2 = 0
        "BAP12",
        "FVXSG1",  # motion/force taps: a rigid link of zero length
        "RSENANG",
        "RSENSPD",
        "XVSG0",  # takes the motion, gives no force
        "PT000",  # takes the pressure, gives no flow
        "F000",  # zero-force end
        "V001",  # fixed wall: v = 0
        "W000",  # fixed frame: w = 0
    },
    "dissipative": {"OR000", "RV000", "BAL00", "DAM000", "BAF01"},
    "edge": {"BAO011", "BAO012", "BRO011", "BRO012"},
    "storage": {
        "MAS001",
        "MAS002",
        "MAS005",
        "MECMAS21",
        "MAS011RT",
        "RL02",
        "SD0000A",
        "RSD00",
        "HV000",
        "BHC11",
        "HJ000",
        "HJ020",
        "SCREW0",
    },
    "source": {
        "PS000",  # ideal pressure sources and the tank: any flow at their pressure
        "PS001",
        "TK000",
        "PU001",  # a flow source driven by a shaft the diagram does not model
        "FORC",  # force / torque from a signal
        "TORQC",
        "XVLC01",  # motion from a signal
        "VELC02",
        "STEPMOT",  # electrical input
    },
    "signal": {
        "CONS00",
        "DB00",
        "FX00",
        "GA00",
        "INT0",
        "JUN3M",
        "LAG1",
        "LAG2",
        "PROD0",
        "SAT0",
        "SIN0",
        "STEP0",
        "STEPPER",
        "TABLE0",
        "TF0",
        "UD00",
    },
}


def library_codes() -> list[str]:
    return [c for c, cls in registry().items() if cls.library]


def class_of(code: str) -> str:
    (name,) = [k for k, v in CLASSES.items() if code in v]
    return name


# ---- evaluating a block at a point -------------------------------------------------------------


def _defaults(cls: type[Block]) -> dict:
    params = block_params(cls, None, {}, {}, "power probe", ProblemList())
    assert all(v is not None for v in params.values()), f"{cls.code}: a required parameter"
    return params


def _random_params(cls: type[Block], defaults: dict, rng) -> dict:
    """Scalars scaled 0.3..3 within their bounds (a zero default: its unit's typical size, or
    kept zero half of the time, so lossless corners are drawn too), choices at random."""
    out = dict(defaults)
    for p in cls.params:
        if p.kind == "choice":
            out[p.name] = float(rng.integers(len(p.choices)))
        elif p.kind == "scalar" and isinstance(defaults[p.name], float):
            if defaults[p.name] == 0.0 and rng.uniform() < 0.5:
                continue
            base = defaults[p.name] or NOMINAL_SCALE.get(p.unit, 1.0)
            value = base * float(rng.uniform(0.3, 3.0))
            if rng.uniform() < 0.2 and p.ge is None and p.gt is None:
                value = -value
            out[p.name] = defaults[p.name] if p.violates(value) else value
    if "xmin" in out and out["xmin"] > out["xmax"]:  # limits in order
        out["xmin"], out["xmax"] = out["xmax"], out["xmin"]
    return out


def _around(base: float, scale: float, rng) -> float:
    return base + scale * 10.0 ** float(rng.uniform(-1, 1)) * float(rng.uniform(-2, 2))


def _start(cls: type[Block], params: dict) -> dict:
    return {
        s.name: float(params[s.start]) if isinstance(s.start, str) else float(s.start)
        for s in cls.states
    }


def make_points(cls: type[Block], n: int = N_POINTS):
    """(inputs, states, modes, params) dicts: half at the defaults, half at random parameters."""
    defaults = _defaults(cls)
    rng = np.random.default_rng(zlib.crc32(b"power" + cls.code.encode()))
    for j in range(n):
        params = defaults if j < n // 2 else _random_params(cls, defaults, rng)
        inputs = {}
        for _, _, v in cls.input_vars():
            scale = NOMINAL_SCALE.get(cls.variable_unit(v.name), 1.0)
            inputs[v.name] = _around(float(v.default), scale, rng)
        start = _start(cls, params)
        states = {s.name: _around(start[s.name], s.nominal, rng) for s in cls.states if s.size == 1}
        modes = {m.name: float(rng.integers(5)) for m in cls.modes}
        adjust = ADJUST.get(cls.code)
        if adjust:
            adjust(inputs, states, modes, params, rng)
        yield inputs, states, modes, params


def evaluate(cls: type[Block], inputs, states, modes, params) -> dict:
    """Every named value at a point: inputs, states, outputs, and ``d<state>`` derivatives."""
    args = (
        [inputs[n] for n in cls.input_names()]
        + [states[s.name] for s in cls.states]
        + [modes[m.name] for m in cls.modes]
        + cls.param_args(params)
    )
    out = cls.outputs(0.0, *args)
    vals = {**inputs, **states, **dict(zip(cls.output_names(), out, strict=True))}
    if cls.states:
        ders = cls.derivatives(0.0, *args)
        vals.update({"d" + s.name: d for s, d in zip(cls.states, ders, strict=True)})
    return vals


def port_powers(cls: type[Block], vals: dict) -> list[float]:
    """The power flowing into the block at each power port (see the module docstring)."""
    out = []
    for port in cls.ports:
        if port.domain not in POWER_ROLES:
            continue
        effort_role, flow_role = POWER_ROLES[port.domain]
        e, f = port.variables[effort_role], port.variables[flow_role]
        assert isinstance(e, In) != isinstance(f, In), f"{cls.code}.{port.name}: causality"
        sign = 1.0 if isinstance(f, In) else -1.0
        out.append(vals[e.name] * sign * vals[f.name])
    return out


# ---- per-block knowledge: consistent random points, stored energy, losses ----------------------


def _friction_mass_point(inputs, states, modes, params, rng):
    """A physical state for the phase: v >= 0 sliding +, v <= 0 sliding -, v = 0 when stuck or
    held at a stop (event friction); smooth friction is one phase (1) with any sign of v."""
    ph = modes["phase"]
    if params["friction"] == 1.0:  # smooth
        modes["phase"] = 1.0
    elif ph == 1.0:
        states["v"] = abs(states["v"])
    elif ph == 2.0:
        states["v"] = -abs(states["v"])
    else:
        states["v"] = 0.0


def _stop_energy_rate(x, dx, lo, hi, k):
    """d/dt of 0.5 k (penetration)^2 below ``lo`` and above ``hi``."""
    if x < lo:
        return k * (x - lo) * dx
    if x > hi:
        return k * (x - hi) * dx
    return 0.0


def _er_friction_mass(v, p):
    e = p["m"] * v["v"] * v["dv"] - p["m"] * G_ACC * math.sin(p["theta"]) * v["dx"]
    if p["stops"] == 2.0:  # elastic: contact spring energy
        e += _stop_energy_rate(v["x"], v["dx"], p["xmin"], p["xmax"], p["kc"])
    return e


def _er_mas011rt(v, p):
    xr, vr = v["x"] - v["xs"], v["v"] - v["vs"]
    return p["m"] * v["v"] * v["dv"] + _stop_energy_rate(xr, vr, p["xmin"], p["xmax"], p["ks"])


def _er_chamber(v, p):
    return v["V"] * v["pc"] * v["dpc"] / p["beta"]


def _er_jack_chambers(v, p, vol1, vol2):
    return (vol1 * v["pc1"] * v["dpc1"] + vol2 * v["pc2"] * v["dpc2"]) / p["beta"]


def _er_hj020(v, p):
    e = p["m"] * v["vel"] * v["dvel"] + _er_jack_chambers(v, p, v["V1"], v["V2"])
    return e + _stop_energy_rate(v["pos"], v["vel"], 0.0, p["stroke"], p["k_stop"])


def _er_hj000(v, p):
    e = _er_jack_chambers(v, p, v["V1"], v["V2"])
    return e + _stop_energy_rate(v["x"], v["v"], 0.0, p["stroke"], p["k_stop"])


def _er_screw(v, p):
    r = (-1.0 if p["hand"] == 1.0 else 1.0) * p["lead"] / (2.0 * math.pi)
    rate = r * v["w"] + v["v"] + v["va"]
    half = 0.5 * p["bl"]
    d = v["d"]
    dc = d - half if d > half else d + half if d < -half else 0.0
    return p["k"] * dc * rate


#: dE/dt of each storage element (``v``: values at the point, ``p``: parameters)
ENERGY_RATE = {
    "MAS001": lambda v, p: (
        p["m"] * v["v"] * v["dv"] - p["m"] * G_ACC * math.sin(p["theta"]) * v["dx"]
    ),
    "MAS002": lambda v, p: (
        p["m"] * v["v"] * v["dv"] - p["m"] * G_ACC * math.sin(p["theta"]) * v["dx"]
    ),
    "MAS005": _er_friction_mass,
    "MECMAS21": _er_friction_mass,
    "MAS011RT": _er_mas011rt,
    "RL02": lambda v, p: p["J"] * v["w"] * v["dw"],
    "SD0000A": lambda v, p: (p["force0"] + v["kval"] * v["x"]) * (v["v1"] + v["v2"]),
    "RSD00": lambda v, p: (p["T0"] + p["k"] * v["phi"]) * (v["w1"] + v["w2"]),
    "HV000": _er_chamber,
    "BHC11": _er_chamber,
    "HJ020": _er_hj020,
    "HJ000": _er_hj000,
    "SCREW0": _er_screw,
}

#: parameters that switch a storage element's losses off (then P_in = dE/dt to rounding)
LOSSLESS = {
    "MAS005": {"cv": 0.0, "Fc": 0.0, "Fs": 0.0, "cc": 0.0},
    "MECMAS21": {"cv": 0.0, "Fc": 0.0, "Fs": 0.0, "cc": 0.0},
    "MAS011RT": {"cr": 0.0, "cs": 0.0},
    "RL02": {"b": 0.0},
    "SD0000A": {"c": 0.0},
    "RSD00": {"c": 0.0},
    "HJ020": {"b": 0.0, "k_leak": 0.0, "c_stop": 0.0},
    "HJ000": {"b": 0.0, "k_leak": 0.0, "c_stop": 0.0},
    "SCREW0": {"c": 0.0, "bl": 0.0, "friction": 0.0, "eta_d": 1.0, "eta_b": 1.0},
}


ADJUST = {
    "MAS005": _friction_mass_point,
    "MECMAS21": _friction_mass_point,
}

#: dh/dt of the metering edges: the velocity of the spool relative to the sleeve along ``e``
EDGE_RATE = {
    "BAO011": lambda v: v["v3"],
    "BAO012": lambda v: -v["v4"],
    "BRO011": lambda v: v["v3"] - v["v5"],
    "BRO012": lambda v: v["v6"] - v["v4"],
}


# ---- the checks ---------------------------------------------------------------------------------


def residuals(cls: type[Block], overrides: dict | None = None, n: int = N_POINTS):
    """(residual, scale) per usable point; residual = net power in minus what the class says
    it must be (0 conservative, dissipation for the others)."""
    kind = class_of(cls.code)
    out = []
    for inputs, states, modes, params in make_points(cls, n):
        if overrides:
            params = {**params, **overrides}
        try:
            vals = evaluate(cls, inputs, states, modes, params)
        except (ArithmeticError, ValueError):
            continue
        powers = port_powers(cls, vals)
        p_in = sum(powers)
        terms = [abs(x) for x in powers]
        if kind == "storage":
            e_rate = ENERGY_RATE[cls.code](vals, params)
            p_in -= e_rate
            terms.append(abs(e_rate))
        elif kind == "edge":
            work = vals["Fh"] * EDGE_RATE[cls.code](vals)
            p_in += work
            terms.append(abs(work))
            # what is left is the orifice's dissipation q (p1 - p2)
            orifice = vals["q"] * (vals["p1"] - vals["p2"])
            assert abs(p_in - orifice) <= TOL * sum(terms), f"{cls.code}: P_in + Fh dh/dt"
        if not all(math.isfinite(x) for x in terms):
            continue
        out.append((p_in, max(sum(terms), 1e-300)))
    return out


#: relative to the sum of |port powers| and |dE/dt|; measured worst 9.4e-12 (MAS005 lossless with
#: an elastic stop: kc pen v and the contact force's work cancel), 5.1e-13 HJ020, else <= 2e-15
TOL = 1e-10


@pytest.mark.parametrize("code", sorted(CLASSES["conservative"]))
def test_conservative_blocks_keep_the_port_powers_summing_to_zero(code):
    res = residuals(registry()[code])
    assert len(res) >= N_POINTS // 2
    worst = max(abs(r) / s for r, s in res)
    assert worst <= TOL, f"{code}: port powers do not sum to zero (worst {worst:.2e})"


@pytest.mark.parametrize("code", sorted(CLASSES["dissipative"] | CLASSES["edge"]))
def test_dissipative_blocks_never_generate_power(code):
    res = residuals(registry()[code])
    assert len(res) >= N_POINTS // 2
    worst = min(r / s for r, s in res)
    assert worst >= -TOL, f"{code}: generates power (worst {worst:.2e} of the port powers)"
    assert max(r / s for r, s in res) > 1e-3, f"{code}: never dissipates (probe too weak?)"


@pytest.mark.parametrize("code", sorted(CLASSES["storage"]))
def test_storage_blocks_store_or_dissipate_what_enters(code):
    """P_in - dE/dt >= 0 at random points, and = 0 with the losses switched off."""
    cls = registry()[code]
    res = residuals(cls)
    assert len(res) >= N_POINTS // 2
    worst = min(r / s for r, s in res)
    assert worst >= -TOL, f"{code}: P_in - dE/dt < 0 (worst {worst:.2e})"
    lossless = residuals(cls, LOSSLESS.get(code))
    worst = max(abs(r) / s for r, s in lossless)
    assert worst <= TOL, f"{code}: lossless, P_in != dE/dt (worst {worst:.2e})"


@pytest.mark.parametrize("code", sorted(CLASSES["signal"]))
def test_signal_blocks_have_no_power_port(code):
    assert all(p.domain == "signal" for p in registry()[code].ports)


@pytest.mark.parametrize("code", sorted(CLASSES["source"]))
def test_sources_have_a_power_port(code):
    assert any(p.domain in POWER_ROLES for p in registry()[code].ports)


def test_every_block_is_classified():
    codes = set(library_codes())
    listed = [c for v in CLASSES.values() for c in v]
    assert len(listed) == len(set(listed)), "a block is in two classes"
    missing = codes - set(listed)
    assert not missing, f"classify these blocks in CLASSES (test_power_convention.py): {missing}"
    stale = set(listed) - codes
    assert not stale, f"CLASSES lists blocks that are not registered: {stale}"
    assert set(ENERGY_RATE) == CLASSES["storage"]
    assert set(EDGE_RATE) == CLASSES["edge"]


# ---- the probe catches a flipped sign ----------------------------------------------------------


def _variant(base: type[Block], code: str, outputs) -> type[Block]:
    """``base`` with another ``outputs`` (not registered: a subclass outside the library)."""
    return type(
        base.__name__ + "Flipped", (base,), {"code": code, "outputs": staticmethod(outputs)}
    )


def test_probe_catches_a_piston_face_with_the_pressure_force_reversed():
    def outputs(t, p, v2, x2, F3, D, d):
        a = 0.25 * math.pi * (D * D - d * d)
        return (a * v2, -a * x2, F3 - p * a, v2, x2, x2, a, -p * a)  # F3 - p A: wrong

    cls = _variant(registry()["BAP11"], "ZZPWR1", outputs)
    CLASSES["conservative"].add("ZZPWR1")
    try:
        worst = max(abs(r) / s for r, s in residuals(cls))
    finally:
        CLASSES["conservative"].discard("ZZPWR1")
    assert worst > 0.1


def test_probe_catches_an_orifice_with_its_port_flows_swapped():
    def outputs(t, p1, p2, spec, A, d, Cq, regime, dp_tr, lambda_crit, rho, nu):
        area = A if spec == 0.0 else 0.25 * math.pi * d * d
        q = registry()["OR000"].outputs(
            t, p1, p2, spec, A, d, Cq, regime, dp_tr, lambda_crit, rho, nu
        )[2]
        return (q, -q, q, area)  # flow enters the high-pressure side: generates

    cls = _variant(registry()["OR000"], "ZZPWR2", outputs)
    CLASSES["dissipative"].add("ZZPWR2")
    try:
        worst = min(r / s for r, s in residuals(cls))
    finally:
        CLASSES["dissipative"].discard("ZZPWR2")
    assert worst < -0.1


@pytest.mark.parametrize("which", ["mass", "spring"])
def test_probe_catches_a_storage_element_with_a_sign_error(which):
    if which == "mass":

        def outputs(t, F1, F2, v, x, m, theta, v0, x0):
            return (v, x, -v, -x, (F2 - F1) / m)

        def derivatives(t, F1, F2, v, x, m, theta, v0, x0):
            return ((F1 - F2) / m + G_ACC * math.sin(theta), v)  # F1 - F2: wrong

        cls = _variant(registry()["MAS002"], "ZZPWR3", outputs)
        cls.derivatives = staticmethod(derivatives)
        ENERGY_RATE["ZZPWR3"] = ENERGY_RATE["MAS002"]
    else:

        def outputs(t, v1, x1, v2, x2, force0, k, c, stiffmode, G, sdiam, wdiam, ncoils):
            f = force0 + k * (x1 + x2) - c * (v1 + v2)  # damper pushes with the motion
            return (f, f, force0 + k * (x1 + x2), x1 + x2, k)

        cls = _variant(registry()["SD0000A"], "ZZPWR3", outputs)
        ENERGY_RATE["ZZPWR3"] = ENERGY_RATE["SD0000A"]
    CLASSES["storage"].add("ZZPWR3")
    try:
        worst = min(r / s for r, s in residuals(cls))
    finally:
        CLASSES["storage"].discard("ZZPWR3")
        del ENERGY_RATE["ZZPWR3"]
    assert worst < -0.01


# ---- what the probe found (documented, the blocks are not changed here) -------------------------


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_screw_blend_is_passive_at_low_speed(sign):
    """SCREW0 blends drive and back-drive over |w| < w_tr through a factor that is 1 at w = 0:
    T = r F (1 + (1/eta_d - 1) max(s, 0) + (1 - eta_b) min(s, 0)), s = sign(rF) tanh(w/w_tr),
    so the thread's loss P_in - dE/dt = r F w (T/(r F) - 1) >= 0 at every speed (hand
    calculation; an average of the two efficiencies at w = 0 would generate power there)."""
    cls = registry()["SCREW0"]
    eta_d, eta_b = 0.8, 0.5
    p = _defaults(cls) | {"eta_d": eta_d, "eta_b": eta_b, "c": 0.0, "k": 1e6}
    w = sign * 0.3 * p["w_tr"]  # inside the blend: driving (w > 0) and back-driven (w < 0)
    vals = evaluate(
        cls, {"w": w, "theta": 0.0, "v": 0.0, "x": 1e-4, "va": 0.0, "xa": 0.0}, {}, {}, p
    )
    net = sum(port_powers(cls, vals)) - ENERGY_RATE["SCREW0"](vals, p)
    r, force = p["lead"] / (2 * math.pi), 1e6 * 1e-4
    s = math.tanh(w / p["w_tr"])
    factor = 1.0 + (1 / eta_d - 1.0) * max(s, 0.0) + (1.0 - eta_b) * min(s, 0.0)
    expected = r * force * w * (factor - 1.0)
    assert net == pytest.approx(expected, rel=1e-9)  # measured agreement 1e-15
    assert net > 0.0


def test_baf01_couette_without_shear_generates_power():
    """BAF01 with ``shear: off`` (an option; ``on`` is the default) and no seal friction: the
    Couette flow pi D c v / 2 is pumped against the pressure difference for free, so the net
    power into the element is g dp^2 + pi D c v dp / 2 < 0 for v dp < 0 (hand calculation).  With
    ``shear: on`` the film friction mu pi D L / c makes the quadratic form positive
    (1/4 < 1/3 in the discriminant), which the probe checks."""
    cls = registry()["BAF01"]
    p = _defaults(cls) | {"c": 20e-6, "shear": 0.0}
    dp, v = 1e5, -0.1
    vals = evaluate(cls, {"p1": dp, "p2": 0.0, "v3": v, "x3": 0.0, "F4": 0.0}, {}, {}, p)
    mu = p["rho"] * p["nu"]
    g = math.pi * p["D"] * p["c"] ** 3 / (12 * mu * p["L"])
    expected = g * dp**2 + 0.5 * math.pi * p["D"] * p["c"] * v * dp
    assert sum(port_powers(cls, vals)) == pytest.approx(expected, rel=1e-12)
    assert expected < 0.0
    vals = evaluate(
        cls, {"p1": dp, "p2": 0.0, "v3": v, "x3": 0.0, "F4": 0.0}, {}, {}, p | {"shear": 1.0}
    )
    assert sum(port_powers(cls, vals)) > 0.0
