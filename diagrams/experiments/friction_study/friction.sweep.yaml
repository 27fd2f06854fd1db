# Positioning error against the piston's Coulomb friction (0-5 kN) and stiction (Fs = 1, 1.5,
# 2 Fc), at 5 and 9 MPa supply, 3 MPa load (66 runs; Fc = 0 appears once per Fs, the same run).
# run_study.py runs it as
#   blockflow sweep diagrams/fig11_signal_feedback.yaml \
#     --sweep-file diagrams/experiments/friction_study/friction.sweep.yaml \
#     --set friction=events --set experiment.max_step=1ms --backend compiled --no-traces
sweep:
  mode: grid
  values:
    ps: [5 MPa, 9 MPa]
    Fc: [0 N, 500 N, 1 kN, 1.5 kN, 2 kN, 2.5 kN, 3 kN, 3.5 kN, 4 kN, 4.5 kN, 5 kN]
    Fs: [Fc, 1.5 * Fc, 2 * Fc]
# The hold error, signed as the predictor gives it: the mean of e = x_m - x_p over the last
# 0.1 s of each hold, and the largest piston speed there (0 once the piston is stuck).
metrics:
  e_ext: {of: command.y - piston.x, kind: mean, window: [t1 - 0.1 s, t1]}
  e_ret: {of: command.y - piston.x, kind: mean, window: [t2 - 0.1 s, t2]}
  v_ext: {of: piston.v, abs: true, kind: max, window: [t1 - 0.1 s, t1]}
  v_ret: {of: piston.v, abs: true, kind: max, window: [t2 - 0.1 s, t2]}
