blockflow: 1
parameters:
  t_lag: 9**9**9**9 s
  t_two: 2 * t_lag
blocks:
  src: {type: CONS00, params: {k: 1}}
  lag: {type: LAG1, params: {tau: t_two}}
connections:
  - src.out -> lag.in
experiment: {t_end: 1 s, print_interval: 10 ms}
