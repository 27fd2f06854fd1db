# The model options chosen for the Table 7 fit (diagrams/experiments/README.md says why), as a
# value file for fig11: blockflow run|fit diagrams/fig11_signal_feedback.yaml --set-file THIS.
# (.yml, not .yaml: the tests take every diagrams/**/*.yaml but *.sweep.yaml for a diagram.)
# The load opposes the extension, as Table 7's column headers read (the paper's words read the
# other way; shared/spec/paper-table7.md).
load_dir: 1
# The cap-end stop at x = 0: the piston's start position is against the cylinder's cap end (the
# benchmark's -1 mm left the return free to overshoot below zero).  Stiffness: the contact of
# the flat 160 mm piston face on the steel cap end, a rigid flat circular punch of radius a = D/2
# on an elastic half-space (Boussinesq): k = 2 a E*, with 1/E* = 2 (1 - nu^2)/E for two steel
# bodies, E = 210 GPa, nu = 0.3: 1.846e10 N/m.  The rod and barrel are in series with it and
# would soften it; they are left out (the contact alone is the upper bound of the stop's
# stiffness).  Damping: the benchmark's 1e5 N s/m (c_stop), push only.
x_lo: 0 mm
k_stop: D * 210 GPa / (2 * (1 - 0.3**2))
# No dry friction: Table 7's extension column sees the load and a Coulomb force only through
# their sum (pL dL^2/D^2 + Fc/A1 in the cap pressure at the hold), so it cannot tell Fc from dL;
# the paper lists no piston friction and names friction's effect on accuracy as open.
friction: smooth
Fc: 0 N
