# yaml-language-server: $schema=../blockflow.schema.json
blockflow: 1
name: fig11_signal_feedback
description: >
  Digital hydraulic cylinder, displacement-signal feedback equivalent model (Ma, Hao, Gao 2025,
  Fig. 11) with the benchmark parameters of shared/spec/benchmark.md. A stepper pulse source
  (240 pulses out, hold, 240 back) turns into the spool command x_m through the screw lead; the
  piston displacement x_p, read by a displacement sensor, is subtracted as a signal
  (x_v = x_m - sigma x_p); XVLC01 imposes x_v on the spool of a three-way valve (BAO011 meters
  P->A for x_v > 0, BAO012 meters A->T for x_v < 0, clearance-limited areas) feeding the cap
  chamber of a differential cylinder (BAP12 cap face, BAF01 piston clearance with the seal
  friction, BAP11 annulus face held at supply pressure) that moves the piston/load mass
  (MECMAS21 with elastic end stops) against the loading cylinder's force.
  The spool is position-driven (XVLC01 is an ideal motion source), so its stroke limits are the
  saturation of the opening signal: a mass behind an imposed displacement would need a
  compliance AMESim's causality requires and the equivalent model does not have.
  Input form: --set form=ramp (the paper's slope source) or form=staircase (one jump per pulse).
parameters:
  # input: stepper motor and screw (paper Table 6, benchmark.md)
  form: ramp                      # ramp | staircase
  f: 400 Hz                       # pulse frequency
  pulses: 240                     # pulses per move (3 mm)
  step: 1.5 deg                   # motor step angle
  lead: 3 mm                      # spool screw pitch (per revolution)
  sigma: 1                        # feedback coefficient (single-stage screw)
  t0: 0.05 s                      # start of the extension
  t1: max(1.0 s, t0 + pulses / f + 0.35 s)   # start of the retraction (keeps the hold at 200 Hz)
  t2: max(2.0 s, t1 + pulses / f + 0.40 s)   # end of the run
  # plant
  D: 160 mm                       # bore
  d_rod: 100 mm                   # rod
  stroke: 220 mm
  d_spool: 18 mm                  # full annular port, w = pi d_spool
  spool_stroke: 2 mm              # spool travel limit either way (assumed)
  c: 5 um                         # radial clearance (assumed)
  ps: 9 MPa                       # supply
  pL: 3 MPa                       # loading-cylinder pressure (assumed load: 80 mm bore)
  dL: 80 mm
  load_dir: 1                     # +1: the load opposes extension; -1: it opposes retraction
  mass: 200 kg                    # moving mass (assumed)
  b: 5e4 N*s/m                    # viscous friction of piston and seals (assumed)
  friction: smooth                # piston dry friction: smooth (Fc tanh(v/v_eps)) | events (exact stick-slip)
  Fc: 0 N                         # piston Coulomb (sliding) friction
  Fs: Fc                          # piston static friction (stiction), >= Fc
  V0: 0.2 L                       # cap-chamber dead volume (assumed)
  Cd: 0.7                         # discharge coefficient (assumed)
  dp_tr: 1e4 Pa                   # laminar/turbulent transition of the orifice square root
  k_stop: 1e9 N/m                 # end stops (assumed): -1 mm and the stroke, push only
  c_stop: 1e5 N*s/m
  x_lo: -1 mm
  A1: pi/4 * D**2
  A2: pi/4 * (D**2 - d_rod**2)
  F_load: load_dir * pL * pi/4 * dL**2   # along -x (against extension) when load_dir = +1
  p_bal: (ps * A2 + F_load) / A1  # static balance: start pressure of the cap chamber
fluid:
  bulk_modulus: 1.7e9 Pa
  density: 850 kg/m^3
  viscosity: 40 mm^2/s
blocks:
  motor:      {type: STEPPER, params: {frequency: f, step_angle: step, form: form,
                                       moves: [[t0, pulses], [t1, -pulses]]}}
  command:    {type: GA00, params: {k: lead / (2 * pi)}}     # x_m = lead theta / (2 pi)
  feedback:   {type: GA00, params: {k: sigma}}                # x_f = sigma x_p
  error:      {type: JUN3M, params: {signs: "+-+"}}            # x_v = x_m - x_f
  limit:      {type: SAT0, params: {lower: -spool_stroke, upper: spool_stroke}}
  drive:      {type: XVLC01, params: {tau: 0.1 ms}}
  pa:         {type: BAO011, params: {d: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  at:         {type: BAO012, params: {d: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  spool_end:  {type: F000}
  supply:     {type: PS000, params: {p_s: ps}}
  tank:       {type: TK000}
  cap:        {type: BHC11, params: {V0: V0, p0: p_bal}}
  piston:     {type: MECMAS21, params: {m: mass, friction: friction, Fc: Fc, Fs: Fs, stops: elastic,
                                        xmin: x_lo, xmax: stroke, kc: k_stop, cc: c_stop}}
  cap_face:   {type: BAP12, params: {D: D}}
  gap:        {type: BAF01, params: {D: D, c: 0 m, b: b}}
  rod_face:   {type: BAP11, params: {D: D, d: d_rod}}
  load_value: {type: CONS00, params: {k: F_load}}
  load:       {type: FORC}
  position:   {type: XVSG0, params: {gx: -1}}                 # port 2 of the mass carries -x
connections:
  # input and displacement feedback: x_v = x_m - sigma x_p
  - motor.out -> command.in
  - command.out -> error.in1
  - position.x -> feedback.in
  - feedback.out -> error.in2
  - error.out -> limit.in
  - limit.out -> drive.in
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
  - piston.p2 -> position.p1
experiment:
  t_end: t2
  print_interval: 0.1 ms
  solver: lsoda
  rtol: 1e-8
outputs: [motor.theta, command.y, piston.x, piston.v, error.y, cap.p, pa.q, at.q, pa.area,
          at.area, cap_face.Fp, rod_face.Fp, gap.Ff, piston.Fstop]
views:
  - title: spool command x_m and piston displacement x_p
    variables: [command.y, piston.x]
    unit: mm
  - title: valve opening x_v = x_m - x_p
    variables: [error.y]
    unit: um
  - title: valve areas
    variables: [pa.area, at.area]
    unit: mm^2
  - title: cap-chamber pressure
    variables: [cap.p]
    unit: MPa
  - title: flows P->A and A->T into the cap chamber
    variables: [pa.q, at.q]
    unit: L/min
  - title: piston forces
    variables: [cap_face.Fp, rod_face.Fp, gap.Ff, piston.Fstop]
    unit: kN
