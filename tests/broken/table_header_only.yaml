blockflow: 1
blocks:
  src: {type: TABLE0, params: {table: table_header_only.csv}}
  lag: {type: LAG1}
connections:
  - src.out -> lag.in
experiment: {t_end: 1 s, print_interval: 10 ms}
