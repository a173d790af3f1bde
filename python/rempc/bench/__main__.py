"""Command line: ``python -m rempc.bench {sets,mpc} [--quick] [--markdown FILE]`` (``sets``
also ``--part {all,operations,invariant}``)."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run the chosen benchmark suite."""
    parser = argparse.ArgumentParser(
        prog="python -m rempc.bench", description="rempc benchmarks against alternatives"
    )
    sub = parser.add_subparsers(dest="suite", required=True)
    s = sub.add_parser("sets", help="set operations and whole-horizon tightening")
    s.add_argument("--quick", action="store_true", help="small grid, few repeats (smoke run)")
    s.add_argument("--markdown", metavar="FILE", help="also write the tables to FILE")
    s.add_argument(
        "--part",
        choices=("all", "operations", "invariant"),
        default="all",
        help="only the set operations and tightening, or only the invariant sets",
    )
    c = sub.add_parser(
        "mpc", help="per-step MPC solve times on the genset vs CasADi/cvxpy/Clarabel"
    )
    from rempc.bench.mpc import add_arguments

    add_arguments(c)
    args = parser.parse_args(argv)
    if args.suite == "sets":
        from rempc.bench.sets import run

        return run(quick=args.quick, markdown=args.markdown, part=args.part)
    if args.suite == "mpc":
        from rempc.bench.mpc import dispatch

        return dispatch(args)
    return 2  # pragma: no cover


if __name__ == "__main__":
    sys.exit(main())
