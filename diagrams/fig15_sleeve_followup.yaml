# yaml-language-server: $schema=../blockflow.schema.json
blockflow: 1
name: fig15_sleeve_followup
description: >
  Digital hydraulic cylinder, valve-sleeve follow-up equivalent model (Ma, Hao, Gao 2025,
  Figs. 5, 14, 15) with the plant, parameters and experiment of fig11_signal_feedback (the
  benchmark of shared/spec/benchmark.md). The stepper pulse source gives the spool command
  x_m = lead theta / (2 pi); XVLC01 imposes it on the SPOOL of a sleeve-type three-way valve
  (BRO011 meters P->A when the spool leads the sleeve, BRO012 is the mirrored A->T edge,
  clearance-limited areas). The piston motion is applied to the movable SLEEVE: FVXSG1 on the
  piston rod reads the piston velocity v_p and displacement x_p as signals, two GA00 gains put the
  scale factor k on them (kv, kx), and the sleeve drive VELC02 imposes the sleeve velocity
  k v_p + (k x_p - x_sl) / tau_sl, where x_sl is read by a second FVXSG1 in the sleeve drive:
  the velocity path moves the sleeve with the piston, the displacement path pins its position to
  k x_p (the mismatch decays with tau_sl and is zero from the start, since both start at 0).
  The valve opening is the relative displacement x_m - x_sl = x_m - k x_p (lands' h), the
  same negative feedback as fig11's signal x_m - sigma x_p: with k = 1 both models give the
  same piston trace. k = ta/tb models a two-stage screw (see the parameters).
  Deviations from the paper's sketch, and why: the spool and the sleeve are ideal motion
  sources (no spool mass), as fig11's XVLC01-driven spool is. MAS011RT (a force-driven spool
  mass between spool and sleeve) is not used: behind an imposed spool motion its mass needs a
  compliance (SD0000A) that AMESim's causality requires and the equivalent model does not have,
  and that compliance makes the spool lag the staircase command, so the model would no longer
  be the equivalent of fig11 (measured: a 20 g MAS011RT spool on a critically damped 1e10 N/m
  SD0000A is 4.6e-9 m off fig11 on the staircase, 5.7e-10 m on the ramp, and solves 6x slower). Hence also no relative spool/sleeve stop (fig11's SAT0 at
  +-spool_stroke): the opening stays below 0.1 mm in these experiments (k = 0.5 .. 2).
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
  spool_stroke: 2 mm              # spool travel limit (fig11's SAT0; no relative stop here, see above)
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
  drive:        {type: XVLC01, params: {tau: 0.1 ms}}         # spool motion x_s = x_m
  # sleeve-type valve: spool chain drive -> pa (3->4) -> at (4->3) -> free end,
  # sleeve chain sleeve -> sleeve_sense -> pa (5->6) -> at (6->5) -> free end
  pa:           {type: BRO011, params: {d: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  at:           {type: BRO012, params: {d: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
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
  # spool: x_s = x_m
  - motor.out -> command.in
  - command.out -> drive.in
  - drive.p2 -> pa.m3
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
  - sleeve_sense.p2 -> pa.m5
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
outputs: [motor.theta, command.y, piston.x, piston.v, pa.h, sleeve.x, sleeve.v, cap.p, pa.q,
          at.q, pa.area, at.area, cap_face.Fp, rod_face.Fp, gap.Ff, piston.Fstop]
