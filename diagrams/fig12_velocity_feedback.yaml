# yaml-language-server: $schema=../blockflow.schema.json
blockflow: 1
name: fig12_velocity_feedback
description: >
  Digital hydraulic cylinder, velocity-signal feedback variant of the equivalent model (Ma, Hao,
  Gao 2025, Fig. 12) with the benchmark parameters of shared/spec/benchmark.md: the plant, the
  parameters and the experiment of fig11_signal_feedback.yaml, but the loop closes on velocities.
  The source gives the paper's constant-speed signal v_m (a UD00 piecewise-linear source:
  v_cmd = f lead step / (2 pi) during each move of the stepper program, 0 otherwise); the piston
  velocity, read by a velocity sensor (XVSG0 on port 2 of the piston mass), is subtracted as a
  signal (v_m - sigma v_p), and VELC02 drives the spool with that velocity, integrating it to
  the spool displacement x_v = integral of (v_m - sigma v_p) = x_m - sigma x_p (both start at 0).
  The three-way valve and the differential cylinder are fig11's (BAO011/BAO012 spool edges,
  BHC11 cap chamber, BAP12/BAF01/BAP11 piston chain, MECMAS21 piston/load mass, loading force).
  `motor` (STEPPER) and `command` (x_m = lead theta / (2 pi)) are not in the loop: they give the
  displacement command the reports compare x_p with; UD00's stages are the same program (start
  t0, pulses/f per move, retraction at t1), so x_m is exactly the integral of v_m in the ramp
  form. Differences from fig11: no saturation of the opening (VELC02 is an ideal integrating
  velocity source; the benchmark opening stays within micrometres, far inside fig11's 2 mm
  limit), and no XVLC01 lag state.
  Input form: fig12 is ramp-only in its loop. `form` is accepted and passed to `motor`, so
  --set form=staircase shows the staircase x_m on command.y, but the loop is always driven by the
  constant-speed signal: the paper's Fig. 12 source is a constant-speed signal; a staircase has
  no finite velocity (its derivative is a train of impulses), so a "pulse velocity" would be a
  modelling choice of a pulse width w the paper does not make; and rectangular pulses of width
  w = 1/f, one per pulse period, each carrying one step, are exactly the constant-speed signal,
  so in a velocity loop the staircase with period-wide pulses and the ramp coincide. (The format
  lets `form` reach only a choice parameter such as STEPPER's, whose ramp output is continuous,
  so one diagram cannot switch between an exact constant-speed signal and a narrow-pulse train.)
parameters:
  # input: stepper motor and screw (paper Table 6, benchmark.md)
  form: ramp                      # ramp | staircase (motor/command only; the loop is ramp-only)
  f: 400 Hz                       # pulse frequency
  pulses: 240                     # pulses per move (3 mm)
  step: 1.5 deg                   # motor step angle
  lead: 3 mm                      # spool screw pitch (per revolution)
  sigma: 1                        # feedback coefficient (single-stage screw)
  t0: 0.05 s                      # start of the extension
  t1: max(1.0 s, t0 + pulses / f + 0.35 s)   # start of the retraction (keeps the hold at 200 Hz)
  t2: max(2.0 s, t1 + pulses / f + 0.40 s)   # end of the run
  v_cmd: f * lead * step / (2 * pi)          # constant speed of the spool command (5 mm/s at 400 Hz)
  # plant
  D: 160 mm                       # bore
  d_rod: 100 mm                   # rod
  stroke: 220 mm
  d_spool: 18 mm                  # full annular port, w = pi d_spool
  spool_stroke: 2 mm              # spool travel limit either way (assumed; not enforced here)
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
  motor:      {type: STEPPER, params: {frequency: f, step_angle: step, form: form,
                                       moves: [[t0, pulses], [t1, -pulses]]}}
  command:    {type: GA00, params: {k: lead / (2 * pi)}}     # x_m = lead theta / (2 pi)
  speed:      {type: UD00, params: {t0: t0, y_before: 0,      # v_m: constant-speed signal
                                    stages: [[v_cmd, v_cmd, pulses / f],
                                             [0, 0, t1 - t0 - pulses / f],
                                             [-v_cmd, -v_cmd, pulses / f],
                                             [0, 0, 1 s]]}}   # UD00 holds the last end value
  feedback:   {type: GA00, params: {k: sigma}}                # v_f = sigma v_p
  error:      {type: JUN3M, params: {signs: "+-+"}}            # v_m - v_f
  drive:      {type: VELC02, params: {x0: 0 m}}               # spool: v = v_m - v_f, x = its integral
  pa:         {type: BAO011, params: {d: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  at:         {type: BAO012, params: {d: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  spool_end:  {type: F000}
  supply:     {type: PS000, params: {p_s: ps}}
  tank:       {type: TK000}
  cap:        {type: BHC11, params: {V0: V0, p0: p_bal}}
  piston:     {type: MECMAS21, params: {m: mass, friction: smooth, stops: elastic,
                                        xmin: x_lo, xmax: stroke, kc: k_stop, cc: c_stop}}
  cap_face:   {type: BAP12, params: {D: D}}
  gap:        {type: BAF01, params: {D: D, c: 0 m, b: b}}
  rod_face:   {type: BAP11, params: {D: D, d: d_rod}}
  load_value: {type: CONS00, params: {k: F_load}}
  load:       {type: FORC}
  velocity:   {type: XVSG0, params: {gv: -1}}                 # port 2 of the mass carries -v
connections:
  # input and velocity feedback: spool velocity v_m - sigma v_p
  - motor.out -> command.in
  - speed.out -> error.in1
  - velocity.v -> feedback.in
  - feedback.out -> error.in2
  - error.out -> drive.in
  # spool chain: drive -> P->A edge -> A->T edge (mirrored) -> free end
  - drive.p2 -> pa.m3
  - pa.m4 -> at.m4
  - at.m3 -> spool_end.p1
  - supply.p1 -> pa.p1
  - pa.p2 -> cap.p1
  - tank.p1 -> at.p1
  - at.p2 -> cap.p1
  # cylinder chain: piston mass -> cap face -> piston clearance -> annulus face -> load
  - piston.p1 -> cap_face.m3
  - cap_face.p1 -> cap.p1
  - cap_face.m2 -> gap.m3
  - gap.p1 -> cap.p1
  - gap.p2 -> supply.p1
  - gap.m4 -> rod_face.m2
  - rod_face.p1 -> supply.p1
  - rod_face.m3 -> load.p2
  - load_value.out -> load.in
  - piston.p2 -> velocity.p1
experiment:
  t_end: t2
  print_interval: 0.1 ms
  solver: lsoda
  rtol: 1e-8
outputs: [motor.theta, command.y, speed.y, piston.x, piston.v, error.y, drive.xs, cap.p, pa.q,
          at.q, pa.area, at.area, cap_face.Fp, rod_face.Fp, gap.Ff, piston.Fstop]
