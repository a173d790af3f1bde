"""rempc: robust economic model predictive control with a Rust core.

Implements the constraint-tightened tracking economic MPC (CT-TEMPC) of
Broomhead, Manzie, Shekhar, Brear and Hield (IEEE CDC 2014) and its
diesel-generator case study.
"""

from __future__ import annotations

from rempc import errors
from rempc._core import __version__
from rempc.errors import (
    DimensionError,
    DomainError,
    EmptySetError,
    InfeasibleError,
    InvalidArgumentError,
    RempcError,
    SolverError,
    UnboundedError,
)

__all__ = [
    "__version__",
    "errors",
    "RempcError",
    "DimensionError",
    "InvalidArgumentError",
    "DomainError",
    "EmptySetError",
    "UnboundedError",
    "SolverError",
    "InfeasibleError",
]
