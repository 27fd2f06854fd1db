# The paper's Table 7 (experiment A) and the experiments it predicts (B, C), with the positioning
# error as a named choice.  blockflow fit reads the targets of some rows (the A rows' extension
# column: diagrams/experiments/table7.py) and predicts the others at the fitted values:
#   python3 diagrams/experiments/table7.py            # the fit and the prediction, in ./table7/
# The rows are those of paper_abc.sweep.yaml without its duplicates (A3 = B1, A1 = C2): a fit
# runs every targeted row at each evaluation, so each condition is run once.
sweep:
  sets:
    A1: {ps: 5 MPa, pL: 3 MPa, f: 400 Hz}
    A2: {ps: 7 MPa, pL: 3 MPa, f: 400 Hz}
    A3: {ps: 9 MPa, pL: 3 MPa, f: 400 Hz}
    B2: {ps: 9 MPa, pL: 5 MPa, f: 400 Hz}
    B3: {ps: 9 MPa, pL: 7 MPa, f: 400 Hz}
    C1: {ps: 5 MPa, pL: 3 MPa, f: 200 Hz}
    C3: {ps: 5 MPa, pL: 3 MPa, f: 600 Hz}
# The positioning error e = x_m - x_p (command.y - piston.x), three definitions (the paper gives
# none, shared/spec/paper-table7.md); each is a pair <move>_<choice> of metrics, ext_* after the
# 3 mm extension (its hold ends at t1), ret_* after the return (its hold ends at t2):
#   *_hold:   the settled hold mean, the time-weighted mean of |e| over the last 0.1 s of the
#             hold (paper_abc.sweep.yaml's ext_error and ret_error);
#   *_after:  |e| 20 ms after the last pulse of the move (about 2.4 time constants of fig11's
#             settling mode, -118.6 1/s at the hold): a reading before the piston has settled;
#   *_signed: the settled hold mean of e itself, signed: > 0 when the piston stops short of
#             the command after the extension or beyond it (below x = 0) after the return.
metrics:
  ext_hold: {of: command.y - piston.x, abs: true, kind: mean, window: [t1 - 0.1 s, t1]}
  ret_hold: {of: command.y - piston.x, abs: true, kind: mean, window: [t2 - 0.1 s, t2]}
  ext_after: {of: command.y - piston.x, abs: true, kind: final, window: [t0, t0 + pulses / f + 20 ms]}
  ret_after: {of: command.y - piston.x, abs: true, kind: final, window: [t1, t1 + pulses / f + 20 ms]}
  ext_signed: {of: command.y - piston.x, kind: mean, window: [t1 - 0.1 s, t1]}
  ret_signed: {of: command.y - piston.x, kind: mean, window: [t2 - 0.1 s, t2]}
