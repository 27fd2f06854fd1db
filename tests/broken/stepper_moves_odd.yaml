blockflow: 1
blocks:
  motor: {type: STEPPER, params: {moves: [0.1 s, 240, 1 s]}}
  lag: {type: LAG1}
connections:
  - motor.out -> lag.in
experiment: {t_end: 1 s, print_interval: 10 ms}
