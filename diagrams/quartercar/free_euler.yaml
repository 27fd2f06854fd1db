# yaml-language-server: $schema=../../blockflow.schema.json
blockflow: 1
name: quartercar_free_euler
description: >
  AMESim quarter-car (HEAD_Deel1_free_euler): free vibration from a 0.1 m body displacement,
  fixed-step explicit Euler h = 1 ms as AMESim ran it.  ground -> tyre -> wheel -> suspension
  -> body; reference tests/data/amesim-quartercar/results/HEAD_Deel1_free_euler.
blocks:
  ground:     {type: V001}
  tyre:       {type: SD0000A, params: {k: 300000 N/m, c: 1000 N*s/m}}
  wheel:      {type: MAS002, params: {m: 100 kg, theta: 0 deg}}
  suspension: {type: SD0000A, params: {k: 100000 N/m, c: 200 N*s/m}}
  body:       {type: MAS001, params: {m: 400 kg, theta: 0 deg, x0: 0.1 m}}
connections:
  - ground.1 -> tyre.1
  - tyre.2 -> wheel.1
  - wheel.2 -> suspension.1
  - suspension.2 -> body.1
experiment:
  t_end: 100 s
  print_interval: 10 ms
  solver: euler
  step: 1 ms
