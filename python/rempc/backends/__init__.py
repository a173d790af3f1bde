"""Solvers of the controllers' horizon problem other than the native core.

* :mod:`rempc.backends.casadi` — CasADi + IPOPT (``backend="casadi"``): the general path for a
  :class:`~rempc.CallableCost`, and an independent formulation that tests and benchmarks
  cross-check the native solver against.
"""

from __future__ import annotations

__all__: list[str] = []
