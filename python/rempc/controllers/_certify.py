"""Certificates of a horizon plan: dynamics, tightened output constraints, terminal condition.

Used by the controllers to accept a solver's plan (a plan is applied only if it passes) and by
the tests; independent of the solver that produced the plan.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["plan_report", "plan_violation"]


def plan_report(
    A: Any,
    B: Any,
    C: Any,
    D: Any,
    H: Any,
    stage_offsets: Any,
    steady_offsets: Any,
    X: Any,
    U: Any,
    terminal: str,
    x_target: Any = None,
) -> dict[str, float]:
    """Worst violation of each constraint family of a plan, relative to its scale.

    Parameters
    ----------
    A, B, C, D, H
        Model matrices and output-set normals (model coordinates).
    stage_offsets : array_like, shape (N, nf)
        Offsets of ``Y_0 … Y_{N−1}``.
    steady_offsets : array_like, shape (nf,)
        Offsets of ``Y^s``.
    X : array_like, shape (N+1, n)
    U : array_like, shape (N, m)
    terminal : {"free", "steady", "fixed"}
    x_target : array_like, optional
        ``x*_s`` for ``terminal="fixed"``.

    Returns
    -------
    dict
        ``dynamics`` (‖x_{j+1} − A x_j − B u_j‖∞ / (1 + ‖x‖∞)), ``outputs``
        (max_j,i (H_i y_j − h_j,i) / max(1, |h_j,i|)), ``terminal``; all ≥ 0.
    """
    A, B, C, D, H = (np.asarray(a, float) for a in (A, B, C, D, H))
    X, U = np.asarray(X, float), np.asarray(U, float)
    st = np.asarray(stage_offsets, float)
    ss = np.asarray(steady_offsets, float).reshape(-1)
    N = U.shape[0]
    scale = 1.0 + float(np.max(np.abs(X)))
    dyn = X[1:] - X[:-1] @ A.T - U @ B.T
    out = {"dynamics": float(np.max(np.abs(dyn))) / scale if N else 0.0}
    Y = X[:-1] @ C.T + U @ D.T
    g = (Y @ H.T - st) / np.maximum(1.0, np.abs(st))
    out["outputs"] = max(0.0, float(np.max(g)))
    term = 0.0
    if terminal == "steady":
        xa, ua = X[-1], U[-1]
        term = float(np.max(np.abs(xa - A @ xa - B @ ua))) / scale
        gs = (H @ (C @ xa + D @ ua) - ss) / np.maximum(1.0, np.abs(ss))
        term = max(term, float(np.max(gs)))
    elif terminal == "fixed" and x_target is not None:
        term = float(np.max(np.abs(X[-1] - np.asarray(x_target, float)))) / scale
    out["terminal"] = max(0.0, term)
    return out


def plan_violation(*args: Any, **kwargs: Any) -> float:
    """The largest entry of :func:`plan_report` (same arguments)."""
    return max(plan_report(*args, **kwargs).values())
