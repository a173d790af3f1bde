"""Offline design shared by the controllers: nilpotent feedback, tightened offsets, γ_0.

Tightening (docs/method.md §2): ``Y_0 = Y``, ``Y_{j+1} = Y_j ⊖ (C L_j + D M_j) W``, ``Y^s =
Y_N ⊖ B_ε``, all with the normals of ``Y`` (in model coordinates), computed by
:func:`rempc.tighten`. The nominal case (``W`` None, or a controller that ignores ``W``) keeps
every ``Y_j = Y`` and ``Y^s = Y ⊖ B_ε``.

γ_0 (§4): Theorem 2 needs the offset cost's gain γ above
``γ_0 = M_l Σ_{j=0}^{N_np} (‖L_j‖ + ‖M_j‖)``. Norms here are the vector 1-norm and the induced
matrix 1-norm (max column sum), the pair that matches ``V_O``'s 1-norms; ``M_l`` must be a
Lipschitz bound of ``l`` in that norm (``|l(z1) − l(z2)| ≤ M_l ‖z1 − z2‖₁``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from rempc.errors import EmptySetError, InvalidArgumentError

__all__ = [
    "Feedback",
    "OffsetWeightWarning",
    "RempcWarning",
    "check_offset_weights",
    "design_feedback",
    "gamma0",
    "offset_gamma",
    "tightened_offsets",
]


class RempcWarning(UserWarning):
    """Base class of the warnings rempc issues."""


class OffsetWeightWarning(RempcWarning):
    """The offset cost's weights Q_V, R_V are below γ_0: Theorem 2 (ISS) is not guaranteed."""


@dataclass(frozen=True)
class Feedback:
    """Nilpotent disturbance feedback ``L_0 = I … L_{N_np} = 0``, ``M_j = K_j L_j``.

    Attributes
    ----------
    L : ndarray, shape (N_np+1, n, n)
    M : ndarray, shape (N_np, m, n)
    source : object
        The object it came from (``rempc.nilpotent_feedback`` result), or None.
    """

    L: np.ndarray
    M: np.ndarray
    source: Any = None

    @property
    def N_np(self) -> int:
        """Number of steps to nilpotency."""
        return int(self.M.shape[0])

    def M_at(self, j: int) -> np.ndarray | None:
        """``M_j`` (None for j ≥ N_np, where it is zero)."""
        return self.M[j] if j < self.M.shape[0] else None


def _as_feedback(obj: Any) -> Feedback:
    if isinstance(obj, Feedback):
        return obj
    if isinstance(obj, tuple) and len(obj) == 2:
        L, M = obj
        src = None
    else:
        L, M, src = getattr(obj, "L", None), getattr(obj, "M", None), obj
    if L is None or M is None:
        raise InvalidArgumentError(
            "feedback: expected 'optimal', 'deadbeat', an object with "
            "attributes L and M, or an (L, M) pair"
        )
    L_, M_ = np.asarray(L, float), np.asarray(M, float)
    if L_.ndim != 3 or M_.ndim != 3 or L_.shape[0] != M_.shape[0] + 1:
        raise InvalidArgumentError(
            f"feedback: expected L (N_np+1, n, n) and M (N_np, m, n), got {L_.shape} and {M_.shape}"
        )
    return Feedback(L_, M_, src)


def gamma0(feedback: Any, lipschitz: float) -> float:
    """``γ_0 = M_l Σ_{j=0}^{N_np} (‖L_j‖₁ + ‖M_j‖₁)`` (docs/method.md §4; ``M_{N_np} = 0``).

    Parameters
    ----------
    feedback : Feedback, nilpotent_feedback result or (L, M)
    lipschitz : float
        Lipschitz bound ``M_l`` of the stage cost in the 1-norm, ``>= 0``.

    Examples
    --------
    >>> import numpy as np
    >>> from rempc.controllers import gamma0
    >>> L = np.array([[[1.0]], [[0.0]]]); M = np.array([[[-2.0]]])
    >>> gamma0((L, M), 0.5)
    1.5
    """
    if not (np.isfinite(lipschitz) and lipschitz >= 0):
        raise InvalidArgumentError(f"lipschitz: expected a finite bound >= 0, got {lipschitz}")
    fb = _as_feedback(feedback)
    tot = sum(np.linalg.norm(Lj, 1) for Lj in fb.L) + sum(np.linalg.norm(Mj, 1) for Mj in fb.M)
    return float(lipschitz * tot)


