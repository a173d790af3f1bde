"""Convex inner approximation of the smoke limit lambda >= lambda_min (docs/genset.md §5, step 4).

On the quasi-steady intake manifold the intake pressure depends only on the two speeds
(``W_c(p_im, omega_t) = W_ei(p_im, omega_e)``), so the smoke limit of the reduced model is

    t_delta <= phi(omega_e, omega_t) = t_0 + W_ei / (lambda_min AFs c_inj n_cyl omega_e / 4 pi)

(``t_delta`` in ms). ``phi`` is convex over the envelope, so every tangent plane of the
surface ``t_delta = phi`` lies below it and the intersection of tangent half-spaces is an
inner approximation. The tangent planes are taken on a grid of speeds, then checked on a finer
grid and lowered where the check finds them above ``phi`` (convexity is checked, not assumed).
Since ``phi`` is convex the smoke-limit set itself is not convex (it is the region below a
convex surface); each tangent half-space lies inside it, and the planes are chosen to keep as
much of it as possible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rempc.errors import InvalidArgumentError

from ._equations import NUMPY_OPS, model_equations
from ._genset import Genset

__all__ = ["AfrPolytope", "afr_polytope", "intake_pressure", "smoke_limit_t_delta"]

_Z_NAMES = ("omega_e", "omega_t", "x_vgt", "t_delta", "tau_load", "u_vgt")


def intake_pressure(genset: Genset, omega_e: Any, omega_t: Any) -> np.ndarray:
    """Quasi-steady intake pressure ``p_im(omega_e, omega_t)``, Pa (vectorised bisection).

    Returns NaN where no equilibrium exists (the compressor cannot supply the engine's flow
    even at ambient pressure ratio).
    """
    p = genset.params
    we, wt = np.broadcast_arrays(np.asarray(omega_e, float), np.asarray(omega_t, float))

    def g1(pim: np.ndarray) -> np.ndarray:
        one = np.ones_like(pim)
        _, out = model_equations(
            [we, pim, p.p_amb * one, wt, 50.0 * one],
            [0.5 * one, 0.0 * one, 50.0 * one],
            p,
            NUMPY_OPS,
        )
        return out["W_c"] - out["W_ei"]

    lo = np.full(we.shape, p.p_amb)
    hi = np.full(we.shape, 6.0 * p.p_amb)
    ok = g1(lo) >= 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        pos = g1(mid) >= 0.0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    return np.where(ok, 0.5 * (lo + hi), np.nan)


def smoke_limit_t_delta(genset: Genset, omega_e: Any, omega_t: Any) -> np.ndarray:
    """Largest injection duration (ms) with ``lambda >= lambda_min`` on the manifold.

    NaN where the manifold has no equilibrium.
    """
    p = genset.params
    lam = genset.limits.lambda_min
    we = np.asarray(omega_e, float)
    wt = np.asarray(omega_t, float)
    pim = intake_pressure(genset, we, wt)
    ok = np.isfinite(pim)
    pim_s = np.where(ok, pim, p.p_amb)
    one = np.ones_like(pim_s)
    _, out = model_equations(
        [we * one, pim_s, p.p_amb * one, wt * one, 50.0 * one],
        [0.5 * one, 0 * one, 50 * one],
        p,
        NUMPY_OPS,
    )
    # W_f = c_inj (t_d/1000 - t_0) n_cyl omega_e / (4 pi)
    k = p.c_inj * p.n_cyl * we / (4.0 * math.pi)
    td = 1e3 * (p.t_0 + out["W_ei"] / (lam * p.AFs * k))
    return np.where(ok, td, np.nan)


@dataclass(frozen=True)
class AfrPolytope:
    """Half-spaces ``H z <= h`` over ``z = [omega_e, omega_t, x_vgt, t_delta, tau_load, u_vgt]``.

    Each row reads ``t_delta - a_i omega_e - b_i omega_t <= c_i`` (ms, rad/s): a plane below
    the smoke-limit surface. Coefficients of ``x_vgt``, ``tau_load``, ``u_vgt`` are zero.

    Attributes
    ----------
    H : ndarray, shape (r, 6)
        Row normals over absolute ``z`` (the ``t_delta`` coefficient is 1).
    h : ndarray, shape (r,)
        Offsets in absolute coordinates, ms.
    points : ndarray, shape (r, 2)
        The ``(omega_e, omega_t)`` tangent points, rad/s.
    backoff : ndarray, shape (r,)
        How far each plane was lowered after the grid check, ms (0 where the tangent was
        already below the surface).
    tol : float
        Tolerance on lambda of the verification (``lambda >= lambda_min - tol`` on the check
        grid is guaranteed; in practice the check gives ``lambda >= lambda_min`` exactly on
        the grid).
    kept_fraction : float
        Fraction of the lambda-feasible points of the check grid (within the speed and
        ``t_delta`` bounds) that the polytope admits.
    min_lambda : float
        Smallest lambda over the admitted check-grid points.
    z_names : tuple of str
        Names of the ``z`` coordinates.
    """

    H: np.ndarray
    h: np.ndarray
    points: np.ndarray
    backoff: np.ndarray
    tol: float
    kept_fraction: float
    min_lambda: float
    z_names: tuple[str, ...] = _Z_NAMES

    def deviation(self, z_op: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(H, h - H z_op)``: the same half-spaces in deviation coordinates ``dz = z - z_op``."""
        zo = np.asarray(z_op, dtype=float)
        if zo.shape != (6,):
            raise InvalidArgumentError(f"z_op must have shape (6,), got {zo.shape}")
        return self.H.copy(), self.h - self.H @ zo

    def contains(self, z: Any) -> np.ndarray:
        """Whether absolute points ``z`` (..., 6) satisfy every row."""
        za = np.asarray(z, dtype=float)
        return np.all(za @ self.H.T <= self.h + 1e-12, axis=-1)


