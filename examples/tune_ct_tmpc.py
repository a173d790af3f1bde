"""Offline tuning of CT-TMPC's Q and R for the genset (paper §V.C, docs/method.md §4).

Q = L_Q L_Qᵀ, R = L_R L_Rᵀ through Bryson-normalised Cholesky factors, starting from the Bryson
diagonal, chosen by a Powell search that stops on its tolerance to minimise the cumulative
economic cost of a closed loop on a 150 s random power reference (seed 42), with the
controller's own linear model as the plant (the paper's tuning). The controller uses the W of
the packaged record (the full reproduction's identified box).

The packaged record, ``python/rempc/experiments/data/ct_tmpc_weights.json``, is written only
with ``--overwrite-packaged``; otherwise ``--out DIR`` is required and the result goes to
``DIR/ct_tmpc_weights.json``. Nothing is ever deleted.

Run::

    python examples/tune_ct_tmpc.py --quick --out tune-out      # a short reference, seconds
    python examples/tune_ct_tmpc.py --out tune-out              # the paper's tuning, ~10 min
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from rempc.experiments.paper import (
    TUNING_FILE,
    PaperSettings,
    genset_setup,
    with_disturbance_box,
)
from rempc.experiments.reference import random_power_reference
from rempc.tuning import TuningResult, tune_tracking_weights


def _packaged_w(s: PaperSettings) -> tuple[np.ndarray, np.ndarray]:
    """W of the packaged record, else the identification's conservative start box."""
    if TUNING_FILE.exists():
        st = TuningResult.load(TUNING_FILE).settings
        if "w_lo" in st and "w_hi" in st:
            return np.asarray(st["w_lo"], float), np.asarray(st["w_hi"], float)
    wb = np.asarray(s.w0_hi, float)
    return -wb, wb


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, help="folder for ct_tmpc_weights.json (created)")
    ap.add_argument("--overwrite-packaged", action="store_true",
                    help="write the packaged record instead of --out")
    ap.add_argument("--quick", action="store_true",
                    help="a 20 s reference and a loose tolerance (seconds, for a test)")
    ap.add_argument("--duration", type=float, default=150.0, help="reference length, s")
    ap.add_argument("--seed", type=int, default=42, help="reference seed")
    ap.add_argument("--max-evaluations", type=int, default=3000,
                    help="safety bound on the closed loops (the stop is the tolerance)")
    args = ap.parse_args(argv)
    if args.overwrite_packaged == (args.out is not None):
        ap.error("give exactly one of --out DIR and --overwrite-packaged")
    path = TUNING_FILE if args.overwrite_packaged else args.out / "ct_tmpc_weights.json"
    if args.out is not None:
        try:
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            print(f"tune_ct_tmpc.py: --out {args.out}: {exc.strerror}", file=sys.stderr)
            return 2
    duration = 20.0 if args.quick else args.duration
    xtol, ftol = (0.3, 0.05) if args.quick else (0.01, 0.001)
    max_eval = min(args.max_evaluations, 40) if args.quick else args.max_evaluations
    s = PaperSettings()
    setup = genset_setup(s.op_kw, s.psi)
    w_lo, w_hi = _packaged_w(s)
    model = with_disturbance_box(setup.model, w_lo, w_hi)
    qv = np.zeros(model.n)
    qv[:3] = s.qv
    ref = random_power_reference(duration, seed=args.seed, start_kw=20.0)
    print(f"tuning CT-TMPC on its linear model: {duration:g} s reference (seed {args.seed}), "
          f"Powell, xtol {xtol}, ftol {ftol}, at most {max_eval} closed loops", flush=True)

    def progress(info: dict) -> None:
        print(f"  iteration {info['iteration']:3d}  closed loops {info['evaluations']:5d}  "
              f"best {info['best_cost']:.6g} ({info['best_cost'] / info['initial_cost']:.3f} "
              f"of the start)  {info['elapsed_s']:.0f} s", flush=True)

    res = tune_tracking_weights(
        model, setup.cost, ref, N=s.N, QV=np.diag(qv), RV=s.rv * np.eye(model.m),
        method="Powell", xtol=xtol, ftol=ftol, max_evaluations=max_eval, callback=progress,
        record={"seed": args.seed, "duration_s": duration, "w_lo": w_lo.tolist(),
                "w_hi": w_hi.tolist(), "op_kw": s.op_kw, "psi": s.psi})
    res.save(path)
    state = "converged" if res.converged else "NOT converged (evaluation bound reached)"
    print(f"{state}: cost {res.initial_cost:.6g} -> {res.cost:.6g} in {res.n_evaluations} "
          f"closed loops, {res.elapsed_s:.0f} s")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
