"""Offline tuning of CT-TMPC's tracking weights (docs/method.md §4).

``Q = L_Q L_Qᵀ``, ``R = L_R L_Rᵀ`` with the lower-triangular Cholesky factors as the free
parameters (so Q, R stay positive semidefinite; a ``1e-9 I`` floor keeps them definite),
chosen by a derivative-free scipy optimiser (Nelder–Mead or Powell) to minimise the cumulative
economic cost ``Σ_k l(x_k, u_k, p_k)`` of a closed-loop simulation of :class:`CtTmpc` on a
reference, with the controller's own linear model as the plant (nominal, ``w = 0``). The result
is recorded (JSON) so that reproduction runs don't retune.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rempc.errors import InfeasibleError, InvalidArgumentError

__all__ = [
    "TuningResult",
    "cholesky_params",
    "closed_loop_cost",
    "tune_tracking_weights",
    "weights_from_params",
]

_FLOOR = 1e-9


def _tril(k: int) -> tuple[np.ndarray, np.ndarray]:
    return np.tril_indices(k)


def cholesky_params(Q: Any, R: Any) -> np.ndarray:
    """The parameter vector ``[vech(L_Q); vech(L_R)]`` of positive definite Q, R."""
    LQ = np.linalg.cholesky(np.asarray(Q, float))
    LR = np.linalg.cholesky(np.asarray(R, float))
    return np.concatenate([LQ[_tril(LQ.shape[0])], LR[_tril(LR.shape[0])]])


def weights_from_params(theta: Any, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, R) = (L_Q L_Qᵀ + 1e-9 I, L_R L_Rᵀ + 1e-9 I)`` from the parameter vector."""
    theta = np.asarray(theta, float)
    kq = n * (n + 1) // 2
    if theta.shape != (kq + m * (m + 1) // 2,):
        raise InvalidArgumentError(f"theta: expected {kq + m * (m + 1) // 2} parameters")
    LQ = np.zeros((n, n))
    LQ[_tril(n)] = theta[:kq]
    LR = np.zeros((m, m))
    LR[_tril(m)] = theta[kq:]
    return LQ @ LQ.T + _FLOOR * np.eye(n), LR @ LR.T + _FLOOR * np.eye(m)


def closed_loop_cost(ctrl: Any, reference: Any, x0: Any = None) -> tuple[float, dict]:
    """Cumulative economic cost of a nominal closed loop of ``ctrl`` on its own model.

    Parameters
    ----------
    ctrl : HorizonController
    reference : array_like, shape (K,) or (K, n_params)
        The economic parameter at each step.
    x0 : array_like, optional
        Initial absolute state (default: the target of ``reference[0]``).

    Returns
    -------
    total : float
        ``Σ_k l(x_k, u_k, p_k)`` (the controller's economic cost, absolute units).
    info : dict
        ``x`` (K+1, n), ``u`` (K, m), ``stage_cost`` (K,), ``fallbacks`` (count of steps
        not on the solver's plan).

    Raises
    ------
    InfeasibleError
        If ``x0`` is defaulted and the target of ``reference[0]`` is not admissible.
    """
    model, cost = ctrl.model, ctrl.cost
    ref = np.asarray(reference, float).reshape(len(reference), -1)
    if x0 is None:
        status, xs, _ = ctrl.target_model(ref[0])
        if status != "solved":
            raise InfeasibleError(f"x0: no admissible steady target for reference[0] = "
                                  f"{ref[0]} (status {status!r}); pass x0 explicitly")
        x = xs + model.x_offset
    else:
        x = np.asarray(x0, float)
    ctrl.reset()
    K = ref.shape[0]
    X = np.empty((K + 1, model.n))
    U = np.empty((K, model.m))
    L = np.empty(K)
    X[0] = x
    n_fb = 0
    npx = model.n_physical
    for k in range(K):
        res = ctrl.step(X[k], ref[k])
        n_fb += res.fallback != "none"
        U[k] = res.u
        L[k] = cost.value(np.concatenate([X[k][:npx], U[k]]), ref[k])
        X[k + 1] = model.next_state(X[k], U[k])
    return float(L.sum()), {"x": X, "u": U, "stage_cost": L, "fallbacks": n_fb}


@dataclass
class TuningResult:
    """The recorded outcome of :func:`tune_tracking_weights`.

    Attributes
    ----------
    Q, R : list of list of float
        Tuned weights (use ``np.asarray``), or via :meth:`weights`.
    cost, initial_cost : float
        Cumulative economic cost at the tuned and at the initial weights.
    method : str
    n_evaluations : int
    elapsed_s : float
    settings : dict
        N, reference length, optimiser options, etc.
    """

    Q: list
    R: list
    cost: float
    initial_cost: float
    method: str
    n_evaluations: int
    elapsed_s: float
    settings: dict = field(default_factory=dict)

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, R)`` as arrays."""
        return np.asarray(self.Q, float), np.asarray(self.R, float)

    def save(self, path: str | Path) -> None:
        """Write the result as JSON (creating the folder if needed)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(self), indent=2))

    @classmethod
    def load(cls, path: str | Path) -> TuningResult:
        """Read a result written by :meth:`save`."""
        return cls(**json.loads(Path(path).read_text()))


