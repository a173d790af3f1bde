"""Command line: ``python -m rempc.bench sets [--quick] [--markdown FILE]``."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run the chosen benchmark suite."""
    parser = argparse.ArgumentParser(prog="python -m rempc.bench",
                                     description="rempc benchmarks against alternatives")
    sub = parser.add_subparsers(dest="suite", required=True)
    s = sub.add_parser("sets", help="set operations and whole-horizon tightening")
    s.add_argument("--quick", action="store_true", help="small grid, few repeats (smoke run)")
    s.add_argument("--markdown", metavar="FILE", help="also write the tables to FILE")
    args = parser.parse_args(argv)
    if args.suite == "sets":
        from rempc.bench.sets import run

        return run(quick=args.quick, markdown=args.markdown)
    return 2  # pragma: no cover


if __name__ == "__main__":
    sys.exit(main())