def lipschitz_bound(cost: Any, lo: Any, hi: Any, p_lo: Any = None, p_hi: Any = None) -> float:
    """A certified Lipschitz bound ``M_l`` of a :class:`~rempc.ResidualCost` on a box, 1-norm.

    ``|l(z1, p) − l(z2, p)| ≤ M_l ‖z1 − z2‖₁`` for ``z1, z2`` in ``[lo, hi]`` and every ``p``
    in ``[p_lo, p_hi]``: with ``l = Σ w_i r_i²``, ``‖∇l‖∞ ≤ 2 Σ w_i max|r_i| max‖∇r_i‖∞``, and
    both maxima are bounded by interval arithmetic over the box (``∇r_i = 2 Q_i z + q_i``).

    Parameters
    ----------
    cost : rempc.ResidualCost
    lo, hi : array_like, shape (nz,)
        The box of ``z = [x; u]`` (absolute units, e.g. the output bounds of x and u).
    p_lo, p_hi : array_like, optional
        Range of the parameters (default: p = 0).

    Examples
    --------
    >>> import rempc
    >>> from rempc.controllers import lipschitz_bound
    >>> cost = rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0], 0.0, param=0)], 1)
    >>> lipschitz_bound(cost, [-1.0, -1.0], [1.0, 1.0], [2.0], [2.0])   # 2 |x - 2| <= 6
    6.0
    """
    lo_, hi_ = np.asarray(lo, float), np.asarray(hi, float)
    if lo_.shape != (cost.dim,) or hi_.shape != (cost.dim,) or np.any(lo_ > hi_):
        raise InvalidArgumentError(f"lo, hi: expected a box in R^{cost.dim} with lo <= hi")
    mid, rad = 0.5 * (lo_ + hi_), 0.5 * (hi_ - lo_)
    zmax = np.maximum(np.abs(lo_), np.abs(hi_))
    npar = cost.n_params
    plo = np.zeros(npar) if p_lo is None else np.asarray(p_lo, float).reshape(npar)
    phi = plo if p_hi is None else np.asarray(p_hi, float).reshape(npar)
    total = 0.0
    for r in cost.terms:
        Q, q = np.asarray(r.Q), np.asarray(r.q)
        # r(z) over the box: centre value ± first-order radius ± quadratic remainder bound
        rc = float(mid @ Q @ mid + q @ mid + r.c)
        g = 2.0 * Q @ mid + q
        dev = float(np.abs(g) @ rad + rad @ np.abs(Q) @ rad)
        if r.param is not None:
            rmax = max(abs(rc - plo[r.param]), abs(rc - phi[r.param])) + dev
        else:
            rmax = abs(rc) + dev
        gmax = float(np.max(2.0 * np.abs(Q) @ zmax + np.abs(q)))
        total += 2.0 * r.weight * rmax * gmax
    return float(total)


def offset_gamma(V: Any) -> float:
    """A certified γ with ``‖V d‖₁ >= γ ‖d‖₁`` for all d: ``1 / ‖V⁺‖₁`` (0 if rank-deficient).

    Examples
    --------
    >>> from rempc.controllers import offset_gamma
    >>> offset_gamma([[2.0, 0.0], [0.0, 4.0]])
    2.0
    """
    V_ = np.atleast_2d(np.asarray(V, float))
    if V_.size == 0 or np.linalg.matrix_rank(V_) < V_.shape[1]:
        return 0.0
    return float(1.0 / np.linalg.norm(np.linalg.pinv(V_), 1))