def tune_tracking_weights(model: Any, cost: Any, reference: Any, *, N: int = 10,
                          QV: Any = None, RV: Any = None, feedback: Any = "optimal",
                          x0: Any = None, Q0: Any = None, R0: Any = None,
                          method: str = "Nelder-Mead", maxiter: int = 200,
                          path: str | Path | None = None, backend: str = "auto",
                          **ctrl_kwargs: Any) -> TuningResult:
    """Tune CT-TMPC's Q, R on a closed-loop simulation (docs/method.md §4).

    Parameters
    ----------
    model : rempc.LinearModel
        The controller's model, also used as the (nominal) plant.
    cost : rempc.ResidualCost
        The economic cost that is accumulated (and that gives the target).
    reference : array_like, shape (K,) or (K, n_params)
        Economic parameter per step (the paper: a 150 s random power reference).
    N, QV, RV, feedback, backend, **ctrl_kwargs
        Passed to :class:`rempc.controllers.CtTmpc`.
    x0 : array_like, optional
        Initial state (default: the target of ``reference[0]``).
    Q0, R0 : array_like, optional
        Initial weights (default identity).
    method : {"Nelder-Mead", "Powell"}
    maxiter : int
        Optimiser iterations.
    path : str or Path, optional
        If given and the file exists, the recorded result is loaded and returned without
        retuning; otherwise the new result is saved there.

    Returns
    -------
    TuningResult
        ``cost <= initial_cost`` always (the initial point is kept if nothing is better).
    """
    from scipy.optimize import minimize

    from rempc.controllers import CtTmpc

    if path is not None and Path(path).exists():
        return TuningResult.load(path)
    if method not in ("Nelder-Mead", "Powell"):
        raise InvalidArgumentError(f"method: expected 'Nelder-Mead' or 'Powell', got {method!r}")
    n, m = model.n, model.m
    Q0_ = np.eye(n) if Q0 is None else np.asarray(Q0, float)
    R0_ = np.eye(m) if R0 is None else np.asarray(R0, float)
    theta0 = cholesky_params(Q0_, R0_)
    ctrl = CtTmpc(model, cost, N=N, QV=QV, RV=RV, feedback=feedback, backend=backend,
                  Q=Q0_, R=R0_, **ctrl_kwargs)
    evals: dict[str, Any] = {"n": 0, "best": np.inf, "theta": theta0}

    def objective(theta: np.ndarray) -> float:
        Q, R = weights_from_params(theta, n, m)
        ctrl.set_tracking_weights(Q, R)
        total, _ = closed_loop_cost(ctrl, reference, x0)
        evals["n"] += 1
        if not np.isfinite(total):
            total = 1e300
        if total < evals["best"]:
            evals["best"], evals["theta"] = total, np.array(theta)
        return total

    t0 = time.perf_counter()
    initial = objective(theta0)
    opts = {"maxiter": int(maxiter), "xatol": 1e-4, "fatol": 1e-9 * max(1.0, abs(initial))} \
        if method == "Nelder-Mead" else {"maxiter": int(maxiter), "xtol": 1e-4}
    minimize(objective, theta0, method=method, options=opts)
    Q, R = weights_from_params(evals["theta"], n, m)
    result = TuningResult(Q=Q.tolist(), R=R.tolist(), cost=float(evals["best"]),
                          initial_cost=float(initial), method=method,
                          n_evaluations=int(evals["n"]), elapsed_s=time.perf_counter() - t0,
                          settings={"N": N, "reference_length": len(reference),
                                    "maxiter": int(maxiter), "backend": ctrl.backend})
    if path is not None:
        result.save(path)
    return result
