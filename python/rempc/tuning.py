"""Offline tuning of CT-TMPC's tracking weights (docs/method.md §4, paper §V.C).

``Q = L_Q L_Qᵀ``, ``R = L_R L_Rᵀ`` with lower-triangular Cholesky factors as the free
parameters (so Q, R are positive definite for every parameter vector), chosen by a
derivative-free scipy optimiser (Nelder–Mead or Powell) that stops on a stated tolerance, to
minimise the cumulative economic cost ``Σ_k l(x_k, u_k, p_k)`` of a closed loop of
:class:`~rempc.controllers.CtTmpc` on a reference. The plant of that closed loop is the
controller's own linear model (nominal, ``w = 0``: the paper's offline tuning) unless another
plant is given (for example the full genset, :mod:`rempc.experiments.tmpc_tuning`).

The factors are taken in Bryson-normalised coordinates: with ``S = diag(r)`` the ranges of the
signals (Bryson's rule: weight ``1/r_i²`` on a signal whose acceptable excursion is ``r_i``),

    Q = S⁻¹ L Lᵀ S⁻¹,    L lower triangular,  L_ii = exp(d_i),  L_ij = l_ij (i > j),

a log-Cholesky factor (positive diagonal for every parameter vector): ``d = 0, l = 0`` is the
Bryson diagonal, a tolerance on ``d`` is a relative one on the weights, and a weight matrix of
low rank (weights on a few combinations of signals, which is where the genset's tuning goes)
is reached at finite parameters (``d_i`` at its lower bound, ``l`` finite).
:class:`CholeskyWeights` maps parameters to weights and back for three parametrisations:

``"physical"`` (default)
    Full Cholesky factors of Q over the physical states and of R over the inputs. The states
    a model adds to carry the previous input (the VGT slew, docs/method.md §6) get a ``1e-9``
    weight: their deviation ``u_{j−1} − u_a`` is the previous stage's input deviation, which R
    already weighs.
``"full"``
    Full Cholesky factors of the whole Q (previous-input block included, ranged like the
    inputs) and of R.
``"scales"``
    Only a scale per signal, ``Q = E Q_b E``, ``R = F R_b F`` with ``E = diag(exp(d))`` over
    the physical states and ``F`` over the inputs, of base weights ``Q_b, R_b`` (default the
    Bryson diagonal, when this is the diagonal-weight tuning; from a tuned start, it retunes
    each signal's gain and keeps the start's cross terms).

Examples
--------
>>> import numpy as np
>>> from rempc.tuning import CholeskyWeights
>>> cw = CholeskyWeights(n=2, m=1, x_range=[10.0, 1.0], u_range=[2.0])
>>> Q, R = cw.weights(np.zeros(cw.size))          # the Bryson diagonal
>>> np.diag(Q).round(4).tolist(), R.tolist()
([0.01, 1.0], [[0.25]])
>>> theta = np.random.default_rng(0).normal(size=cw.size)
>>> bool(np.allclose(cw.params(*cw.weights(theta)), theta))
True
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from rempc.errors import DimensionError, InfeasibleError, InvalidArgumentError

__all__ = [
    "CholeskyWeights",
    "PARAMETRISATIONS",
    "TuningResult",
    "closed_loop_cost",
    "tune_tracking_weights",
]

#: Weight on states that carry no tracking meaning (the previous-input block).
_FLOOR = 1e-9

#: The parametrisations of :class:`CholeskyWeights`.
PARAMETRISATIONS = ("physical", "full", "scales")

#: Objective value for a closed loop that could not be run to its end (plant left its domain,
#: non-finite cost): large and finite, so that the simplex arithmetic stays finite.
_PENALTY = 1e12


def _positive_ranges(name: str, r: Any, k: int) -> np.ndarray:
    r = np.ones(k) if r is None else np.asarray(r, float).ravel()
    if r.shape != (k,):
        raise DimensionError(f"{name}: expected {k} ranges, got shape {r.shape}")
    if not np.all(np.isfinite(r) & (r > 0)):
        raise InvalidArgumentError(f"{name}: expected finite positive ranges, got {r.tolist()}")
    return r


@dataclass(frozen=True)
class CholeskyWeights:
    """Parameters ↔ tracking weights ``(Q, R)`` through Bryson-normalised Cholesky factors.

    Parameters
    ----------
    n, m : int
        State and input dimensions of the model.
    n_physical : int, optional
        States with tracking meaning (default ``n``); the rest (the previous-input block of a
        slew-augmented model) are weighted ``1e-9`` unless ``kind="full"``.
    x_range : array_like, shape (n_physical,), optional
        Bryson ranges of the physical states (default ones).
    u_range : array_like, shape (m,), optional
        Bryson ranges of the inputs (default ones); they also range the previous-input block
        for ``kind="full"``.
    kind : {"physical", "full", "scales"}
        The parametrisation (module docstring).
    Q_base, R_base : array_like, optional
        The base weights of ``kind="scales"`` (default the Bryson diagonal); ignored
        otherwise.

    Attributes
    ----------
    size : int
        Number of parameters.
    """

    n: int
    m: int
    n_physical: int | None = None
    x_range: Any = None
    u_range: Any = None
    kind: str = "physical"
    Q_base: Any = None
    R_base: Any = None

    def __post_init__(self) -> None:
        n, m = int(self.n), int(self.m)
        npx = n if self.n_physical is None else int(self.n_physical)
        if n < 1 or m < 1 or not 1 <= npx <= n:
            raise InvalidArgumentError(
                f"n, m, n_physical: expected n >= n_physical >= 1 and m >= 1, got {n}, {m}, {npx}"
            )
        if self.kind not in PARAMETRISATIONS:
            raise InvalidArgumentError(
                f"kind: expected one of {PARAMETRISATIONS}, got {self.kind!r}"
            )
        xr = _positive_ranges("x_range", self.x_range, npx)
        ur = _positive_ranges("u_range", self.u_range, m)
        if self.kind == "full" and n > npx:
            extra = n - npx
            if extra % m:
                raise InvalidArgumentError(
                    f"kind: 'full' needs the {extra} non-physical "
                    f"states to be whole copies of the {m} inputs"
                )
            xr = np.concatenate([xr, np.tile(ur, extra // m)])
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "n_physical", npx)
        object.__setattr__(self, "x_range", xr)
        object.__setattr__(self, "u_range", ur)
        # the bases, normalised like the weights (identity = the Bryson diagonal)
        q = self._q_dim
        bq = np.eye(q) if self.Q_base is None else np.asarray(self.Q_base, float)
        br = np.eye(m) if self.R_base is None else np.asarray(self.R_base, float)
        if self.Q_base is not None:
            if bq.shape != (n, n):
                raise DimensionError(f"Q_base: expected ({n}, {n}), got {bq.shape}")
            bq = bq[:q, :q] * np.outer(xr, xr)
        if self.R_base is not None:
            if br.shape != (m, m):
                raise DimensionError(f"R_base: expected ({m}, {m}), got {br.shape}")
            br = br * np.outer(ur, ur)
        for name, b in (("Q_base", bq), ("R_base", br)):
            if not (np.allclose(b, b.T) and np.linalg.eigvalsh(b).min() > 0):
                raise InvalidArgumentError(f"{name}: expected symmetric positive definite weights")
        object.__setattr__(self, "_bases", (bq, br))

    # ---- layout
    @property
    def _q_dim(self) -> int:
        return self.n if self.kind == "full" else int(self.n_physical)  # type: ignore[arg-type]

    def _block_size(self, k: int) -> int:
        return k if self.kind == "scales" else k * (k + 1) // 2

    @property
    def size(self) -> int:
        """Number of parameters."""
        return self._block_size(self._q_dim) + self._block_size(self.m)

    # ---- one block: parameters <-> normalised weight
    def _block_weight(self, p: np.ndarray, k: int, base: np.ndarray) -> np.ndarray:
        d = p[:k]
        if self.kind == "scales":
            e = np.exp(d)
            return e[:, None] * base * e[None, :]
        L = np.diag(np.exp(d))
        L[np.tril_indices(k, -1)] = p[k:]
        return L @ L.T

    def _block_params(self, W: np.ndarray, base: np.ndarray) -> np.ndarray:
        k = W.shape[0]
        if self.kind == "scales":
            return 0.5 * np.log(np.diag(W) / np.diag(base))
        L = np.linalg.cholesky(W)
        return np.concatenate([np.log(np.diag(L)), L[np.tril_indices(k, -1)]])

    # ---- public maps
    def weights(self, theta: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, R)`` of a parameter vector (both positive definite).

        Raises
        ------
        DimensionError
            If ``theta`` does not have :attr:`size` entries.
        """
        theta = np.asarray(theta, float).ravel()
        if theta.shape != (self.size,):
            raise DimensionError(f"theta: expected {self.size} parameters, got {theta.shape}")
        kq = self._block_size(self._q_dim)
        xr, ur = np.asarray(self.x_range), np.asarray(self.u_range)
        bq, br = self._bases  # type: ignore[attr-defined]
        Qp = self._block_weight(theta[:kq], self._q_dim, bq) / np.outer(xr, xr)
        R = self._block_weight(theta[kq:], self.m, br) / np.outer(ur, ur)
        Q = _FLOOR * np.eye(self.n)
        Q[: self._q_dim, : self._q_dim] = Qp
        return Q, R

    def params(self, Q: Any, R: Any) -> np.ndarray:
        """The parameters whose weights are closest to ``(Q, R)`` in this parametrisation.

        The blocks of Q outside the parametrisation (the previous-input block unless
        ``kind="full"``) are dropped; for ``"scales"`` the diagonal sets the scales (exact
        when ``(Q, R)`` are scalings of the base).

        Raises
        ------
        DimensionError
            If Q is not (n, n) or R not (m, m).
        InvalidArgumentError
            If the kept blocks are not symmetric positive definite.
        """
        Q = np.asarray(Q, float)
        R = np.asarray(R, float)
        if Q.shape != (self.n, self.n) or R.shape != (self.m, self.m):
            raise DimensionError(
                f"Q, R: expected ({self.n}, {self.n}) and ({self.m}, "
                f"{self.m}), got {Q.shape} and {R.shape}"
            )
        q = self._q_dim
        xr, ur = np.asarray(self.x_range), np.asarray(self.u_range)
        Qn = Q[:q, :q] * np.outer(xr, xr)
        Rn = R * np.outer(ur, ur)
        bq, br = self._bases  # type: ignore[attr-defined]
        try:
            if self.kind == "scales" and (np.any(np.diag(Qn) <= 0) or np.any(np.diag(Rn) <= 0)):
                raise np.linalg.LinAlgError
            return np.concatenate([self._block_params(Qn, bq), self._block_params(Rn, br)])
        except np.linalg.LinAlgError:
            raise InvalidArgumentError(
                "Q, R: expected symmetric positive definite weights on the parametrised blocks"
            ) from None

    def bounds(self, scale_bound: float = 8.0, shape_bound: float = 50.0) -> list[tuple]:
        """Box bounds per parameter: ``|d_i| <= scale_bound`` (a diagonal factor within
        e^±8 of Bryson's: beyond, it is zero or infinite for any practical purpose, and a
        flat objective would otherwise let it drift), ``|l_ij| <= shape_bound``."""
        out: list[tuple] = []
        for k in (self._q_dim, self.m):
            out += [(-scale_bound, scale_bound)] * k
            if self.kind != "scales":
                out += [(-shape_bound, shape_bound)] * (k * (k - 1) // 2)
        return out

    def names(self) -> list[str]:
        """A readable name per parameter (``d_Q[i]``, ``l_Q[i,j]``, ``d_R[i]``, ``l_R[i,j]``)."""
        out: list[str] = []
        for tag, k in (("Q", self._q_dim), ("R", self.m)):
            out += [f"d_{tag}[{i}]" for i in range(k)]
            if self.kind != "scales":
                out += [f"l_{tag}[{i},{j}]" for i, j in zip(*np.tril_indices(k, -1), strict=True)]
        return out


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

    Examples
    --------
    >>> import rempc
    >>> from rempc.controllers import CtTmpc
    >>> Y = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
    >>> model = rempc.LinearModel([[0.9]], [[0.5]], [[1.0], [0.0]], [[0.0], [1.0]], Y, dt=0.1)
    >>> cost = rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0], 0.0, param=0)], 1)
    >>> total, info = closed_loop_cost(CtTmpc(model, cost, N=5), [0.0] * 5 + [0.5] * 20)
    >>> info["u"].shape, bool(total > 0), info["fallbacks"]
    ((25, 1), True, 0)
    """
    model, cost = ctrl.model, ctrl.cost
    ref = np.asarray(reference, float).reshape(len(reference), -1)
    if x0 is None:
        status, xs, _ = ctrl.target_model(ref[0])
        if status != "solved":
            raise InfeasibleError(
                f"x0: no admissible steady target for reference[0] = "
                f"{ref[0]} (status {status!r}); pass x0 explicitly"
            )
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

    Files written before the convergence record existed (no ``converged``, ``history`` …)
    load with those fields at their defaults.

    Attributes
    ----------
    Q, R : list of list of float
        Tuned weights (use ``np.asarray``), or via :meth:`weights`.
    cost, initial_cost : float
        Cumulative economic cost at the tuned and at the initial weights.
    method : str
        The scipy optimiser.
    n_evaluations : int
        Closed loops run.
    elapsed_s : float
        Wall time of the tuning.
    settings : dict
        N, reference (length, seed, duration), W, optimiser options, etc.
    converged : bool or None
        Whether the optimiser stopped on its tolerance (False: it hit the evaluation cap;
        None: not recorded).
    message : str
        The optimiser's stopping message.
    n_iterations : int or None
        Optimiser iterations.
    tolerance : dict
        The stopping rule (``xtol``, ``ftol`` and how each is applied).
    plant : str
        The plant of the tuning closed loops (``"linear model"`` for the controller's own).
    parametrisation : dict
        ``kind``, the Bryson ranges, the parameter names and the tuned parameters ``theta``.
    history : dict
        ``cost``: objective per evaluation, in order; ``best_cost``: best objective after each
        optimiser iteration.
    """

    Q: list
    R: list
    cost: float
    initial_cost: float
    method: str
    n_evaluations: int
    elapsed_s: float
    settings: dict = field(default_factory=dict)
    converged: bool | None = None
    message: str = ""
    n_iterations: int | None = None
    tolerance: dict = field(default_factory=dict)
    plant: str = ""
    parametrisation: dict = field(default_factory=dict)
    history: dict = field(default_factory=dict)

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, R)`` as arrays."""
        return np.asarray(self.Q, float), np.asarray(self.R, float)

    def save(self, path: str | Path) -> None:
        """Write the result as JSON (creating the folder if needed)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(self), indent=1))

    @classmethod
    def load(cls, path: str | Path) -> TuningResult:
        """Read a result written by :meth:`save` (also by earlier versions).

        Raises
        ------
        InvalidArgumentError
            If the file lacks the weights or has keys this class does not know.
        """
        data = json.loads(Path(path).read_text())
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown or not {"Q", "R"} <= set(data):
            raise InvalidArgumentError(
                f"path: {path} is not a recorded tuning (unknown keys {sorted(unknown)}, or no Q/R)"
            )
        return cls(**data)


