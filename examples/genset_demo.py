"""Simulate the genset, reduce it, and save the engine plots (docs/genset.md).

Prints the fuel-optimal steady states with their time constants, times a 60 s plant run,
prints the reduced linear model and the output constraints of the controller, and writes two
PNG files into ``--out``: the steady-state maps and a full-vs-reduced step response.

Run: ``python examples/genset_demo.py [--out genset-demo-out] [--quick]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from rempc.engine import Genset, afr_polytope, constraints, plots, reduce


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--out",
        type=Path,
        default=Path("genset-demo-out"),
        help="folder for the PNG files, created if needed (default %(default)s)",
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="fewer operating points and coarser maps (a few seconds)",
    )
    args = ap.parse_args()
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        ap.error(f"--out {args.out}: cannot be created ({exc.strerror})")

    g = Genset()
    powers = (20.0, 57.0) if args.quick else (20.0, 30.0, 40.0, 50.0, 57.0)
    print(
        " P kW   N rpm  VGT %  t_d ms  tau Nm  p_im/p_em bar  n_t krpm  lambda  mdot_f g/s"
        "  BSFC g/kWh"
    )
    for p in powers:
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
    g.step(ss.x, ss.u)  # build the stepper once
    seconds = 10 if args.quick else 60
    t0 = time.process_time()
    x = ss.x.copy()
    for _ in range(10 * seconds):
        x = g.step(x, ss.u, 0.1)
    print(f"{seconds} s plant run at 0.1 s: {time.process_time() - t0:.3f} s CPU")

    rm = reduce(g, g.steady_state(40.0))
    np.set_printoptions(precision=4)
    print("A =\n", rm.A, "\nB =\n", rm.B)
    poly = afr_polytope(g, check_grid=(11, 9, 7)) if args.quick else afr_polytope(g)
    print(
        f"smoke polytope: {poly.H.shape[0]} planes, kept {poly.kept_fraction:.3f},"
        f" min lambda {poly.min_lambda:.4f}"
    )
    oc = constraints(rm, poly)
    print("Y rows:", *oc.row_names, sep="\n  ")

    maps, step = args.out / "genset_maps.png", args.out / "genset_step.png"
    if args.quick:
        plots.steady_state_maps(g, maps, powers_kw=[20.0, 57.0], speeds_rpm=[1500.0, 2500.0])
        plots.step_response(g, step, rm, t_end=1.0)
    else:
        plots.steady_state_maps(g, maps)
        plots.step_response(g, step, rm)
    print(f"wrote {maps}")
    print(f"wrote {step}")


if __name__ == "__main__":
    main()
