# yaml-language-server: $schema=../blockflow.schema.json
blockflow: 1
name: valve_cylinder_draft
description: >
  Benchmark plant (/work/shared/spec/benchmark.md) built from HCD elements: a three-way valve
  (BAO011 meters P->A for x_v > 0, BAO012 meters A->T for x_v < 0, both clearance-limited) whose
  spool is driven through XVLC01 by the error x_v = x_m - x_p (JUN3M, displacement of the piston
  read by XVSG0), and a cylinder built as mass -> BAP12 (cap face) -> BAF01 (piston clearance,
  seal friction b) -> BAP11 (annulus face) -> load force.  The cap chamber is BHC11
  (V = V0 + A1 x_p); the annulus is held at supply pressure.  The spool command x_m is constant:
  the piston settles where the leakage through the two edges balances,
  (x_v^2 + c^2)/c^2 = p1/(p_s - p1) at p1 = (p_s A2 + F_load)/A1.
parameters:
  D: 160 mm                       # bore
  d_rod: 100 mm                   # rod
  d_spool: 18 mm                  # spool: full annular port, w = pi d_spool
  c: 5 um                         # radial clearance (assumed)
  ps: 9 MPa                       # supply
  pL: 3 MPa                       # loading-cylinder pressure (assumed)
  dL: 80 mm                       # loading-cylinder bore (assumed)
  mass: 200 kg                     # moving mass (assumed)
  b: 5e4 N*s/m                    # viscous friction of piston and seals (assumed)
  V0: 0.2 L                       # cap-chamber dead volume (assumed)
  Cd: 0.7                         # discharge coefficient (assumed)
  dp_tr: 1e4 Pa                   # laminar/turbulent transition of the orifice sqrt
  x_m: 1 mm                       # constant spool command
  A1: pi/4 * D**2
  A2: pi/4 * (D**2 - d_rod**2)
  F_load: pL * pi/4 * dL**2
  p_bal: (ps * A2 + F_load) / A1  # static balance pressure (start value of the cap chamber)
fluid:
  bulk_modulus: 1.7e9 Pa
  density: 850 kg/m^3
  viscosity: 40 mm^2/s
blocks:
  command:    {type: CONS00, params: {k: x_m}}
  error:      {type: JUN3M, params: {signs: "+-+"}}
  drive:      {type: XVLC01, params: {tau: 0.1 ms}}
  pa:         {type: BAO011, params: {d: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  at:         {type: BAO012, params: {d: d_spool, c: c, Cq: Cd, dp_tr: dp_tr}}
  spool_end:  {type: F000}
  supply:     {type: PS000, params: {p_s: ps}}
  tank:       {type: TK000}
  cap:        {type: BHC11, params: {V0: V0, p0: p_bal}}
  piston:     {type: MAS002, params: {m: mass}}
  cap_face:   {type: BAP12, params: {D: D}}
  gap:        {type: BAF01, params: {D: D, c: 0 m, b: b}}
  rod_face:   {type: BAP11, params: {D: D, d: d_rod}}
  load_value: {type: CONS00, params: {k: F_load}}
  load:       {type: FORC}
  position:   {type: XVSG0, params: {gx: -1}}
connections:
  # displacement feedback: x_v = x_m - x_p
  - command.out -> error.in1
  - position.x -> error.in2
  - error.out -> drive.in
  # spool chain: drive -> P->A edge -> A->T edge (reversed causality: mirrored) -> free end
  - drive.p2 -> pa.m3
  - pa.m4 -> at.m4
  - at.m3 -> spool_end.p1
  - supply.p1 -> pa.p1
  - pa.p2 -> cap.p1
  - tank.p1 -> at.p1
  - at.p2 -> cap.p1
  # cylinder chain: mass -> cap face -> piston clearance -> annulus face -> load
  - piston.p2 -> cap_face.m3
  - cap_face.p1 -> cap.p1
  - cap_face.m2 -> gap.m3
  - gap.p1 -> cap.p1
  - gap.p2 -> supply.p1
  - gap.m4 -> rod_face.m2
  - rod_face.p1 -> supply.p1
  - rod_face.m3 -> load.p2
  - load_value.out -> load.in
  - piston.p1 -> position.p1
experiment:
  t_end: 0.4 s
  print_interval: 1 ms
  solver: lsoda
  rtol: 1e-9
outputs: [error.y, position.sx, piston.v, cap.p, cap.V, pa.q, at.q, pa.area, at.area,
          cap_face.Fp, rod_face.Fp, gap.Ff, drive.F]
