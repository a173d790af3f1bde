"""The ``rempc`` command line: ``rempc reproduce`` runs the paper's §V end to end."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rempc", description="Robust economic MPC (rempc).")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("reproduce", help="reproduce the paper's §V: Figures 1-4, results, report")
    mode = r.add_mutually_exclusive_group()
    mode.add_argument("--quick", dest="quick", action="store_true", default=True,
                      help="shortened runs, about a minute (default)")
    mode.add_argument("--full", dest="quick", action="store_false",
                      help="the paper's run lengths")
    r.add_argument("--out", default="reproduce-out", help="output folder (default %(default)s)")
    r.add_argument("--seed", type=int, default=0, help="base seed (default %(default)s)")
    r.add_argument("--workers", type=int, default=None,
                   help="processes for independent runs (default: CPUs, at most 4)")
    r.add_argument("--scheduler", default=None,
                   help="dask.distributed scheduler address, to run on a cluster")
    r.add_argument("--no-progress", dest="progress", action="store_false",
                   help="no progress bars")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rempc`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Process exit code.
    """
    args = _parser().parse_args(argv)
    if args.command == "reproduce":
        from rempc.experiments.paper import reproduce
        from rempc.experiments.report import claims

        res = reproduce(args.out, quick=args.quick, seed=args.seed, workers=args.workers,
                        scheduler=args.scheduler, progress=args.progress)
        print(f"wrote {args.out}/fig1.png … fig5.png, results.json, REPORT.md")
        for c in claims(res.results):
            print(f"- {c['claim']}: paper {c['paper']}; ours {c['ours']} -> {c['verdict']}")
        return 0
    return 2  # pragma: no cover - argparse enforces a command


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
