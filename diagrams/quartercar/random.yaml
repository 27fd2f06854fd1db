# yaml-language-server: $schema=../../blockflow.schema.json
blockflow: 1
name: quartercar_random
description: >
  AMESim quarter-car (b4b2525_Deel2_Random): random road input (SIGRAND0, 0..20 mm held for 0.1 s) replayed from AMESim's recorded output.  road -> tyre -> wheel(port 2) ; wheel(port 1) -> suspension -> body.  Reference:
  tests/data/amesim-quartercar/results/b4b2525_Deel2_Random_amesim.csv.gz (variable step, tolerance 1e-7).
blocks:
  random:     {type: TABLE0, params: {interp: hold, table: {file: data/random_road.csv, x: time, y: random@random}, period: 0.1 s}}
  road:       {type: XVLC01, params: {tau: 0.1 ms, V0: 0 m/s}}
  tyre:       {type: SD0000A, params: {k: 300000 N/m, c: 1000 N*s/m}}
  wheel:      {type: MAS002, params: {m: 100 kg, theta: 0 deg}}
  suspension: {type: SD0000A, params: {k: 100000 N/m, c: 200 N*s/m}}
  body:       {type: MAS001, params: {m: 400 kg, theta: 0 deg}}
connections:
  - random.out -> road.1
  - road.2 -> tyre.1
  - wheel.1 -> suspension.1
  - wheel.2 -> tyre.2
  - suspension.2 -> body.1
experiment:
  t_end: 10 s
  print_interval: 10 ms
  solver: lsoda
  rtol: 1e-7
outputs: [wheel.v, wheel.x, wheel.v2, wheel.x2, wheel.a, body.v, body.x, body.a,
          tyre.F1, tyre.F2, tyre.Fs, tyre.x, tyre.kval,
          suspension.F1, suspension.F2, suspension.Fs, suspension.x, suspension.kval,
          road.v, road.x, random.y]
