# yaml-language-server: $schema=../blockflow.schema.json
blockflow: 1
name: detailed_screw_feedback
description: >
  Digital hydraulic cylinder, the "traditional" detailed screw-feedback model (the paper's
  reference [12], Ma, Hao, Gao 2025, section 2) with the benchmark parameters of
  shared/spec/benchmark.md, the same plant as fig11_signal_feedback. The stepper pulse source
  `motor` commands the stator field of STEPMOT, which pulls the rotor (RL02: rotor, coupling and
  spool rotary inertia) after it; the spool is the screw of SCREW0, whose nut is fixed to the
  piston, so the valve opening is made by the screw-nut pair itself: no displacement sensor, no
  signal junction, no equivalent feedback. The spool (MECMAS21: mass, viscous friction, elastic
  stroke limits in the fixed valve body) carries the two metering edges BAO011 (P->A) and
  BAO012 (A->T) as in fig11; SCREW0's port 3 takes the spool's axial motion and port 2 the
  piston's, so the thread's contact force (stiffness, damping, backlash) acts between spool and
  piston (a tiny reaction on the piston) and its torque, through the thread efficiencies, loads
  the rotor.
  Kinematics: the body is fixed; the spool's axis (x_v, positive opening P->A) points against
  the piston's extension. The pair's deflection is d = x_r - x_p - x_v (x_r = lead theta_r / 2pi,
  theta_r the rotor angle), so the rigid screw gives x_v = x_r - x_p = x_m - x_f with sigma = 1;
  the left-hand thread (hand: left) is what makes this negative feedback with the motor's
  positive direction as STEPMOT -> RL02 -> SCREW0 passes it (the rotor reverses the angle
  between its ports). Loads on the spool: its viscous friction and inertia, and the steady jet
  forces of the two edges (flow_force on); its face areas are zero (d_rod = d: the pressure
  forces of a real spool cancel across its lands, which two metering edges alone do not model).
  With backlash bl the thread carries force only on a flank, |d| >= bl/2. At a hold both edges
  leak, the A->T jet (the larger pressure drop, p1 > ps/2) wins, and the net jet force Fn pushes
  the spool towards +x_v, so the thread holds it on its - flank at both holds: the hold error is
  x_m - x_p = x_v* - bl/2 - Fn/k_screw + r e, x_v* the leakage-balance opening of benchmark.md
  and e the rotor's static lag under the thread torque (a few nm); the reaction on the piston
  moves the balance pressure by Fn/A1 (~15 Pa). During a steady ramp the spool is at rest in the
  body, the thread carries the jet forces on its + flank (extending) or - flank (retracting), and
  the rotor lags the command by e = asin(Nr ((b_rotor + c_motor) W + r F/eta_d)/k_motor)/Nr, so
  the piston trails fig11 by r e + d, about 4.7 um (tests/test_detailed_model.py).
  `command` (x_m = lead theta / 2pi of the pulse source) is kept for the report only; the
  dynamics do not use it. Input form: --set form=ramp or form=staircase.
parameters:
  # input: stepper motor and screw (paper Table 6, benchmark.md)
  form: ramp                      # ramp | staircase
  f: 400 Hz                       # pulse frequency
  pulses: 240                     # pulses per move (3 mm)
  step: 1.5 deg                   # motor step angle
  lead: 3 mm                      # spool screw pitch (per revolution)
  sigma: 1                        # feedback coefficient: 1, the nut rides on the piston (report only)
  t0: 0.05 s                      # start of the extension
  t1: max(1.0 s, t0 + pulses / f + 0.35 s)   # start of the retraction (keeps the hold at 200 Hz)
  t2: max(2.0 s, t1 + pulses / f + 0.40 s)   # end of the run
  # stepper motor and rotor (assumed)
  Nr: 360 deg / (4 * step)        # rotor teeth of a hybrid stepper with this full step (60)
  k_motor: 30 N*m/rad             # holding stiffness (keeps step at 400-600 Hz with J_rotor)
  c_motor: 0.02 N*m*s/rad         # electrical damping (rotor mode overdamped, zeta 1.3)
  J_rotor: 2e-6 kg*m**2           # rotor + coupling + spool rotary inertia
  b_rotor: 1e-5 N*m*s/rad         # bearing friction
  # screw-nut pair (assumed; paper Table 6: outer diameter 20 mm, pitch 3 mm)
  k_screw: 2e7 N/m                # axial contact stiffness of thread and bearings
  c_screw: 200 N*s/m              # axial contact damping
  backlash: 2 um                  # total axial play of the nut
  mu_screw: 0.1                   # thread friction coefficient (steel on bronze, oiled)
  dm_screw: 18.5 mm               # mean thread diameter (20 mm - pitch / 2)
  flank: 15 deg                   # flank half-angle (trapezoidal thread)
  # spool (assumed)
  m_spool: 20 g                   # spool mass
  cv_spool: 8 N*s/m               # oil-film shear mu pi d L / c (L ~ 20 mm land length)
  flow_force: "on"                # steady jet forces on the metering edges (on | off)
  jet: 69 deg                     # jet angle of the flow force (sharp-edged spool port)
  # plant (as fig11)
  D: 160 mm                       # bore
  d_rod: 100 mm                   # rod
  stroke: 220 mm
  d_spool: 18 mm                  # full annular port, w = pi d_spool
  spool_stroke: 2 mm              # spool travel limit either way (assumed)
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
  command:    {type: GA00, params: {k: lead / (2 * pi)}}     # x_m = lead theta / (2 pi), report
  stator:     {type: STEPMOT, params: {k: k_motor, Nr: Nr, c: c_motor}}
  rotor:      {type: RL02, params: {J: J_rotor, b: b_rotor}}
  screw:      {type: SCREW0, params: {lead: lead, k: k_screw, c: c_screw, bl: backlash,
                                      hand: left, friction: coefficient, mu: mu_screw,
                                      dm: dm_screw, beta: flank}}
  spool:      {type: MECMAS21, params: {m: m_spool, cv: cv_spool, friction: smooth,
                                        stops: elastic, xmin: -spool_stroke,
                                        xmax: spool_stroke}}
  pa:         {type: BAO011, params: {d: d_spool, d_rod: d_spool, c: c, Cq: Cd, dp_tr: dp_tr,
                                      flow_force: flow_force, theta: jet}}
  at:         {type: BAO012, params: {d: d_spool, d_rod: d_spool, c: c, Cq: Cd, dp_tr: dp_tr,
                                      flow_force: flow_force, theta: jet}}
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
connections:
  # input: pulses -> stator field -> rotor -> screw (the spool's rotation)
  - motor.out -> command.in
  - motor.out -> stator.cmd
  - stator.shaft -> rotor.p1
  - rotor.p2 -> screw.screw
  # spool: screw (axial side) -> spool mass -> P->A edge -> A->T edge (mirrored) -> free end
  - screw.axial -> spool.p2
  - spool.p1 -> pa.m3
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
  # the feedback nut rides on the piston
  - piston.p2 -> screw.nut
experiment:
  t_end: t2
  print_interval: 0.1 ms
  solver: lsoda
  rtol: 1e-8
outputs: [motor.theta, command.y, rotor.theta, stator.e, screw.d, screw.F, screw.T, spool.x,
          spool.v, piston.x, piston.v, cap.p, pa.q, at.q, pa.area, at.area, cap_face.Fp,
          rod_face.Fp, gap.Ff, piston.Fstop, spool.Fstop]
