blockflow: 1
blocks:
  aﬁ: {type: CONS00, params: {k: 1}}
  afi: {type: CONS00, params: {k: 2}}
experiment: {t_end: 1 s, print_interval: 10 ms}
