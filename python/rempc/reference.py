"""Deprecated alias of :mod:`rempc.backends.casadi`, kept for one release.

The CasADi + IPOPT solver of the horizon problem moved to :mod:`rempc.backends.casadi`, and
its classes were renamed after their backend: ``ReferenceMpcSolver`` is
:class:`~rempc.backends.casadi.CasadiMpcSolver`, ``ReferenceTargetSolver`` is
:class:`~rempc.backends.casadi.CasadiTargetSolver` (the same classes). In rempc "reference"
now means only the power-request signal (:mod:`rempc.experiments.reference`).

Examples
--------
>>> from rempc.reference import ReferenceMpcSolver
>>> from rempc.backends.casadi import CasadiMpcSolver
>>> ReferenceMpcSolver is CasadiMpcSolver
True
"""

from __future__ import annotations

from rempc.backends.casadi import IPOPT_STATUS, CasadiMpcSolver, CasadiTargetSolver

#: Old name of :class:`~rempc.backends.casadi.CasadiMpcSolver`.
ReferenceMpcSolver = CasadiMpcSolver
#: Old name of :class:`~rempc.backends.casadi.CasadiTargetSolver`.
ReferenceTargetSolver = CasadiTargetSolver

__all__ = ["IPOPT_STATUS", "ReferenceMpcSolver", "ReferenceTargetSolver"]
