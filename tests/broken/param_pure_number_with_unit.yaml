blockflow: 1
blocks:
  ps: {type: PS000, params: {p_s: 1 MPa}}
  o: {type: OR000, params: {Cq: 0.7 mm}}
  tk: {type: TK000}
connections:
  - ps.1 -> o.1
  - o.2 -> tk.1
experiment: {t_end: 1 s, print_interval: 10 ms}
