blockflow: 1
blocks:
  src: {type: CONS00}
  tf: {type: TF0, params: {num: [1, 2, 3], den: [1, 1]}}
connections:
  - src.out -> tf.in
experiment: {t_end: 1 s, print_interval: 10 ms}
