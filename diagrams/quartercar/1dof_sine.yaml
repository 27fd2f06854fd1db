# yaml-language-server: $schema=../../blockflow.schema.json
blockflow: 1
name: quartercar_1dof_sine
description: >
  AMESim 1-DOF model (8100769_Deel1_1dof_sine): a 1 Hz, 50 mm sine displacement through
  XVLC01 drives an 800 kg mass over a spring-damper.  Reference:
  tests/data/amesim-quartercar/results/8100769_Deel1_1dof_sine_amesim.csv.gz (variable step, tolerance 1e-7).
blocks:
  sine:   {type: SIN0, params: {f: 1 Hz, level0: 0, a: 0.05, phi: 0 deg}}
  road:   {type: XVLC01, params: {tau: 0.1 ms, V0: 0 m/s}}
  spring: {type: SD0000A, params: {k: 400000 N/m, c: 5000 N*s/m}}
  mass:   {type: MAS001, params: {m: 800 kg, theta: 0 deg}}
connections:
  - sine.out -> road.1
  - mass.1 -> spring.1
  - road.2 -> spring.2
experiment:
  t_end: 10 s
  print_interval: 10 ms
  solver: lsoda
  rtol: 1e-7
outputs: [sine.output, spring.F1, spring.F2, spring.Fs, spring.x, spring.kval, road.v, road.x,
          mass.v, mass.x, mass.a]
