blockflow: 1
blocks:
  src: {type: CONS00, params: {k: 1}}
  lag: {type: LAG1, params: {tau: 1 deg}}
connections:
  - src.out -> lag.in
experiment: {t_end: 1 s, print_interval: 10 ms}
