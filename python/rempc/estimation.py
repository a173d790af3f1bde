"""State estimation from measured outputs: Kalman filters and the offset-free observer.

The plant model of an estimator is

    x⁺ = A x + B u + w,     y_m = C_m x + v,      w ~ N(0, Q_w),  v ~ N(0, R_v),

with ``C_m`` the *measured* outputs (not the constrained outputs ``C, D`` of a
:class:`rempc.LinearModel`). The filters are in the "current estimate" form: each
:meth:`update` takes the input applied since the last update and the new measurement,

    x̂⁻ = A x̂ + B u,    e = y_m − C_m x̂⁻,    x̂ = x̂⁻ + L e,

with the gain ``L = P⁻ C_mᵀ (C_m P⁻ C_mᵀ + R_v)⁻¹`` from the a-priori covariance ``P⁻``:
the stabilising solution of the discrete algebraic Riccati equation (scipy's
``solve_discrete_are``) for the steady-state filter, or the Riccati recursion for the
time-varying one. :attr:`KalmanFilter.predictor_gain` ``= A L`` is the gain of the one-step
predictor ``x̂_{k+1|k} = A x̂_{k|k−1} + B u_k + A L e_k`` (what ``control.dlqe`` returns).

The offset-free observer (Pannocchia & Rawlings, AIChE J. 49(2), 2003) augments the state with
a constant disturbance ``d`` (``d⁺ = d``):

    x⁺ = A x + B u + B_d d,     y_m = C_m x + C_d d,

and estimates ``(x, d)`` with a Kalman filter of the augmented system. Its estimate converges
to zero offset under a constant unknown disturbance when the augmented pair is detectable,
i.e. ``(A, C_m)`` is detectable and ``rank [[A − I, B_d], [C_m, C_d]] = n + n_d``; both are
checked at construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rempc import _validate
from rempc.errors import DimensionError, InvalidArgumentError

__all__ = ["KalmanFilter", "OffsetFreeObserver", "Estimate", "disturbance_model"]


def _mat(name: str, M: Any, shape: tuple[int | None, int | None]) -> np.ndarray:
    return _validate.matrix(name, M, shape)


def _vec(name: str, v: Any, n: int) -> np.ndarray:
    return _validate.vector(name, v, n)


def _psd(name: str, M: np.ndarray, definite: bool) -> np.ndarray:
    if not np.allclose(M, M.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(M).max()))):
        raise InvalidArgumentError(f"{name}: expected a symmetric matrix")
    ev = np.linalg.eigvalsh(0.5 * (M + M.T))
    floor = 1e-12 * max(1.0, float(np.abs(ev).max()))
    if ev.min() < -floor or (definite and ev.min() <= floor):
        kind = "positive definite" if definite else "positive semidefinite"
        raise InvalidArgumentError(
            f"{name}: expected a {kind} matrix (smallest eigenvalue {ev.min():.3g})"
        )
    return 0.5 * (M + M.T)


def _detectable(A: np.ndarray, C: np.ndarray, tol: float = 1e-9) -> list[complex]:
    """Eigenvalues of A with |λ| ≥ 1 that C does not observe (PBH test); empty if detectable."""
    n = A.shape[0]
    bad = []
    for lam in np.linalg.eigvals(A):
        if abs(lam) < 1.0 - tol:
            continue
        M = np.vstack([lam * np.eye(n) - A, C.astype(complex)])
        s = np.linalg.svd(M, compute_uv=False)
        if s.min() <= tol * max(1.0, s.max()):
            bad.append(complex(lam))
    return bad


@dataclass(frozen=True)
class Estimate:
    """One estimator update.

    Attributes
    ----------
    x : ndarray, shape (n,)
        State estimate after the measurement.
    d : ndarray, shape (n_d,)
        Disturbance estimate (empty for a plain Kalman filter).
    innovation : ndarray, shape (p,)
        ``y_m − C_m x̂⁻ (− C_d d̂⁻)``.
    innovation_ok : bool
        Whether every normalised innovation ``|e_i| / sqrt(S_ii)`` is within the filter's
        ``innovation_bound`` (a measurement jump or a sensor fault otherwise; the estimate is
        still updated, and the caller decides).
    """

    x: np.ndarray
    d: np.ndarray
    innovation: np.ndarray
    innovation_ok: bool


class KalmanFilter:
    """Discrete Kalman filter of ``x⁺ = A x + B u + w``, ``y_m = C_m x + v``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    C_m : array_like, shape (p, n)
        Measured outputs.
    Q_w : array_like, shape (n, n)
        Process-noise covariance (positive semidefinite).
    R_v : array_like, shape (p, p)
        Measurement-noise covariance (positive definite).
    steady_state : bool
        The constant gain of the steady-state filter (default), or the time-varying gain of
        the Riccati recursion from ``P0``.
    x0 : array_like, shape (n,), optional
        Initial estimate (default zero).
    P0 : array_like, shape (n, n), optional
        Initial a-priori covariance of the time-varying filter (default the steady-state one).
    innovation_bound : float
        Bound on each normalised innovation (default 6: a 6σ jump is reported).

    Raises
    ------
    DimensionError
        On a matrix of the wrong shape or with non-finite entries.
    InvalidArgumentError
        On a covariance that is not symmetric positive (semi)definite, an
        undetectable ``(A, C_m)`` (the eigenvalues ``C_m`` cannot see are named), or a
        Riccati equation without a stabilising solution.

    Examples
    --------
    >>> import numpy as np
    >>> kf = KalmanFilter([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]], [[1.0, 0.0]],
    ...                   Q_w=1e-4 * np.eye(2), R_v=[[1e-2]])
    >>> est = kf.update([0.0], [0.05])
    >>> est.x.shape, bool(est.innovation_ok)
    ((2,), True)
    """

    def __init__(
        self,
        A: Any,
        B: Any,
        C_m: Any,
        Q_w: Any,
        R_v: Any,
        *,
        steady_state: bool = True,
        x0: Any = None,
        P0: Any = None,
        innovation_bound: float = 6.0,
    ) -> None:
        self.A = _mat("A", A, (None, None))
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise DimensionError(f"A: expected a square matrix, got {self.A.shape}")
        self.B = _mat("B", B, (n, None))
        self.C_m = _mat("C_m", C_m, (None, n))
        p = self.C_m.shape[0]
        self.Q_w = _psd("Q_w", _mat("Q_w", Q_w, (n, n)), definite=False)
        self.R_v = _psd("R_v", _mat("R_v", R_v, (p, p)), definite=True)
        if not (np.isfinite(innovation_bound) and innovation_bound > 0):
            raise InvalidArgumentError(
                f"innovation_bound: expected a positive number, got {innovation_bound}"
            )
        self.innovation_bound = float(innovation_bound)
        bad = _detectable(self.A, self.C_m)
        if bad:
            raise InvalidArgumentError(
                f"(A, C_m): not detectable; the measured outputs do not see the modes "
                f"{[complex(round(b.real, 6), round(b.imag, 6)) for b in bad]} (|λ| ≥ 1)"
            )
        self.P_steady = self._dare()
        self.steady_state = bool(steady_state)
        self.n, self.m, self.p = n, self.B.shape[1], p
        self._x0 = np.zeros(n) if x0 is None else _vec("x0", x0, n)
        self._P0 = self.P_steady if P0 is None else _psd("P0", _mat("P0", P0, (n, n)), False)
        self.reset()

    def _dare(self) -> np.ndarray:
        from scipy.linalg import solve_discrete_are

        try:
            P = solve_discrete_are(self.A.T, self.C_m.T, self.Q_w, self.R_v)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise InvalidArgumentError(
                f"(A, C_m, Q_w, R_v): the Riccati equation has no stabilising solution ({exc})"
            ) from exc
        return 0.5 * (P + P.T)

    def _gain(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        S = self.C_m @ P @ self.C_m.T + self.R_v
        L = np.linalg.solve(S, self.C_m @ P).T
        return L, S

    @property
    def gain(self) -> np.ndarray:
        """The steady-state filter gain ``L`` (n, p) of ``x̂ = x̂⁻ + L e``."""
        return self._gain(self.P_steady)[0]

    @property
    def predictor_gain(self) -> np.ndarray:
        """``A L``: the gain of the one-step predictor (``control.dlqe``'s ``L``)."""
        return self.A @ self.gain

    @property
    def x(self) -> np.ndarray:
        """The current estimate."""
        return self._x.copy()

    @property
    def P(self) -> np.ndarray:
        """The current a-posteriori covariance."""
        return self._P_post.copy()

    def reset(self, x0: Any = None) -> None:
        """Restart from ``x0`` (default the constructor's) and the initial covariance."""
        self._x = self._x0.copy() if x0 is None else _vec("x0", x0, self.n)
        self._P_prior = self._P0.copy()
        L, _ = self._gain(self._P_prior)
        self._P_post = (np.eye(self.n) - L @ self.C_m) @ self._P_prior
        self._first = True

    def _correct(self, x_prior: np.ndarray, y: np.ndarray) -> Estimate:
        P_prior = self.P_steady if self.steady_state else self._P_prior
        L, S = self._gain(P_prior)
        e = y - self.C_m @ x_prior
        self._x = x_prior + L @ e
        I_LC = np.eye(self.n) - L @ self.C_m
        # Joseph form: stays symmetric positive semidefinite in floating point
        self._P_post = I_LC @ P_prior @ I_LC.T + L @ self.R_v @ L.T
        ok = bool(np.all(np.abs(e) <= self.innovation_bound * np.sqrt(np.diag(S))))
        return Estimate(self._x.copy(), np.zeros(0), e, ok)

    def update(self, u: Any, y_m: Any) -> Estimate:
        """Predict with the input ``u`` applied since the last update, correct with ``y_m``.

        The first call after construction or :meth:`reset` only corrects (``x̂⁻ = x0``).

        Parameters
        ----------
        u : array_like, shape (m,)
        y_m : array_like, shape (p,)

        Returns
        -------
        Estimate

        Raises
        ------
        DimensionError
            On a vector of the wrong size, or one that is complex, not numeric or not finite.
        """
        u_ = _vec("u", u, self.m)
        y = _vec("y_m", y_m, self.p)
        if self._first:
            x_prior = self._x
            self._first = False
        else:
            x_prior = self.A @ self._x + self.B @ u_
            if not self.steady_state:
                self._P_prior = self.A @ self._P_post @ self.A.T + self.Q_w
        return self._correct(x_prior, y)


def disturbance_model(kind: str, A: Any, B: Any, C_m: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(B_d, C_d)`` of a standard disturbance model.

    Parameters
    ----------
    kind : {"input", "output", "state"}
        ``"input"``: ``B_d = B``, ``C_d = 0`` (a constant input offset, one per input);
        ``"output"``: ``B_d = 0``, ``C_d = I`` (a constant offset on each measured output);
        ``"state"``: ``B_d = I``, ``C_d = 0`` (a constant additive state disturbance).
    A, B, C_m : array_like
        The model.

    Returns
    -------
    (B_d, C_d) : ndarray

    Raises
    ------
    InvalidArgumentError
        On an unknown kind.
    """
    A_ = _mat("A", A, (None, None))
    n = A_.shape[0]
    B_ = _mat("B", B, (n, None))
    C_ = _mat("C_m", C_m, (None, n))
    p = C_.shape[0]
    if kind == "input":
        return B_.copy(), np.zeros((p, B_.shape[1]))
    if kind == "output":
        return np.zeros((n, p)), np.eye(p)
    if kind == "state":
        return np.eye(n), np.zeros((p, n))
    raise InvalidArgumentError(f"kind: expected 'input', 'output' or 'state', got {kind!r}")


class OffsetFreeObserver:
    """Kalman filter of the disturbance-augmented model ``[x; d]`` (offset-free estimation).

    Parameters
    ----------
    A, B, C_m : array_like
        The model (measured outputs ``C_m``).
    disturbance : {"input", "output", "state"} or (B_d, C_d)
        The disturbance model (see :func:`disturbance_model`), or user-given matrices
        ``B_d`` (n, n_d) and ``C_d`` (p, n_d).
    Q_w : array_like, shape (n, n)
        Covariance of the state noise.
    Q_d : array_like, shape (n_d, n_d)
        Covariance of the disturbance's random walk (how fast ``d̂`` may move).
    R_v : array_like, shape (p, p)
        Measurement-noise covariance.
    steady_state, x0, d0, innovation_bound
        As :class:`KalmanFilter` (``d0`` the initial disturbance estimate, default zero).

    Raises
    ------
    DimensionError
        On a matrix or vector of the wrong shape.
    InvalidArgumentError
        When the augmented system is not detectable, naming the condition that fails:
        ``(A, C_m)`` not detectable, or ``rank [[A − I, B_d], [C_m, C_d]] < n + n_d`` (too
        many disturbances for the measurements, or one the measurements cannot tell from the
        state); and on covariances that are not symmetric positive (semi)definite.

    Examples
    --------
    >>> import numpy as np
    >>> obs = OffsetFreeObserver([[0.9]], [[1.0]], [[1.0]], "input", Q_w=[[1e-4]],
    ...                          Q_d=[[1e-4]], R_v=[[1e-4]])
    >>> x = np.zeros(1)
    >>> for _ in range(200):                       # the plant has an unknown input offset 0.3
    ...     x = 0.9 * x + 1.0 * (0.0 + 0.3)
    ...     est = obs.update([0.0], x)
    >>> round(float(est.d[0]), 3)
    0.3
    """

    def __init__(
        self,
        A: Any,
        B: Any,
        C_m: Any,
        disturbance: Any,
        Q_w: Any,
        Q_d: Any,
        R_v: Any,
        *,
        steady_state: bool = True,
        x0: Any = None,
        d0: Any = None,
        innovation_bound: float = 6.0,
    ) -> None:
        A_ = _mat("A", A, (None, None))
        n = A_.shape[0]
        if A_.shape != (n, n):
            raise DimensionError(f"A: expected a square matrix, got {A_.shape}")
        B_ = _mat("B", B, (n, None))
        C_ = _mat("C_m", C_m, (None, n))
        p = C_.shape[0]
        if isinstance(disturbance, str):
            B_d, C_d = disturbance_model(disturbance, A_, B_, C_)
        else:
            try:
                Bd_in, Cd_in = disturbance
            except (TypeError, ValueError) as exc:
                raise InvalidArgumentError(
                    "disturbance: expected 'input', 'output', 'state' or a pair (B_d, C_d)"
                ) from exc
            B_d = _mat("B_d", Bd_in, (n, None))
            C_d = _mat("C_d", Cd_in, (p, B_d.shape[1]))
        n_d = B_d.shape[1]
        if n_d > p:
            raise InvalidArgumentError(
                f"disturbance: {n_d} disturbances but {p} measured outputs; at most one "
                "disturbance per measured output can be estimated (rank condition)"
            )
        bad = _detectable(A_, C_)
        if bad:
            raise InvalidArgumentError(
                f"(A, C_m): not detectable (modes {bad} are not seen by the measured outputs), "
                "so no augmented observer can be detectable"
            )
        M = np.block([[A_ - np.eye(n), B_d], [C_, C_d]])
        rank = int(np.linalg.matrix_rank(M))
        if rank < n + n_d:
            raise InvalidArgumentError(
                f"(B_d, C_d): rank [[A - I, B_d], [C_m, C_d]] = {rank} < n + n_d = {n + n_d}: "
                "the measurements cannot tell these disturbances from the state at steady "
                "state (the augmented system is not detectable)"
            )
        self.A, self.B, self.C_m, self.B_d, self.C_d = A_, B_, C_, B_d, C_d
        self.n, self.n_d, self.p, self.m = n, n_d, p, B_.shape[1]
        Aa = np.block([[A_, B_d], [np.zeros((n_d, n)), np.eye(n_d)]])
        Ba = np.vstack([B_, np.zeros((n_d, self.m))])
        Ca = np.hstack([C_, C_d])
        Qa = np.zeros((n + n_d, n + n_d))
        Qa[:n, :n] = _mat("Q_w", Q_w, (n, n))
        Qa[n:, n:] = _mat("Q_d", Q_d, (n_d, n_d))
        xa0 = np.concatenate(
            [
                np.zeros(n) if x0 is None else _vec("x0", x0, n),
                np.zeros(n_d) if d0 is None else _vec("d0", d0, n_d),
            ]
        )
        self._kf = KalmanFilter(
            Aa,
            Ba,
            Ca,
            Qa,
            R_v,
            steady_state=steady_state,
            x0=xa0,
            innovation_bound=innovation_bound,
        )

    @property
    def gain(self) -> np.ndarray:
        """The steady-state gain ``[L_x; L_d]`` (n + n_d, p) of the augmented filter."""
        return self._kf.gain

    @property
    def x(self) -> np.ndarray:
        """The current state estimate."""
        return self._kf.x[: self.n]

    @property
    def d(self) -> np.ndarray:
        """The current disturbance estimate."""
        return self._kf.x[self.n :]

    def reset(self, x0: Any = None, d0: Any = None) -> None:
        """Restart the estimate (default the constructor's initial values)."""
        if x0 is None and d0 is None:
            self._kf.reset()
            return
        xa = self._kf._x0.copy()
        if x0 is not None:
            xa[: self.n] = _vec("x0", x0, self.n)
        if d0 is not None:
            xa[self.n :] = _vec("d0", d0, self.n_d)
        self._kf.reset(xa)

    def update(self, u: Any, y_m: Any) -> Estimate:
        """One update with the input applied since the last one and the new measurement.

        Returns
        -------
        Estimate
            ``x`` and ``d`` split.
        """
        est = self._kf.update(u, y_m)
        return Estimate(est.x[: self.n], est.x[self.n :], est.innovation, est.innovation_ok)

    def steady_target_rhs(self) -> np.ndarray:
        """``B_d d̂``: the known affine term of the prediction ``x⁺ = A x + B u + B_d d̂``."""
        return self.B_d @ self.d
