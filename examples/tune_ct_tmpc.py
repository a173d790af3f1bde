"""Offline tuning of CT-TMPC's Q and R for the genset (docs/method.md §4, paper §V.C).

Q = L_Q L_Qᵀ, R = L_R L_Rᵀ are tuned by Nelder–Mead to minimise the cumulative economic cost of
a 150 s closed loop on a random power reference, with the controller's own linear model as the
plant. The result is recorded in ``python/rempc/experiments/data/ct_tmpc_weights.json``, which
``rempc reproduce`` loads instead of retuning.

Run: ``python examples/tune_ct_tmpc.py [--maxiter 150] [--out PATH]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rempc.experiments.paper import (
    TUNING_FILE,
    PaperSettings,
    default_tracking_weights,
    genset_setup,
    with_disturbance_box,
)
from rempc.experiments.reference import random_power_reference
from rempc.tuning import tune_tracking_weights


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--maxiter", type=int, default=150)
    ap.add_argument("--duration", type=float, default=150.0)
    ap.add_argument("--seed", type=int, default=42)
    ap.add_argument("--out", type=Path, default=TUNING_FILE)
    args = ap.parse_args()
    s = PaperSettings()
    setup = genset_setup(s.op_kw, s.psi)
    wb = np.asarray(s.w0_hi)
    model = with_disturbance_box(setup.model, -wb, wb)
    qv = np.zeros(model.n)
    qv[:3] = s.qv
    Q0, R0 = default_tracking_weights(model)
    ref = random_power_reference(args.duration, seed=args.seed, start_kw=20.0)
    if args.out.exists():
        args.out.unlink()  # this script always retunes
    res = tune_tracking_weights(model, setup.cost, ref, N=s.N, QV=np.diag(qv),
                                RV=s.rv * np.eye(model.m), Q0=Q0, R0=R0, maxiter=args.maxiter,
                                path=args.out)
    print(f"cost {res.initial_cost:.6g} -> {res.cost:.6g} in {res.n_evaluations} closed loops, "
          f"{res.elapsed_s:.0f} s; saved to {args.out}")


if __name__ == "__main__":
    main()
