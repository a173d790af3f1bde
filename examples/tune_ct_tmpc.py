"""Offline tuning of CT-TMPC's Q and R for the genset (paper §V.C, docs/method.md).

Q = L_Q L_Qᵀ, R = L_R L_Rᵀ through Bryson-normalised Cholesky factors, from the Bryson
diagonal, minimising the cumulative economic cost of a closed loop on a 150 s random power
reference; the optimiser stops on its tolerance (the evaluation cap is only a safety bound,
and the record says whether it was reached). ``--plant linear`` is the paper's tuning (the
controller's own linear model as the plant), ``--plant nonlinear`` tunes on the full genset.

The packaged records (``python/rempc/experiments/data/ct_tmpc_weights.json`` and
``ct_tmpc_weights_plant.json``) are written only with ``--overwrite-packaged``; otherwise
``--out`` is required and must be somewhere else.

Run::

    python examples/tune_ct_tmpc.py --quick --out /tmp/tuned.json       # seconds

The packaged records were made by::

    python examples/tune_ct_tmpc.py --plant linear --overwrite-packaged
    python examples/tune_ct_tmpc.py --plant nonlinear --parametrisation scales \
        --start python/rempc/experiments/data/ct_tmpc_weights.json --overwrite-packaged
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from rempc.engine import RPM
from rempc.experiments.tmpc_tuning import PACKAGED_FILES, TUNING_SEED, TUNING_W, tune_genset

#: rad/s, rad/s, % per rpm, rpm, %
_SCALE = np.array([RPM, RPM, 1.0])


def _output_path(args: argparse.Namespace, ap: argparse.ArgumentParser) -> Path:
    packaged = PACKAGED_FILES[args.plant].resolve()
    if args.overwrite_packaged:
        if args.out is not None:
            ap.error("--overwrite-packaged writes the packaged file; do not also give --out")
        return packaged
    if args.out is None:
        ap.error("--out is required (or --overwrite-packaged to replace the packaged record)")
    out = Path(args.out)
    if out.suffix != ".json":   # a folder, as for the other examples (made if it is missing)
        out.mkdir(parents=True, exist_ok=True)
        out = out / packaged.name
    if out.resolve() in {p.resolve() for p in PACKAGED_FILES.values()}:
        ap.error(f"--out {out} is a packaged record; pass --overwrite-packaged to replace it")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plant", choices=("linear", "nonlinear"), default="linear")
    ap.add_argument("--quick", action="store_true",
                    help="10 s reference, per-signal scales only, loose tolerance (seconds)")
    ap.add_argument("--out", help="folder to write the record into (or a .json file name)")
    ap.add_argument("--overwrite-packaged", action="store_true",
                    help="write the packaged record of --plant")
    ap.add_argument("--duration", type=float, help="reference length, s (default 150; quick 10)")
    ap.add_argument("--seed", type=int, default=TUNING_SEED, help="reference seed")
    ap.add_argument("--method", choices=("Powell", "Nelder-Mead"), default="Powell")
    ap.add_argument("--parametrisation",
                    help="physical, full, scales, or stages joined by commas (default "
                         "scales,physical: per-signal scales of the Bryson diagonal first, then "
                         "full Cholesky factors over the physical states and inputs; quick: "
                         "scales)")
    ap.add_argument("--xtol", type=float, help="parameter tolerance (default 1e-2; quick 0.1)")
    ap.add_argument("--ftol", type=float,
                    help="relative objective tolerance (default 1e-3; quick 5e-2)")
    ap.add_argument("--max-evaluations", type=int, help="safety cap (default 3000; quick 300)")
    ap.add_argument("--start", type=Path,
                    help="a tuning record (JSON) to start from instead of the Bryson diagonal")
    w_lo, w_hi = (np.asarray(TUNING_W[k]) / _SCALE for k in ("lo", "hi"))
    ap.add_argument("--note", help="a sentence recorded in the record's settings")
    ap.add_argument("--w-lo", type=float, nargs=3, default=w_lo.tolist(),
                    metavar=("RPM", "RPM", "PCT"),
                    help="lower corner of W per step (default: the packaged tunings' W)")
    ap.add_argument("--w-hi", type=float, nargs=3, default=w_hi.tolist(),
                    metavar=("RPM", "RPM", "PCT"), help="upper corner of W per step")
    ap.add_argument("--print-every", type=int, default=10, help="progress line every k iterations")
    args = ap.parse_args(argv)
    out = _output_path(args, ap)
    q = args.quick
    duration = args.duration or (10.0 if q else 150.0)
    kw = {"method": args.method,
          "parametrisation": (args.parametrisation or ("scales" if q else "scales,physical")
                              ).split(","),
          "xtol": args.xtol or (1e-1 if q else 1e-2), "ftol": args.ftol or (5e-2 if q else 1e-3),
          "max_evaluations": args.max_evaluations or (300 if q else 3000)}
    Q0 = R0 = None
    record = {}
    if args.start is not None:
        from rempc.tuning import TuningResult

        start = TuningResult.load(args.start)
        Q0, R0 = start.weights()
        record["start"] = {"record": args.start.name, "plant": start.plant,
                           "initial_cost": start.initial_cost, "cost": start.cost,
                           "converged": start.converged, "message": start.message,
                           "evaluations": start.n_evaluations, "elapsed_s": start.elapsed_s,
                           "parametrisation": start.parametrisation.get("stages")
                           or start.parametrisation.get("kind"),
                           "tolerance": start.tolerance, "settings": start.settings,
                           "history_cost": start.history.get("cost"),
                           "Q": start.Q, "R": start.R}
    if args.note:
        record["note"] = args.note

    t0 = time.perf_counter()

    def progress(info: dict) -> None:
        if info["iteration"] % max(1, args.print_every) == 0:
            print(f"{info['kind']:8s} iter {info['iteration']:4d}  evals {info['evaluations']:5d}  "
                  f"best {info['best_cost']:.6g} ({info['best_cost'] / info['initial_cost']:.3f}"
                  f" of the start)  {info['elapsed_s']:.0f} s", flush=True)

    print(f"tuning CT-TMPC on the {args.plant} plant: {duration:g} s reference (seed "
          f"{args.seed}), {kw}", flush=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    res = tune_genset(args.plant, w_lo=np.asarray(args.w_lo) * _SCALE,
                      w_hi=np.asarray(args.w_hi) * _SCALE, duration_s=duration, seed=args.seed,
                      Q0=Q0, R0=R0, callback=progress, path=tmp, record=record, **kw)
    tmp.replace(out)   # a finished record only: an interrupted run leaves the old file alone
    state = "converged" if res.converged else "NOT converged"
    print(f"{state} ({res.message}): cost {res.initial_cost:.6g} -> {res.cost:.6g} in "
          f"{res.n_iterations} iterations, {res.n_evaluations} closed loops, "
          f"{time.perf_counter() - t0:.0f} s; wrote {out}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
