"""Simulate the genset, reduce it, and save the engine plots.

Run: ``python examples/genset_demo.py``.
"""

import time

import numpy as np

from rempc.engine import Genset, afr_polytope, constraints, plots, reduce

g = Genset()
print(
    " P kW   N rpm  VGT %  t_d ms  tau Nm  p_im/p_em bar  n_t krpm  lambda  mdot_f g/s  BSFC g/kWh"
)
for p in (20.0, 30.0, 40.0, 50.0, 57.0):
    ss = g.steady_state(p)
    print(
        f"{p:5.0f} {ss.speed_rpm:7.0f} {ss.x[4]:6.1f} {ss.u[0]:7.3f} {ss.u[1]:7.1f}"
        f"   {ss.x[1] / 1e5:5.2f}/{ss.x[2] / 1e5:4.2f}   {ss.turbo_krpm:8.1f} {ss.lam:7.3f}"
        f" {ss.mdot_f * 1e3:10.3f} {ss.bsfc:10.1f}"
    )
    print(
        "      time constants:",
        ", ".join(f"{s} {t:.4g} s" for t, s in g.time_constants(ss.x, ss.u)),
    )

ss = g.steady_state(20.0)
u = g.steady_state(57.0).u
g.step(ss.x, u)  # build the stepper once
t0 = time.process_time()
x = ss.x.copy()
for _ in range(600):
    x = g.step(x, ss.u, 0.1)
print(f"60 s plant run at 0.1 s: {time.process_time() - t0:.3f} s CPU")

rm = reduce(g, g.steady_state(40.0))
np.set_printoptions(precision=4)
print("A =\n", rm.A, "\nB =\n", rm.B)
poly = afr_polytope(g)
print(
    f"smoke polytope: {poly.H.shape[0]} planes, kept {poly.kept_fraction:.3f},"
    f" min lambda {poly.min_lambda:.4f}"
)
oc = constraints(rm, poly)
print("Y rows:", *oc.row_names, sep="\n  ")
plots.steady_state_maps(g, "/tmp/genset_maps.png")
plots.step_response(g, "/tmp/genset_step.png", rm)
