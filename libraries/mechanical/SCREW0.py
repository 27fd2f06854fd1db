"""SCREW0: screw-nut pair (rotary <-> linear through a lead), compliant, optional backlash."""

import math

from blockflow.block import Block, In, Internal, Out, Param, Port

FRICTION_MODELS = ("efficiency", "coefficient")
HANDS = ("right", "left")
TWO_PI = 2.0 * math.pi


class ScrewNut(Block):
    """Screw-nut pair: converts rotation of the screw into travel of the nut through its lead.

    AMESim: SCREW0 (blockflow's name for the screw/nut pair of the detailed screw-feedback
    model, the paper's reference [12]).  It is a compliant element, like a spring: it receives
    the motions of both sides and produces the torque and the force, so it sits between the
    rotor inertia (RL02) and the spool mass (MAS002, MAS011RT, ...).  The optional port 3 gives
    the screw an axial motion of its own: a screw that slides as it turns (the spool of the
    digital cylinder, whose nut rides on the piston), the pair then acting between three bodies.

    Equations
    ---------
    r   = lead / (2 pi)   (-lead / (2 pi): left-hand)     [m/rad]
    d   = r theta + x + xa - d0,   dd/dt = r w + v + va   (deflection across the pair)
    dc  = d                     if bl = 0                 (no backlash: linear contact)
        = d - bl/2, d + bl/2 or 0   (beyond / before / inside the gap)
    F   = k dc + c dd/dt    (in contact; with bl > 0 it cannot pull:
                             F >= 0 on the + flank, F <= 0 on the - flank; 0 in the gap)
    T   = r F / eta_d   when the screw drives the nut (r F w > 0)
        = r F eta_b     when the nut drives the screw (r F w < 0)
    blended as  T = r F (1 + (1/eta_d - 1) max(s, 0) + (1 - eta_b) min(s, 0)),
                s = sign(r F) tanh(w / w_tr)   (lossless at w = 0: the thread's loss
                T w - r F w = r F w (...) >= 0 at every speed, never a power source)
    Fa  = F                     (the contact force on the screw's axial side, port 3)

    With ``friction = coefficient`` the efficiencies follow from the thread geometry:
    ``tan(lambda) = lead / (pi dm)``, ``phi = atan(mu / cos(beta))``,
    ``eta_d = tan(lambda) / tan(lambda + phi)``, ``eta_b = tan(lambda - phi) / tan(lambda)``
    (``eta_b <= 0``: self-locking, a torque is needed even to let the load back).

    The rigid kinematics is ``x + xa = -r theta`` (``d`` stays at ``F/k`` plus the gap), i.e. the
    nut travels ``lead * theta / (2 pi)`` away from the screw, and in steady driving
    ``-F (v + va) = eta_d T w``.

    Sign convention
    ---------------
    ``w, theta`` (screw port) and ``v, x`` (nut port) are positive pointing *into* the pair, as
    the inertia and the mass on either side produce them; ``d`` is then the compression of the
    pair, as ``x1 + x2`` is a spring's.  ``F`` and ``T`` are positive when they compress the
    pair, pushing both neighbours away.  ``hand = left`` reverses the kinematics.  In a chain
    STEPMOT -> RL02 -> SCREW0 the screw receives ``-theta_cmd`` (the rotor reverses the angle
    between its ports), so a right-hand nut end moves ``+lead theta_cmd / (2 pi)`` into the
    pair: a spool connected by its port 1 moves ``+``, by its port 2 ``-`` (or choose left).
    ``va, xa`` (port 3) are the screw's axial motion, positive pointing into the pair from the
    screw's side, as ``v, x`` from the nut's: ``Fa = F`` pushes the screw away from the pair as
    ``F`` pushes the nut (equal and opposite, the pair is massless).  Port 3 free: the screw is
    fixed axially (``va = xa = 0``), the two-port pair.

    Assumptions
    -----------
    Massless screw and nut (put their inertia in the neighbours); contact stiffness ``k`` and
    damping ``c`` lump the thread and bearing compliance; the backlash ``bl`` is the total axial
    play (nut travel between the two flanks).  Thread friction only through the efficiencies;
    the drive/back-drive switch is smoothed over ``w_tr`` so that the model stays continuous
    when the screw reverses.  No events: set ``max_step`` below the contact time if the gap is
    crossed at speed.

    Example
    -------
    ``screw: {type: SCREW0, params: {lead: 3 mm, k: 2e7 N/m, c: 500 N*s/m, bl: 10 um}}`` with
    ``rotor.p2 -> screw.screw`` and ``screw.nut -> spool.p1``.  A spool that is the screw, its nut
    on the piston (diagrams/detailed_screw_feedback.yaml): ``rotor.p2 -> screw.screw``,
    ``screw.axial -> spool.p2``, ``piston.p2 -> screw.nut``.
    """

    code = "SCREW0"
    description = "screw-nut pair: rotary <-> linear through a lead, compliant, backlash"
    ports = (
        Port(
            1,
            "screw",
            "rotary",
            "the screw (rotating side)",
            torque=Out("T", "torque on the screw (compresses the pair)"),
            speed=In("w", "screw angular velocity (into the pair)"),
            angle=In("theta", "screw angle (into the pair)"),
        ),
        Port(
            2,
            "nut",
            "mechanical",
            "the nut (translating side)",
            force=Out("F", "axial contact force (compresses the pair)"),
            velocity=In("v", "nut velocity (into the pair)"),
            displacement=In("x", "nut displacement (into the pair)"),
        ),
        Port(
            3,
            "axial",
            "mechanical",
            "the screw's axial motion (free: screw fixed axially)",
            optional=True,
            force=Out("Fa", "axial contact force on the screw (= F, compresses the pair)"),
            velocity=In("va", "screw axial velocity (into the pair)"),
            displacement=In("xa", "screw axial displacement (into the pair)"),
        ),
    )
    internals = (
        Internal("d", "m", "deflection r theta + x + xa - d0 (compression of the pair)"),
        Internal("xs", "m", "screw-driven travel r theta (lead theta / (2 pi), right-hand)"),
    )
    params = (
        Param("lead", "m", 3e-3, "lead: nut travel per screw revolution [m/rev]", gt=0.0),
        Param("k", "N/m", 1e8, "axial contact stiffness", gt=0.0),
        Param("c", "N*s/m", 0.0, "axial contact damping", ge=0.0),
        Param("bl", "m", 0.0, "backlash (total axial play)", ge=0.0),
        Param("d0", "m", 0.0, "deflection at which the nut is centred (assembly offset)"),
        Param(
            "friction",
            "",
            "efficiency",
            "thread friction given by efficiencies or by a friction coefficient",
            kind="choice",
            choices=FRICTION_MODELS,
        ),
        Param(
            "hand",
            "",
            "right",
            "thread hand (left reverses the kinematics)",
            kind="choice",
            choices=HANDS,
        ),
        Param("eta_d", "1", 1.0, "efficiency, screw driving the nut", gt=0.0, le=1.0),
        Param("eta_b", "1", 1.0, "efficiency, nut driving the screw (<= 0: self-locking)", le=1.0),
        Param("mu", "1", 0.1, "thread friction coefficient (friction = coefficient)", ge=0.0),
        Param("dm", "m", 0.02, "mean thread diameter (friction = coefficient)", gt=0.0),
        Param(
            "beta", "rad", 0.0, "thread flank half-angle (15 degree trapezoidal)", ge=0.0, lt=1.5
        ),
        Param("w_tr", "rad/s", 1e-2, "speed over which drive and back-drive blend", gt=0.0),
    )
    feedthrough = {
        "T": ("w", "theta", "v", "x", "va", "xa"),
        "F": ("w", "theta", "v", "x", "va", "xa"),
        "Fa": ("w", "theta", "v", "x", "va", "xa"),
        "d": ("theta", "x", "xa"),
        "xs": ("theta",),
    }

    @staticmethod
    def outputs(
        t,
        w,
        theta,
        v,
        x,
        va,
        xa,
        lead,
        k,
        c,
        bl,
        d0,
        friction,
        hand,
        eta_d,
        eta_b,
        mu,
        dm,
        beta,
        w_tr,
    ):
        r = -lead / TWO_PI if hand == 1.0 else lead / TWO_PI
        d = r * theta + x + xa - d0
        rate = r * w + v + va
        if bl == 0.0:
            force = k * d + c * rate
        else:
            half = 0.5 * bl
            if d > half:
                force = max(0.0, k * (d - half) + c * rate)
            elif d < -half:
                force = min(0.0, k * (d + half) + c * rate)
            else:
                force = 0.0
        if friction == 1.0:
            tan_lead = lead / (math.pi * dm)
            lam = math.atan(tan_lead)
            phi = math.atan(mu / math.cos(beta))
            inv_d = math.tan(lam + phi) / tan_lead
            back = math.tan(lam - phi) / tan_lead
        else:
            inv_d = 1.0 / eta_d
            back = eta_b
        rf = r * force
        # s > 0: the screw drives the nut, s < 0: the nut drives the screw; the factor passes
        # through 1 (no loss) at w = 0, so the blend never delivers more power than it takes
        s = math.tanh(w / w_tr) if rf >= 0.0 else -math.tanh(w / w_tr)
        torque = rf * (1.0 + (inv_d - 1.0) * max(s, 0.0) + (1.0 - back) * min(s, 0.0))
        return (torque, force, force, d, r * theta)
