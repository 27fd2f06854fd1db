# yaml-language-server: $schema=../blockflow.schema.json
blockflow: 1
name: pump_orifice
description: A 10 cc/rev pump at 1500 rpm into a 1 L line, a 2 mm orifice to tank, a relief valve.
parameters:
  Dp: 10 cm**3/rev
  speed: 1500 rpm
  d_or: 2 mm
blocks:
  tank: {type: TK000}
  pump: {type: PU001, params: {Dp: Dp, n: speed}}
  line: {type: HV000, params: {V0: 1 L, beta: 17000 bar}}
  orifice: {type: OR000, params: {spec: diameter, d: d_or, Cq: 0.7, rho: 850 kg/m**3}}
  relief: {type: RV000, params: {p_crack: 200 bar}}
connections:
  - tank.1 -> pump.1
  - pump.2 -> line.1
  - line.1 -> orifice.1
  - orifice.2 -> tank.1
  - line.1 -> relief.1
  - relief.2 -> tank.1
outputs: [line.p, orifice.q, relief.q, pump.q]
experiment: {t_end: 0.5 s, print_interval: 1 ms}
