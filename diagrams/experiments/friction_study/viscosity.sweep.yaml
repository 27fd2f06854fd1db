# Positioning error against oil temperature: an ISO VG 46 mineral oil, kinematic viscosity by
# ASTM D341 (Walther) through 46 mm^2/s at 40 C and 6.8 mm^2/s at 100 C (hold_error.
# iso_vg46_viscosity; run_study.py checks every value below against it), density held at
# 850 kg/m^3; the piston clearance (BAF01 gap.c, laminar: its leak goes as c^3 / viscosity)
# sealed as in fig11 or 10-30 um; Coulomb friction 1 kN (36 runs).  run_study.py runs it as
#   blockflow sweep diagrams/fig11_signal_feedback.yaml \
#     --sweep-file diagrams/experiments/friction_study/viscosity.sweep.yaml \
#     --set friction=events --set experiment.max_step=1ms --backend compiled --no-traces
sweep:
  mode: grid
  values:
    #                 20 C          30 C         40 C      50 C         60 C
    fluid.viscosity: [133.84 mm^2/s, 75.394 mm^2/s, 46 mm^2/s, 29.973 mm^2/s, 20.623 mm^2/s,
    #                 70 C          80 C          90 C         100 C
                      14.847 mm^2/s, 11.103 mm^2/s, 8.572 mm^2/s, 6.8 mm^2/s]
    gap.c: [0 um, 10 um, 20 um, 30 um]
    Fc: [1 kN]
# The hold error, signed as the predictor gives it: the mean of e = x_m - x_p over the last
# 0.1 s of each hold, and the largest piston speed there (0 once the piston is stuck).
metrics:
  e_ext: {of: command.y - piston.x, kind: mean, window: [t1 - 0.1 s, t1]}
  e_ret: {of: command.y - piston.x, kind: mean, window: [t2 - 0.1 s, t2]}
  v_ext: {of: piston.v, abs: true, kind: max, window: [t1 - 0.1 s, t1]}
  v_ret: {of: piston.v, abs: true, kind: max, window: [t2 - 0.1 s, t2]}
