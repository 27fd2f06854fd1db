blockflow: 1
blocks:
  src: {type: CONS00, params: {k: 1}}
  f: {type: FX00, params: {expr: 'sin(u, u)'}}
  lag: {type: LAG1}
connections:
  - src.out -> f.in
  - f.out -> lag.in
experiment: {t_end: 1 s, print_interval: 10 ms}