def afr_polytope(
    genset: Genset,
    n_speed: int = 5,
    n_turbo: int = 5,
    *,
    n_planes: int = 3,
    points: Any = None,
    check_grid: tuple[int, int, int] = (41, 37, 27),
    tol: float = 1e-3,
) -> AfrPolytope:
    """Inner polytopic approximation of ``lambda >= lambda_min`` in the reduced model's ``(x, u)``.

    Tangent planes of the smoke-limit surface ``t_delta = phi(omega_e, omega_t)``, intersected,
    verified on a ``check_grid`` (engine speed x turbo speed x ``t_delta``) over the bounds of
    Table I; a plane found above the surface on the grid is lowered by the excess (plus
    ``tol`` expressed in ms).

    Because ``phi`` is convex, each tangent half-space is already inside the smoke-limit set
    and every extra plane can only remove volume. The planes are therefore chosen greedily:
    candidates are tangent at an ``n_speed x n_turbo`` grid of speeds over the envelope, and
    ``n_planes`` of them are picked one at a time, each maximising the kept fraction of the
    lambda-feasible check grid. Three planes (default) keep about 94 % of it; more planes trade
    volume for a description that stays tight over more of the envelope.

    Parameters
    ----------
    genset : Genset
    n_speed, n_turbo : int, optional
        Candidate tangent points per axis (>= 1).
    n_planes : int, optional
        Number of planes kept from the candidates (>= 1).
    points : array_like, shape (k, 2), optional
        Explicit tangent points ``(omega_e, omega_t)`` in rad/s; all are used and the
        candidate search is skipped.
    check_grid : tuple of 3 int, optional
        Verification grid sizes.
    tol : float, optional
        Safety margin on lambda used when lowering planes.

    Returns
    -------
    AfrPolytope

    Raises
    ------
    InvalidArgumentError
        On non-positive grid sizes, a negative ``tol`` or badly shaped ``points``.

    Examples
    --------
    >>> from rempc.engine import Genset, afr_polytope
    >>> poly = afr_polytope(Genset())
    >>> poly.H.shape, bool(poly.min_lambda >= 1.4 - poly.tol)
    ((3, 6), True)
    """
    if not isinstance(genset, Genset):
        raise InvalidArgumentError(f"genset must be a Genset, got {type(genset).__name__}")
    if (
        int(n_speed) < 1
        or int(n_turbo) < 1
        or int(n_planes) < 1
        or any(int(c) < 2 for c in check_grid)
    ):
        raise InvalidArgumentError(
            "n_speed, n_turbo, n_planes must be >= 1 and check_grid sizes >= 2"
        )
    if not (tol >= 0.0):
        raise InvalidArgumentError(f"tol must be >= 0, got {tol}")
    lim = genset.limits
    lam_min = lim.lambda_min
    we_lo, we_hi = lim.omega_e
    wt_lo, wt_hi = lim.omega_t

    def phi(we: np.ndarray, wt: np.ndarray) -> np.ndarray:
        return smoke_limit_t_delta(genset, we, wt)

    # tangent points, inset from the envelope edges
    def pts(lo: float, hi: float, n: int) -> np.ndarray:
        if n == 1:
            return np.array([0.5 * (lo + hi)])
        return lo + (hi - lo) * (np.arange(n) + 0.5) / n

    if points is not None:
        P = np.asarray(points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 1 or not np.all(np.isfinite(P)):
            raise InvalidArgumentError(f"points must be a finite (k, 2) array, got shape {P.shape}")
        WE, WT = P[:, 0].copy(), P[:, 1].copy()
    else:
        WE, WT = np.meshgrid(
            pts(we_lo, we_hi, int(n_speed)), pts(wt_lo, wt_hi, int(n_turbo)), indexing="ij"
        )
        WE, WT = WE.ravel(), WT.ravel()
    f0 = phi(WE, WT)
    ok = np.isfinite(f0)
    WE, WT, f0 = WE[ok], WT[ok], f0[ok]
    d_we = 1e-4 * (we_hi - we_lo)
    d_wt = 1e-4 * (wt_hi - wt_lo)
    a = (phi(WE + d_we, WT) - phi(WE - d_we, WT)) / (2 * d_we)
    b = (phi(WE, WT + d_wt) - phi(WE, WT - d_wt)) / (2 * d_wt)
    c = f0 - a * WE - b * WT  # plane: t_d <= a we + b wt + c
    good = np.isfinite(a) & np.isfinite(b)
    a, b, c, WE, WT = a[good], b[good], c[good], WE[good], WT[good]

    # verification grid
    ne, nt, nd = (int(v) for v in check_grid)
    ge = np.linspace(we_lo, we_hi, ne)
    gt = np.linspace(wt_lo, wt_hi, nt)
    GE, GT = np.meshgrid(ge, gt, indexing="ij")
    PHI = phi(GE, GT)
    valid = np.isfinite(PHI)
    gd = np.linspace(lim.t_delta[0], lim.t_delta[1], nd)
    TD = gd[None, None, :]
    feas = valid[..., None] & (TD <= PHI[..., None])
    n_feas = max(int(feas.sum()), 1)

    def kept_of(env2: np.ndarray) -> float:
        return float((feas & (TD <= env2[..., None])).sum() / n_feas)

    if points is None and int(n_planes) < len(c):
        # greedy choice of the planes that keep most of the feasible grid
        chosen: list[int] = []
        cur = np.full(GE.shape, np.inf)
        for _ in range(int(n_planes)):
            best_i, best_k = -1, -1.0
            for i in range(len(c)):
                if i in chosen:
                    continue
                k_i = kept_of(np.minimum(cur, a[i] * GE + b[i] * GT + c[i]))
                if k_i > best_k:
                    best_i, best_k = i, k_i
            chosen.append(best_i)
            cur = np.minimum(cur, a[best_i] * GE + b[best_i] * GT + c[best_i])
        idx = np.array(chosen)
        a, b, c, WE, WT = a[idx], b[idx], c[idx], WE[idx], WT[idx]
    # lambda tolerance in ms of t_delta: lambda ~ 1/(t_d - t_0), so dt_d = (t_d - t_0) tol / lam
    t0_ms = genset.params.t_0 * 1e3
    margin = np.where(valid, (PHI - t0_ms) * tol / lam_min, 0.0)
    backoff = np.zeros_like(c)
    for _ in range(50):
        planes = a[:, None, None] * GE + b[:, None, None] * GT + (c - backoff)[:, None, None]
        env = planes.min(axis=0)
        act = planes.argmin(axis=0)
        excess = np.where(valid, env - (PHI - margin), -np.inf)
        if not np.any(excess > 0):
            break
        for i in range(len(c)):
            sel = (act == i) & (excess > 0)
            if np.any(sel):
                backoff[i] += float(excess[sel].max()) + 1e-12
    H = np.zeros((len(c), 6))
    H[:, 0] = -a
    H[:, 1] = -b
    H[:, 3] = 1.0
    h = c - backoff

    # statistics on a (we, wt, t_d) grid within the bounds
    env = (a[:, None, None] * GE + b[:, None, None] * GT + h[:, None, None]).min(axis=0)
    admitted = valid[..., None] & (TD <= env[..., None])
    kept = kept_of(env)
    # lambda at admitted points: lam = lam_min (phi - t0) / (t_d - t0)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_grid = lam_min * (PHI[..., None] - t0_ms) / (TD - t0_ms)
    min_lam = float(lam_grid[admitted].min()) if admitted.any() else math.inf
    return AfrPolytope(
        H=H,
        h=h,
        points=np.c_[WE, WT],
        backoff=backoff,
        tol=float(tol),
        kept_fraction=kept,
        min_lambda=min_lam,
    )
