"""Where a horizon problem is feasible: 2-D slices of its feasible initial states.

CT-EMPC-D's terminal equality ``x_N = x*_s(p)`` makes its feasible set

    X_N(p) = {x_0 : ∃ u_0 … u_{N−1} with x_{j+1} = A x_j + B u_j,
                    H (C x_j + D u_j) ≤ h_j (j < N),  x_N = x*_s(p)}

the states from which the target is reachable in N steps inside the tightened output sets
(docs/method.md §4). It is a convex polytope; :func:`feasible_slice` draws a 2-D slice of it
(two state coordinates free, the others fixed) as the polygon of its support points in
``n_dirs`` directions: each is one LP (scipy's HiGHS), exact up to the LP tolerance, and the
polygon is the convex hull of the exact boundary points found, so it is an inner
approximation that converges to the slice as ``n_dirs`` grows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rempc.errors import DimensionError, InvalidArgumentError

__all__ = ["FeasibleSlice", "feasible_slice", "prediction_matrices"]


def prediction_matrices(A: np.ndarray, B: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray]:
    """``x_j = Φ_j x_0 + Γ_j U`` for ``j = 0 … N`` with ``U = [u_0; …; u_{N−1}]``.

    Returns
    -------
    Phi : ndarray, shape (N+1, n, n)
    Gamma : ndarray, shape (N+1, n, N m)
    """
    n, m = B.shape
    Phi = np.empty((N + 1, n, n))
    Gam = np.zeros((N + 1, n, N * m))
    Phi[0] = np.eye(n)
    for j in range(N):
        Phi[j + 1] = A @ Phi[j]
        Gam[j + 1] = A @ Gam[j]
        Gam[j + 1][:, j * m : (j + 1) * m] = B
    return Phi, Gam


@dataclass
class FeasibleSlice:
    """A 2-D slice of a horizon problem's feasible set.

    Attributes
    ----------
    dims : tuple of int
        The two free state coordinates (model coordinates).
    vertices : ndarray, shape (k, 2)
        The slice polygon in those coordinates, counter-clockwise (empty if the slice is).
    empty : bool
        Whether no state of the slice is feasible.
    """

    dims: tuple[int, int]
    vertices: np.ndarray
    empty: bool

    def contains(self, pts: Any, tol: float = 1e-9) -> np.ndarray:
        """Whether points (k, 2) lie in the polygon (relative tolerance ``tol``)."""
        p = np.atleast_2d(np.asarray(pts, float))
        if self.empty or len(self.vertices) < 3:
            return np.zeros(len(p), bool)
        v = self.vertices
        e = np.roll(v, -1, axis=0) - v
        scale = 1.0 + np.abs(v).max()
        cross = e[None, :, 0] * (p[:, None, 1] - v[None, :, 1]) - e[None, :, 1] * (
            p[:, None, 0] - v[None, :, 0]
        )
        return np.all(cross >= -tol * scale * scale, axis=1)


def feasible_slice(
    ctrl: Any, x_fixed: Any, dims: tuple[int, int], target: Any, n_dirs: int = 48
) -> FeasibleSlice:
    """The slice through ``x_fixed`` of the states from which ``x_N = target`` is reachable.

    Parameters
    ----------
    ctrl : rempc.controllers.HorizonController
        Gives ``A, B, C, D`` (its model), the horizon ``N`` and the tightened output sets
        ``normals``, ``offsets`` (model coordinates).
    x_fixed : array_like, shape (n,)
        Model-coordinate state whose coordinates other than ``dims`` are held.
    dims : (int, int)
        The two free coordinates.
    target : array_like, shape (n,)
        The terminal state (model coordinates), e.g. CT-EMPC-D's ``x*_s(p)``.
    n_dirs : int
        Support directions (LPs).

    Returns
    -------
    FeasibleSlice

    Raises
    ------
    DimensionError
        On a state or target of the wrong size.
    InvalidArgumentError
        On repeated or out-of-range ``dims`` or ``n_dirs < 3``.
    """
    from scipy.optimize import linprog
    from scipy.spatial import ConvexHull, QhullError

    model = ctrl.model
    A, B, C, D = (np.asarray(M, float) for M in (model.A, model.B, model.C, model.D))
    n, m = B.shape
    N = int(ctrl.N)
    x_fixed = np.asarray(x_fixed, float).reshape(-1)
    target = np.asarray(target, float).reshape(-1)
    if x_fixed.shape != (n,) or target.shape != (n,):
        raise DimensionError(
            f"x_fixed, target: expected shape ({n},), got {x_fixed.shape}, {target.shape}"
        )
    i, k = (int(d) for d in dims)
    if i == k or not (0 <= i < n and 0 <= k < n):
        raise InvalidArgumentError(
            f"dims: expected two distinct coordinates in [0, {n}), got {dims}"
        )
    if int(n_dirs) < 3:
        raise InvalidArgumentError(f"n_dirs: expected at least 3, got {n_dirs}")
    Phi, Gam = prediction_matrices(A, B, N)
    Hn = np.asarray(ctrl.normals, float)
    h = np.asarray(ctrl.offsets, float)[:N]
    free = [i, k]
    # variables z = (x_i, x_k, U); x_0 = x_fixed with coordinates i, k replaced
    base = x_fixed.copy()
    base[free] = 0.0
    E = np.zeros((n, 2))
    E[i, 0] = E[k, 1] = 1.0
    rows, rhs = [], []
    for j in range(N):
        HC, HD = Hn @ C, Hn @ D
        Sj = np.zeros((m, N * m))
        Sj[:, j * m : (j + 1) * m] = np.eye(m)
        Mx = HC @ Phi[j]
        rows.append(np.hstack([Mx @ E, HC @ Gam[j] + HD @ Sj]))
        rhs.append(h[j] - Mx @ base)
    A_ub, b_ub = np.vstack(rows), np.concatenate(rhs)
    A_eq = np.hstack([Phi[N] @ E, Gam[N]])
    b_eq = target - Phi[N] @ base
    pts = []
    for th in np.linspace(0.0, 2.0 * np.pi, int(n_dirs), endpoint=False):
        c = np.zeros(2 + N * m)
        c[:2] = -np.array([np.cos(th), np.sin(th)])
        res = linprog(
            c,
            A_ub=A_ub,
            b_ub=b_ub,
            A_eq=A_eq,
            b_eq=b_eq,
            bounds=[(None, None)] * c.size,
            method="highs",
        )
        if res.status == 2:  # infeasible: the whole slice is empty
            return FeasibleSlice((i, k), np.zeros((0, 2)), True)
        if res.status == 0:
            pts.append(res.x[:2])
    P = np.unique(np.round(np.asarray(pts), 12), axis=0) if pts else np.zeros((0, 2))
    if len(P) >= 3:
        try:
            hull = ConvexHull(P)
            P = P[hull.vertices]
        except QhullError:  # a degenerate (segment) slice
            pass
    return FeasibleSlice((i, k), P, len(P) == 0)
