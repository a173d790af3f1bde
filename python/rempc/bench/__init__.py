"""Benchmarks of rempc against the libraries a user would otherwise pick.

Run ``python -m rempc.bench sets`` (``--quick`` for a smoke run). Every alternative is run
beside rempc in the same process, on the same seeded inputs; missing ones are reported as
missing. Results are recorded in ``docs/benchmarks.md``.
"""

from __future__ import annotations

__all__: list[str] = []
