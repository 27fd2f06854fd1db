# Predictor against simulation: fig11 with exact stick-slip friction on the piston over a grid
# of supply, load and valve clearance, two Coulomb forces (54 runs).  run_study.py runs it as
#   blockflow sweep diagrams/fig11_signal_feedback.yaml \
#     --sweep-file diagrams/experiments/friction_study/grid.sweep.yaml \
#     --set friction=events --set experiment.max_step=1ms --backend compiled --no-traces
# (max_step: see README.md, "The compiled stall") and compares each run with hold_error.py.
sweep:
  mode: grid
  values:
    ps: [5 MPa, 7 MPa, 9 MPa]
    pL: [3 MPa, 5 MPa, 7 MPa]
    c: [2 um, 5 um, 10 um]
    Fc: [500 N, 2 kN]
# The hold error, signed as the predictor gives it: the mean of e = x_m - x_p over the last
# 0.1 s of each hold, and the largest piston speed there (0 once the piston is stuck).
metrics:
  e_ext: {of: command.y - piston.x, kind: mean, window: [t1 - 0.1 s, t1]}
  e_ret: {of: command.y - piston.x, kind: mean, window: [t2 - 0.1 s, t2]}
  v_ext: {of: piston.v, abs: true, kind: max, window: [t1 - 0.1 s, t1]}
  v_ret: {of: piston.v, abs: true, kind: max, window: [t2 - 0.1 s, t2]}