def _plant_name(plant: Any) -> str:
    if plant is None:
        return "linear model"
    return str(getattr(plant, "name", type(plant).__name__))


def tune_tracking_weights(
    model: Any,
    cost: Any,
    reference: Any,
    *,
    N: int = 10,
    QV: Any = None,
    RV: Any = None,
    feedback: Any = "optimal",
    x0: Any = None,
    Q0: Any = None,
    R0: Any = None,
    x_range: Any = None,
    u_range: Any = None,
    parametrisation: Any = "physical",
    method: str = "Powell",
    xtol: float = 1e-3,
    ftol: float = 1e-4,
    max_evaluations: int = 4000,
    initial_step: float = 0.5,
    plant: Callable[[Any, Any], float] | None = None,
    callback: Callable[[dict], None] | None = None,
    path: str | Path | None = None,
    record: dict | None = None,
    backend: str = "auto",
    **ctrl_kwargs: Any,
) -> TuningResult:
    """Tune CT-TMPC's Q, R on a closed-loop simulation (docs/method.md §4).

    The optimiser stops on its tolerance; ``max_evaluations`` is only a safety bound, and
    whether it was reached is :attr:`TuningResult.converged`.

    Parameters
    ----------
    model : rempc.LinearModel
        The controller's model (also the plant unless ``plant`` is given).
    cost : rempc.ResidualCost
        The economic cost that is accumulated (and that gives the target).
    reference : array_like, shape (K,) or (K, n_params)
        Economic parameter per step (the paper: a 150 s random power reference).
    N, QV, RV, feedback, backend, **ctrl_kwargs
        Passed to :class:`rempc.controllers.CtTmpc`.
    x0 : array_like, optional
        Initial state of the linear-model closed loop (default: the target of
        ``reference[0]``); unused with ``plant``.
    Q0, R0 : array_like, optional
        Initial weights (default: the Bryson diagonal of ``x_range``, ``u_range``).
    x_range, u_range : array_like, optional
        Bryson ranges of the physical states and of the inputs (default ones), the
        normalisation of the parameters (:class:`CholeskyWeights`).
    parametrisation : {"physical", "full", "scales"} or sequence of them
        A sequence is a staged search: each stage starts from the best weights of the one
        before (for example ``("scales", "physical")``: the diagonal weights first, then the
        cross terms). The record's ``history["stages"]`` reports each stage.
    method : {"Nelder-Mead", "Powell"}
    xtol : float
        Parameter tolerance. Powell: each line search is a bounded Brent search over the
        whole segment of its line inside :meth:`CholeskyWeights.bounds`, to a step of
        ``xtol``. Nelder–Mead: its simplex must shrink to ``xtol`` in every parameter.
    ftol : float
        Relative objective tolerance, the stopping rule. Powell stops after a sweep of line
        searches (one per direction) that lowers the objective by less than
        ``ftol · (|J_before| + |J_after|) / 2``. Nelder–Mead stops when its vertices are
        within ``ftol · |J_0|`` of each other (``J_0`` the initial cost) *and* within ``xtol``.
        Nelder–Mead rarely meets its ``xtol`` on this problem: weights the cost is
        insensitive to leave the simplex wide in those directions.
    max_evaluations : int
        Safety bound on the closed loops run.
    initial_step : float
        Size of the initial Nelder–Mead simplex (per parameter, in the normalised
        coordinates; 0.5 is a factor e ≈ 2.7 on a weight). Powell starts from the unit
        directions. Parameters are bounded by :meth:`CholeskyWeights.bounds`.
    plant : callable, optional
        ``plant(ctrl, reference) -> float``: the cumulative economic cost of a closed loop of
        ``ctrl`` on another plant (its ``name`` attribute is recorded). Default: the
        controller's own linear model (:func:`closed_loop_cost`).
    callback : callable, optional
        Called after every optimiser iteration with a dict ``iteration``, ``evaluations``,
        ``best_cost``, ``initial_cost``, ``elapsed_s``.
    path : str or Path, optional
        Save the result there (JSON, :meth:`TuningResult.save`).
    record : dict, optional
        Extra entries for :attr:`TuningResult.settings` (the reference's seed and duration,
        W, …).

    Returns
    -------
    TuningResult
        ``cost <= initial_cost`` always (the best closed loop evaluated is kept).

    Raises
    ------
    InvalidArgumentError
        For an unknown ``method`` or ``parametrisation``, or tolerances that are not positive.

    Examples
    --------
    >>> import rempc
    >>> Y = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
    >>> model = rempc.LinearModel([[0.9]], [[0.5]], [[1.0], [0.0]], [[0.0], [1.0]], Y, dt=0.1)
    >>> cost = rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0], 0.0, param=0)], 1)
    >>> res = tune_tracking_weights(model, cost, [0.0] * 5 + [0.5] * 15, N=4,
    ...                             parametrisation="scales", xtol=0.05, ftol=1e-3)
    >>> res.converged, res.cost <= res.initial_cost, len(res.history["cost"]) == res.n_evaluations
    (True, True, True)
    """
    from scipy.optimize import minimize

    from rempc.controllers import CtTmpc

    if method not in ("Nelder-Mead", "Powell"):
        raise InvalidArgumentError(f"method: expected 'Nelder-Mead' or 'Powell', got {method!r}")
    for name, v in (("xtol", xtol), ("ftol", ftol), ("initial_step", initial_step)):
        if not (math.isfinite(v) and v > 0):
            raise InvalidArgumentError(f"{name}: expected a finite positive number, got {v!r}")
    if int(max_evaluations) < 2:
        raise InvalidArgumentError(f"max_evaluations: expected >= 2, got {max_evaluations}")
    kinds = [parametrisation] if isinstance(parametrisation, str) else list(parametrisation)
    if not kinds or any(k not in PARAMETRISATIONS for k in kinds):
        raise InvalidArgumentError(
            f"parametrisation: expected one of {PARAMETRISATIONS} or a "
            f"sequence of them, got {parametrisation!r}"
        )
    n, m = model.n, model.m
    bryson = CholeskyWeights(n, m, model.n_physical, x_range, u_range, "physical")
    Qb, Rb = bryson.weights(np.zeros(bryson.size))
    Q_start = Qb if Q0 is None else np.asarray(Q0, float)
    R_start = Rb if R0 is None else np.asarray(R0, float)
    ctrl = CtTmpc(
        model,
        cost,
        N=N,
        QV=QV,
        RV=RV,
        feedback=feedback,
        backend=backend,
        Q=Q_start,
        R=R_start,
        **ctrl_kwargs,
    )
    hist: list[float] = []
    best_hist: list[float] = []
    stages: list[dict[str, Any]] = []
    best: dict[str, Any] = {"cost": np.inf, "Q": Q_start, "R": R_start}
    t0 = time.perf_counter()

    def evaluate(Q: np.ndarray, R: np.ndarray) -> float:
        ctrl.set_tracking_weights(Q, R)
        if plant is None:
            total, _ = closed_loop_cost(ctrl, reference, x0)
        else:
            total = float(plant(ctrl, reference))
        total = total if math.isfinite(total) else _PENALTY
        hist.append(total)
        if total < best["cost"]:
            best.update(cost=total, Q=Q, R=R)
        return total

    initial = evaluate(Q_start, R_start)
    tol_rec: dict[str, Any] = {}
    cw = bryson
    theta_start = theta_best = np.zeros(0)
    for si, kind in enumerate(kinds):
        Qs, Rs = best["Q"], best["R"]
        cw = CholeskyWeights(
            n,
            m,
            model.n_physical,
            x_range,
            u_range,
            kind,
            Q_base=Qs if kind == "scales" else None,
            R_base=Rs if kind == "scales" else None,
        )
        bounds = cw.bounds()
        lo, hi = np.array(bounds).T
        theta0 = np.clip(cw.params(Qs, Rs), lo, hi)
        n_eval0, n_iter0, stage_initial = len(hist), len(best_hist), best["cost"]
        stage_best: dict[str, Any] = {"cost": np.inf, "theta": theta0}

        def objective(
            theta: np.ndarray, cw: CholeskyWeights = cw, sb: dict[str, Any] = stage_best
        ) -> float:
            total = evaluate(*cw.weights(theta))
            if total < sb["cost"]:
                sb.update(cost=total, theta=np.array(theta))
            return total

        def on_iteration(_xk: np.ndarray, stage: int = si) -> None:
            best_hist.append(float(best["cost"]))
            if callback is not None:
                callback(
                    {
                        "stage": stage,
                        "kind": kinds[stage],
                        "iteration": len(best_hist),
                        "evaluations": len(hist),
                        "best_cost": float(best["cost"]),
                        "initial_cost": hist[0],
                        "elapsed_s": time.perf_counter() - t0,
                    }
                )

        budget = int(max_evaluations) - len(hist)
        if method == "Nelder-Mead":
            fatol = ftol * max(abs(stage_initial), 1e-12)
            simplex = np.vstack([theta0, np.clip(theta0 + initial_step * np.eye(cw.size), lo, hi)])
            opts: dict[str, Any] = {
                "xatol": xtol,
                "fatol": fatol,
                "maxfev": max(budget, 1),
                "maxiter": max(budget, 1),
                "initial_simplex": simplex,
                "adaptive": True,
            }
            tol_rec = {
                "xtol": xtol,
                "ftol": ftol,
                "rule": "every simplex vertex within xtol of the best in every "
                "parameter and within ftol * |cost at the stage's start| in "
                "objective",
            }
        else:
            # with box bounds each line search is a bounded Brent search over the whole
            # feasible segment of its line, to an absolute step of xtol (scipy passes
            # xatol = tol / 100 with tol = 100 * xtol); unit directions make that step a
            # parameter tolerance
            opts = {"xtol": xtol, "ftol": ftol, "maxfev": max(budget, 1), "direc": np.eye(cw.size)}
            tol_rec = {
                "xtol": xtol,
                "ftol": ftol,
                "rule": "a sweep of bounded line searches (each over the whole "
                "feasible segment, to a parameter step of xtol) lowering the "
                "objective by less than ftol * (|J_before| + |J_after|) / 2",
            }
        if budget > 0:
            out = minimize(
                objective, theta0, method=method, options=opts, callback=on_iteration, bounds=bounds
            )
            ok, msg, nit = bool(out.success), str(out.message), int(out.nit)
        else:
            ok, msg, nit = False, "Maximum number of function evaluations has been exceeded.", 0
        stages.append(
            {
                "kind": kind,
                "parameters": cw.size,
                "converged": ok,
                "message": msg,
                "iterations": nit,
                "evaluations": len(hist) - n_eval0,
                "iteration_reports": len(best_hist) - n_iter0,
                "initial_cost": float(stage_initial),
                "cost": float(best["cost"]),
            }
        )
        theta_start, theta_best = theta0, stage_best["theta"]
    elapsed = time.perf_counter() - t0
    Q, R = best["Q"], best["R"]
    settings = {
        "N": int(N),
        "reference_length": len(reference),
        "max_evaluations": int(max_evaluations),
        "initial_step": initial_step,
        "backend": ctrl.backend,
    }
    settings.update(record or {})
    result = TuningResult(
        Q=np.asarray(Q).tolist(),
        R=np.asarray(R).tolist(),
        cost=float(best["cost"]),
        initial_cost=float(initial),
        method=method,
        n_evaluations=len(hist),
        elapsed_s=elapsed,
        settings=settings,
        converged=all(st["converged"] for st in stages),
        message="; ".join(f"{st['kind']}: {st['message']}" for st in stages),
        n_iterations=sum(st["iterations"] for st in stages),
        tolerance=tol_rec,
        plant=_plant_name(plant),
        parametrisation={
            "kind": kinds[-1],
            "stages": kinds,
            "x_range": np.asarray(cw.x_range).tolist(),
            "u_range": np.asarray(cw.u_range).tolist(),
            "names": cw.names(),
            "theta0": theta_start.tolist(),
            "theta": theta_best.tolist(),
        },
        history={"cost": hist, "best_cost": best_hist, "stages": stages},
    )
    if path is not None:
        result.save(path)
    return result
