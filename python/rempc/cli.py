"""The ``rempc`` command line: ``rempc reproduce`` runs the paper's §V end to end.

Every argument that can be checked before the runs is checked first (the output folder can be
created and written, counts are positive, the cluster extra is installed when a scheduler is
given): a bad one ends the command at once with one line on stderr naming the argument and the
problem, and exit code 2, before any simulation starts.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

__all__ = ["main"]

#: Exit code of a usage error (argparse's convention).
USAGE_ERROR = 2


class _UsageError(Exception):
    """An argument the command cannot run with: ``str(exc)`` is the one-line message."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block): ``prog: error: message``."""

    def error(self, message: str) -> NoReturn:
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rempc", description="Robust economic MPC (rempc).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("reproduce", help="reproduce the paper's §V: Figures 1-4, results, report")
    mode = r.add_mutually_exclusive_group()
    mode.add_argument(
        "--quick",
        dest="quick",
        action="store_true",
        default=True,
        help="shortened runs, about a minute (default)",
    )
    mode.add_argument("--full", dest="quick", action="store_false", help="the paper's run lengths")
    r.add_argument(
        "--out",
        default="reproduce-out",
        help="output folder, created if needed (default %(default)s)",
    )
    r.add_argument("--seed", type=int, default=0, help="base seed, >= 0 (default %(default)s)")
    r.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes for independent runs, >= 1 (default: CPUs, at most 4)",
    )
    r.add_argument(
        "--scheduler",
        default=None,
        help="dask.distributed scheduler address (host:port or tcp://host:port), to "
        "run on a cluster; needs the 'cluster' extra",
    )
    r.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bars")
    return p


def _check_out(out: str) -> Path:
    """Create ``out`` (and its parents) and prove it writable, or raise :class:`_UsageError`."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise _UsageError(f"--out {out}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        what = "cannot be written" if path.is_dir() else "cannot be created"
        reason = exc.strerror or type(exc).__name__
        raise _UsageError(f"--out {out}: {what} ({reason})") from None
    return path


def _check_reproduce(args: argparse.Namespace) -> None:
    """Every up-front check of ``rempc reproduce`` (raises :class:`_UsageError`)."""
    if args.seed < 0:
        raise _UsageError(f"--seed {args.seed}: expected an integer >= 0")
    if args.workers is not None and args.workers < 1:
        raise _UsageError(f"--workers {args.workers}: expected an integer >= 1")
    if args.scheduler is not None:
        address = args.scheduler.strip()
        if not address or any(c.isspace() for c in address):
            raise _UsageError(
                f"--scheduler {args.scheduler!r}: expected an address such as tcp://10.0.0.5:8786"
            )
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise _UsageError(
                f"--scheduler {address}: dask.distributed is not installed "
                f"(pip install 'rempc[cluster]')"
            ) from None
    _check_out(args.out)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rempc`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Process exit code: 0 on success, 2 for a bad argument (one line on stderr, nothing
        run). argparse's own errors (an unknown option, a non-integer count) exit with 2 too.

    Examples
    --------
    >>> import os, tempfile
    >>> from rempc.cli import main
    >>> with tempfile.NamedTemporaryFile() as f:   # --out names a file: refused up front
    ...     main(["reproduce", "--out", f.name]) == 2
    True
    """
    args = _parser().parse_args(argv)
    if args.command == "reproduce":
        try:
            _check_reproduce(args)
        except _UsageError as exc:
            print(f"rempc reproduce: error: {exc}", file=sys.stderr)
            return USAGE_ERROR
        from rempc.experiments.paper import reproduce
        from rempc.experiments.report import claims

        res = reproduce(
            args.out,
            quick=args.quick,
            seed=args.seed,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=args.progress,
        )
        out = os.fspath(args.out)
        print(f"wrote {out}/fig1.png … fig6.png, results.json, REPORT.md")
        for c in claims(res.results):
            print(f"- {c['claim']}: paper {c['paper']}; ours {c['ours']} -> {c['verdict']}")
        return 0
    return USAGE_ERROR  # pragma: no cover - argparse enforces a command


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