def check_offset_weights(
    QV: Any, RV: Any, feedback: Any, lipschitz: float | None, stacklevel: int = 3
) -> float | None:
    """Warn (:class:`OffsetWeightWarning`) when ``offset_gamma`` of Q_V or R_V is ≤ γ_0.

    Returns γ_0 (None when no Lipschitz bound is given: nothing to check).
    """
    if lipschitz is None or feedback is None:
        return None
    g0 = gamma0(feedback, lipschitz)
    gq, gr = offset_gamma(QV), offset_gamma(RV)
    if min(gq, gr) <= g0:
        warnings.warn(
            f"offset cost below gamma_0 = {g0:.4g} (Q_V gives {gq:.4g}, R_V gives "
            f"{gr:.4g}): input-to-state stability (Theorem 2) is not guaranteed",
            OffsetWeightWarning,
            stacklevel=stacklevel,
        )
    return g0


def design_feedback(model: Any, feedback: Any, N: int, N_np: int | None = None) -> Feedback | None:
    """The nilpotent feedback for a model: None for a nominal model (M = 0 in the candidate)."""
    if model.W is None:
        return None
    import rempc

    if isinstance(feedback, str):
        if feedback == "deadbeat":
            obj = rempc.nilpotent_feedback(model.A, model.B, method="deadbeat", N_np=N_np)
        elif feedback == "optimal":
            steps = N_np if N_np is not None else min(model.n, max(1, N - 2))
            obj = rempc.nilpotent_feedback(
                model.A,
                model.B,
                method="optimal",
                C=model.C,
                D=model.D,
                Y=model.Y_model,
                W=model.W,
                N_np=steps,
            )
        else:
            raise InvalidArgumentError(
                f"feedback: expected 'optimal', 'deadbeat' or an object, got {feedback!r}"
            )
        fb = _as_feedback(obj)
    else:
        fb = _as_feedback(feedback)
        if not isinstance(fb.source, rempc.NilpotentFeedback):
            # validates the recursion L_{j+1} = A L_j + B M_j and L_{N_np} = 0
            fb = Feedback(fb.L, fb.M, rempc.NilpotentFeedback(model.A, model.B, fb.L, fb.M))
    if fb.L.shape[1:] != (model.n, model.n) or fb.M.shape[1:] != (model.m, model.n):
        raise InvalidArgumentError("feedback: gains of the wrong size for this model")
    if fb.N_np >= N - 1:
        raise InvalidArgumentError(
            f"feedback: N_np = {fb.N_np} must be < N - 1 = {N - 1} (Assumption 2)"
        )
    return fb


def tightened_offsets(
    model: Any, feedback: Feedback | None, N: int, eps: float, tighten: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(H, offsets (N+1, nf) of Y_0..Y_N, steady (nf,))`` in model coordinates.

    Raises
    ------
    EmptySetError
        A tightened set (or ``Y^s``) is empty (Assumption 3 fails); names stage and facet.
    """
    if not (np.isfinite(eps) and eps >= 0):
        raise InvalidArgumentError(f"eps: expected a finite radius >= 0, got {eps}")
    Yd = model.Y_model
    H = np.asarray(Yd.H, float)
    if tighten and model.W is not None and feedback is not None:
        import rempc

        t = rempc.tighten(Yd, model.W, model.C, model.D, feedback.source, N, eps=eps)
        return H, np.asarray(t.offsets, float), np.asarray(t.steady, float)
    h = np.asarray(Yd.h, float)
    steady = h - eps * np.abs(H).sum(axis=1)
    from rempc import Polytope

    if Polytope(H, steady).is_empty():
        raise EmptySetError(
            "the steady-state output set Y^s = Y ⊖ B_eps is empty", stage=N, facet=None
        )
    return H, np.tile(h, (N + 1, 1)), steady
