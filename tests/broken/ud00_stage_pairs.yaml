blockflow: 1
blocks:
  u: {type: UD00, params: {stages: [[0, 1], [1, 2]]}}
  lag: {type: LAG1}
connections:
  - u.out -> lag.in
experiment: {t_end: 1 s, print_interval: 10 ms}
