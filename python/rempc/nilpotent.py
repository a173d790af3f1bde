"""Nilpotent disturbance feedback (docs/method.md §2, the paper's Assumption 2).

Gains ``K_0 ... K_{N_np-1}`` with ``L_0 = I``, ``L_{j+1} = (A + B K_j) L_j`` and
``L_{N_np} = 0``. Only ``L_j`` and ``M_j = K_j L_j`` are ever needed: the recursion
``L_{j+1} = A L_j + B M_j`` is linear in (L, M), which is what makes the least-conservative
("optimal") choice an LP.

Examples
--------
>>> import numpy as np, rempc
>>> A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
>>> F = rempc.nilpotent_feedback(A, B, "deadbeat")
>>> F.N_np, F.L.shape, F.M.shape
(2, (3, 2, 2), (2, 1, 2))
>>> bool(np.allclose(F.L[-1], 0.0))
True
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rempc import _core
from rempc._core import NilpotentFeedback, Polytope, Zonotope
from rempc.errors import InvalidArgumentError

__all__ = ["NilpotentFeedback", "nilpotent_feedback"]


def _pad(F: NilpotentFeedback, A: Any, B: Any, N_np: int) -> NilpotentFeedback:
    """Extend F to N_np steps with zeros (L_j = 0 stays 0 once reached)."""
    L, M = F.L, F.M
    n, m = L.shape[1], np.asarray(B).shape[1]
    extra = N_np - F.N_np
    L = np.concatenate([L, np.zeros((extra, n, n))])
    M = np.concatenate([M.reshape(-1, m, n), np.zeros((extra, m, n))])
    return NilpotentFeedback(A, B, L, M)


def nilpotent_feedback(A: Any, B: Any, method: str = "deadbeat", *, C: Any = None,
                       D: Any = None, Y: Polytope | None = None,
                       W: Polytope | Zonotope | None = None, N_np: int | None = None,
                       weights: Any = None) -> NilpotentFeedback:
    """Nilpotent disturbance-feedback gains for the pair (A, B).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    method : {"deadbeat", "optimal"}
        ``"deadbeat"``: one gain K with ``A + B K`` nilpotent (pole placement at 0),
        ``N_np <= n``. ``"optimal"``: the LP over ``(L_j, M_j)`` that minimises the total
        tightening ``sum_i w_i sum_j h_W((C L_j + D M_j)^T H_i)`` of ``Y``.
    C : array_like, shape (l, n), optional
        Output map (required for ``"optimal"``).
    D : array_like, shape (l, m), optional
        Feedthrough; zero by default.
    Y : Polytope, optional
        Output constraint set in R^l (required for ``"optimal"``).
    W : Polytope or Zonotope, optional
        Disturbance set in R^n (required for ``"optimal"``).
    N_np : int, optional
        Number of steps to nilpotency. ``"optimal"``: n by default. ``"deadbeat"``: when
        given, the result is padded with zero gains to this length, and an error is raised if
        the deadbeat gain needs more steps.
    weights : array_like, shape (n_facets,), optional
        Facet weights ``w_i >= 0`` (``"optimal"`` only); by default the core normalises each
        facet by the width of its constraint.

    Returns
    -------
    NilpotentFeedback
        ``.L`` (N_np + 1, n, n) with ``L[N_np] = 0``, ``.M`` (N_np, m, n), ``.N_np``.

    Raises
    ------
    DimensionError
        Shapes do not match.
    InvalidArgumentError
        Unknown method, missing arguments, an uncontrollable pair or an N_np too small.
    SolverError
        The LP solver failed (``"optimal"``).

    Examples
    --------
    >>> import numpy as np, rempc
    >>> A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.5], [1.0]])
    >>> Y = rempc.Polytope.box([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])
    >>> C, D = np.vstack([np.eye(2), np.zeros((1, 2))]), np.array([[0.0], [0.0], [1.0]])
    >>> W = rempc.Zonotope.box([-0.01, -0.01], [0.01, 0.01])
    >>> F = rempc.nilpotent_feedback(A, B, "optimal", C=C, D=D, Y=Y, W=W, N_np=3)
    >>> F.N_np, bool(np.abs(F.L[3]).max() < 1e-9)
    (3, True)
    """
    if method == "deadbeat":
        if any(v is not None for v in (C, D, Y, W, weights)):
            raise InvalidArgumentError(
                "method: 'deadbeat' takes only A, B and N_np (C, D, Y, W, weights are for "
                "'optimal')")
        F = _core.deadbeat_feedback(A, B)
        if N_np is None or N_np == F.N_np:
            return F
        if N_np < F.N_np:
            raise InvalidArgumentError(
                f"N_np: the deadbeat gain needs {F.N_np} steps, more than N_np = {N_np}; "
                "use method='optimal' for a shorter sequence if one exists")
        return _pad(F, A, B, N_np)
    if method == "optimal":
        if C is None or Y is None or W is None:
            missing = [name for name, v in (("C", C), ("Y", Y), ("W", W)) if v is None]
            raise InvalidArgumentError(f"method 'optimal' needs {', '.join(missing)}")
        n = np.shape(A)[0] if np.ndim(A) == 2 else 0
        if D is None:
            D = np.zeros((np.shape(C)[0] if np.ndim(C) == 2 else 0,
                          np.shape(B)[1] if np.ndim(B) == 2 else 0))
        if N_np is None:
            N_np = n
        if not isinstance(N_np, (int, np.integer)) or isinstance(N_np, bool) or N_np < 1:
            raise InvalidArgumentError(f"N_np: expected a positive integer, got {N_np!r}")
        return _core.optimal_feedback(A, B, C, D, Y, W, int(N_np), weights)
    raise InvalidArgumentError(f"method: expected 'deadbeat' or 'optimal', got {method!r}")
