# yaml-language-server: $schema=../blockflow.schema.json
blockflow: 1
name: fig15_sleeve_mass
description: >
  Digital hydraulic cylinder, valve-sleeve follow-up model with the spool as a MASS inside the
  movable sleeve (Ma, Hao, Gao 2025, Fig. 15: BRO011/BRO012, MAS011RT, VELC02, FVXSG1). Plant,
  parameters, sleeve drive and experiment are those of fig15_sleeve_followup (and fig11); the
  difference is the spool: here it is the paper's MAS011RT element (20 g spool whose relative
  stops act against the sleeve; spool.p1 -> lands' spool chain, the sleeve drive -> spool.s3,
  spool.s4 -> lands' sleeve chain, so the lands' opening h is MAS011RT's xr).
  Why a spring between command and spool (causality): the stepper command x_m = lead theta /
  (2 pi) is an imposed motion (XVLC01 produces v, x), and a mass produces its own v, x at its
  ports, so XVLC01 cannot sit directly on spool.p2 (two producers of one motion). A force
  element must sit between: here a stiff spring-damper SD0000A (k_couple = 1e8 N/m, critically
  damped: c_couple = 2 zeta sqrt(k_couple m_spool), zeta = 1, about 2.8 kN*s/m; spool natural
  frequency sqrt(k/m) = 11 kHz, far above the piston loop), standing for the stiffness of the
  screw-nut drive of the real spool (diagrams/detailed_screw_feedback.yaml models that one).
  What it costs: the spool follows the command dynamically, not exactly - it lags at every
  acceleration of x_m (ramp start/stop, every staircase jump), and the damper sees XVLC01's
  lagged velocity (tau 0.1 ms), so behind a velocity step V the lag integrates to
  V (m/k + 2 zeta tau sqrt(m/k)), i.e. ~1/sqrt(k_couple): measured max |x_p - x_p(fig15)|
  6.0e-9 m (ramp) and 4.2e-8 m (staircase) at 1e8 N/m, 5.7e-10 / 4.6e-9 m at 1e10 N/m; and
  the stiff spool mode makes it solve 1.3x (ramp) to 3x (staircase) slower than fig15. Statically it is exact when no steady force acts on the spool: the lands are
  pressure-balanced (d_rod = d_spool: no land-face pressure force, as a real spool with
  pressure on both faces of each land; flow forces off, no film shear cr = 0), so at rest the
  spring carries no force and the spool stands exactly at x_m; the hold error is the
  leakage-balance opening of benchmark.md, as in fig11 and fig15.
  The relative stops of MAS011RT sit at +-spool_stroke (fig11's SAT0 limit), compliant
  (k_stop, c_stop); the opening stays below 0.1 mm in these experiments, so they are never hit.
  Input form: --set form=ramp (the paper's slope source) or form=staircase (one jump per pulse).
parameters:
  # input: stepper motor and screw (paper Table 6, benchmark.md)
  form: ramp                      # ramp | staircase
  f: 400 Hz                       # pulse frequency
  pulses: 240                     # pulses per move (3 mm)
  step: 1.5 deg                   # motor step angle
  lead: 3 mm                      # spool screw pitch (per revolution)
  sigma: 1                        # feedback coefficient (single-stage screw)
  # scale factor of the sleeve follow-up (paper section 2): k = 1 single-stage screw feedback;
  # two-stage screw: k = ta / tb (spool-screw pitch over ball-screw pitch), i.e. replace the
  # next line by `k: ta / tb` (or --set k='ta / tb'); the piston then settles at x_m / k
  k: sigma
  ta: lead                        # spool-screw pitch (two-stage screw)
  tb: 6 mm                        # ball-screw pitch (two-stage screw; assumed example value)
  tau_sl: 1 ms                    # sleeve drive: decay time of a sleeve/piston position mismatch
  t0: 0.05 s                      # start of the extension
  t1: max(1.0 s, t0 + pulses / f + 0.35 s)   # start of the retraction (keeps the hold at 200 Hz)
  t2: max(2.0 s, t1 + pulses / f + 0.40 s)   # end of the run
  # plant
  D: 160 mm                       # bore
  d_rod: 100 mm                   # rod
  stroke: 220 mm
  d_spool: 18 mm                  # full annular port, w = pi d_spool
  spool_stroke: 2 mm              # relative spool/sleeve stops of MAS011RT (fig11's SAT0 limit)
  # spool mass and its drive coupling (see the description: causality)
  m_spool: 20 g                   # spool mass (assumed)
  k_couple: 1e8 N/m               # stiffness of the command -> spool coupling (SD0000A)
  zeta_couple: 1                  # its damping ratio (critically damped)
  c_couple: 2 * zeta_couple * sqrt(k_couple * m_spool)
  c: 5 um                         # radial clearance (assumed)
  ps: 9 MPa                       # supply
  pL: 3 MPa                       # loading-cylinder pressure (assumed load: 80 mm bore)
  dL: 80 mm
  mass: 200 kg                    # moving mass (assumed)
  b: 5e4 N*s/m                    # viscous friction of piston and seals (assumed)
  V0: 0.2 L                       # cap-chamber dead volume (assumed)
  Cd: 0.7                         # discharge coefficient (assumed)
  dp_tr: 1e4 Pa                   # laminar/turbulent transition of the orifice square root
  k_stop: 1e9 N/m                 # end stops (assumed): -1 mm and the stroke, push only
  c_stop: 1e5 N*s/m
  x_lo: -1 mm
  A1: pi/4 * D**2
  A2: pi/4 * (D**2 - d_rod**2)
  F_load: pL * pi/4 * dL**2
  p_bal: (ps * A2 + F_load) / A1  # static balance: start pressure of the cap chamber
fluid:
  bulk_modulus: 1.7e9 Pa
  density: 850 kg/m^3
  viscosity: 40 mm^2/s
blocks:
  motor:        {type: STEPPER, params: {frequency: f, step_angle: step, form: form,
                                         moves: [[t0, pulses], [t1, -pulses]]}}
  command:      {type: GA00, params: {k: lead / (2 * pi)}}    # x_m = lead theta / (2 pi)
  drive:        {type: XVLC01, params: {tau: 0.1 ms}}         # imposed command motion x_m
  coupling:     {type: SD0000A, params: {k: k_couple, c: c_couple}}   # force element (causality)
  spool:        {type: MAS011RT, params: {m: m_spool, cr: 0 N*s/m, xmin: -spool_stroke,
                                          xmax: spool_stroke, ks: k_stop, cs: c_stop}}
  # sleeve-type valve: spool chain drive -> coupling -> spool mass -> pa (3->4) -> at (4->3) ->
  # free end; sleeve chain sleeve -> sleeve_sense -> spool (s3->s4) -> pa (5->6) -> at (6->5)
  # -> free end; pressure-balanced lands (d_rod = d_spool: no land-face force on the spool)
  pa:           {type: BRO011, params: {d: d_spool, d_rod: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  at:           {type: BRO012, params: {d: d_spool, d_rod: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  spool_end:    {type: F000}
  sleeve_end:   {type: F000}
  # sleeve drive: piston rod signals -> scale factor k -> sleeve velocity
  rod:          {type: FVXSG1}                                # piston v_p, x_p as signals
  kv:           {type: GA00, params: {k: k}}                  # k v_p
  kx:           {type: GA00, params: {k: k}}                  # k x_p
  mismatch:     {type: JUN3M, params: {signs: "+-+"}}         # k x_p - x_sl
  pin:          {type: GA00, params: {k: 1 / tau_sl}}
  sleeve_speed: {type: JUN3M, params: {signs: "+++"}}         # k v_p + (k x_p - x_sl)/tau_sl
  sleeve:       {type: VELC02, params: {x0: 0 m}}
  sleeve_sense: {type: FVXSG1}                                # x_sl as a signal
  # hydraulics
  supply:       {type: PS000, params: {p_s: ps}}
  tank:         {type: TK000}
  cap:          {type: BHC11, params: {V0: V0, p0: p_bal}}
  # cylinder chain (fig11's): piston mass -> cap face -> clearance -> annulus face -> rod -> load
  piston:       {type: MECMAS21, params: {m: mass, friction: smooth, stops: elastic,
                                          xmin: x_lo, xmax: stroke, kc: k_stop, cc: c_stop}}
  piston_end:   {type: F000}
  cap_face:     {type: BAP12, params: {D: D}}
  gap:          {type: BAF01, params: {D: D, c: 0 m, b: b}}
  rod_face:     {type: BAP11, params: {D: D, d: d_rod}}
  load_value:   {type: CONS00, params: {k: F_load}}
  load:         {type: FORC}
connections:
  # spool: x_m -> spring-damper -> spool mass -> lands
  - motor.out -> command.in
  - command.out -> drive.in
  - drive.p2 -> coupling.p1
  - coupling.p2 -> spool.p2
  - spool.p1 -> pa.m3
  - pa.m4 -> at.m4
  - at.m3 -> spool_end.p1
  # sleeve: x_sl = k x_p
  - rod.v -> kv.in
  - rod.x -> kx.in
  - kx.out -> mismatch.in1
  - sleeve_sense.x -> mismatch.in2
  - mismatch.out -> pin.in
  - kv.out -> sleeve_speed.in1
  - pin.out -> sleeve_speed.in2
  - sleeve_speed.out -> sleeve.in
  - sleeve.p2 -> sleeve_sense.p1
  - sleeve_sense.p2 -> spool.s3
  - spool.s4 -> pa.m5
  - pa.m6 -> at.m6
  - at.m5 -> sleeve_end.p1
  # valve ports
  - supply.p1 -> pa.p1
  - pa.p2 -> cap.p1
  - tank.p1 -> at.p1
  - at.p2 -> cap.p1
  # cylinder chain
  - piston.p1 -> cap_face.m3
  - piston.p2 -> piston_end.p1
  - cap_face.p1 -> cap.p1
  - cap_face.m2 -> gap.m3
  - gap.p1 -> cap.p1
  - gap.p2 -> supply.p1
  - gap.m4 -> rod_face.m2
  - rod_face.p1 -> supply.p1
  - rod_face.m3 -> rod.p1
  - rod.p2 -> load.p2
  - load_value.out -> load.in
experiment:
  t_end: t2
  print_interval: 0.1 ms
  solver: lsoda
  rtol: 1e-8
outputs: [motor.theta, command.y, spool.x, spool.v, spool.xr, spool.R, coupling.F1, piston.x,
          piston.v, pa.h, sleeve.x, sleeve.v, cap.p, pa.q,
          at.q, pa.area, at.area, cap_face.Fp, rod_face.Fp, gap.Ff, piston.Fstop]
