"""Closed-loop simulation: the full genset plant under a reduced-model controller (paper §V).

The plant is :class:`rempc.engine.Genset` (5 states, integrated over each 100 ms zero-order-hold
interval); the controller sees the reduced state ``[ω_e, ω_t, x_vgt]`` measured with small
Gaussian noise, augmented with the previous input when its model carries the VGT slew
(docs/method.md §6). Every step logs the plant state, the input, the request, the controller's
status and fallback, its solve time and the one-step prediction error ``w_k`` of the reduced
linear model (docs/method.md §7, measurement noise included).

The economic cost is accumulated on the *plant*: ``l_k = (P_k/1000 − P_ref,k)² + (Ψ ṁ_f,k)²``
with the plant's brake power in W and fuel flow in kg/s (paper eq. 23).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rempc.engine import RPM
from rempc.errors import DomainError, InvalidArgumentError
from rempc.experiments.reference import request_changes

__all__ = ["ClosedLoopResult", "simulate_closed_loop", "DEFAULT_NOISE_STD", "plant_violations"]


#: Standard deviation of the measurement noise on the reduced state ``[ω_e, ω_t, x_vgt]``
#: (rad/s, rad/s, %): 0.5 rpm, 150 rpm and 0.005 % — small against the model error, as in the
#: paper ("a small normally distributed disturbance is added to the simulated states").
DEFAULT_NOISE_STD = np.array([0.5 * RPM, 150.0 * RPM, 0.005])

#: Constraint names checked on the plant, in the column order of ``ClosedLoopResult.margins``.
CONSTRAINT_NAMES = ("omega_e_min", "omega_e_max", "omega_t_min", "omega_t_max", "t_delta_min",
                    "t_delta_max", "tau_load_min", "tau_load_max", "u_vgt_min", "u_vgt_max",
                    "du_vgt", "lambda_min")


@dataclass
class ClosedLoopResult:
    """Log and summary of one closed-loop run.

    Attributes
    ----------
    name : str
        Label of the run (the controller's name).
    dt : float
        Control step, s.
    t : ndarray, shape (K,)
        Time of each control step, s.
    p_ref : ndarray, shape (K,)
        Requested power, kW.
    x : ndarray, shape (K + 1, 5)
        Plant states (absolute units) at each step and after the last.
    y_meas : ndarray, shape (K, 3)
        Measured reduced states ``[ω_e, ω_t, x_vgt]`` (noise included).
    u : ndarray, shape (K, 3)
        Applied inputs ``[t_δ, τ_load, u_vgt]``.
    power_kw, lam, mdot_f : ndarray, shape (K,)
        Plant brake power (kW), air-fuel ratio λ and fuel flow (kg/s) over each step, evaluated at
        the state at the start of the step with the applied input.
    stage_cost : ndarray, shape (K,)
        The economic stage cost ``l_k`` on the plant.
    status, fallback : list of str
        The controller's status and fallback at each step.
    w_in_W : ndarray of bool, shape (K,)
        Whether the controller found its recovered disturbance inside W (True at the first
        step, which has none).
    hard_infeasible : ndarray of bool, shape (K,)
        Whether the controller's hard problem was infeasible at the step (then, and only then,
        it solved the soft problem).
    solve_time_s : ndarray, shape (K,)
        The controller's solve time per step.
    w : ndarray, shape (K − 1, 3)
        One-step prediction errors of the reduced linear model in the reduced coordinates:
        ``y_{k+1} − (x_op + A (y_k − x_op) + B (u_k − u_op))``; for a run from measurements
        through an observer, the controller's residual ``x̂_{k+1} − (A x̂_k + B u_k +
        B_d d̂_k)`` on the physical states (docs/method.md §9).
    margins : ndarray, shape (K, 12)
        Constraint margins on the plant (negative = violated), in the units of each constraint
        normalised by the width of its range (``CONSTRAINT_NAMES``).
    failed_at : int or None
        First step at which the run could not continue (plant left its physical domain), if any.
    """

    name: str
    dt: float
    t: np.ndarray
    p_ref: np.ndarray
    x: np.ndarray
    y_meas: np.ndarray
    u: np.ndarray
    power_kw: np.ndarray
    lam: np.ndarray
    mdot_f: np.ndarray
    stage_cost: np.ndarray
    status: list[str]
    fallback: list[str]
    solve_time_s: np.ndarray
    w: np.ndarray
    margins: np.ndarray
    w_in_W: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    hard_infeasible: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    failed_at: int | None = None
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def cumulative_cost(self) -> float:
        """Σ_k l_k over the run (the paper's comparison metric)."""
        return float(np.sum(self.stage_cost))

    @property
    def violation_steps(self) -> np.ndarray:
        """Indices of the steps at which some plant constraint was violated (tolerance 1e-6)."""
        return np.flatnonzero((self.margins < -1e-6).any(axis=1))

    @property
    def n_violations(self) -> int:
        """Number of steps with a constraint violation."""
        return int(self.violation_steps.size)

    @property
    def worst_violation(self) -> tuple[str | None, float]:
        """The most violated constraint and by how much (fraction of its range; 0 if none)."""
        if self.margins.size == 0:
            return None, 0.0
        j = int(np.argmin(self.margins.min(axis=0)))
        v = float(-self.margins[:, j].min())
        return (CONSTRAINT_NAMES[j], v) if v > 1e-6 else (None, 0.0)

    @property
    def first_violation_time_s(self) -> float | None:
        """Time of the first constraint violation, or None."""
        steps = self.violation_steps
        return None if steps.size == 0 else float(self.t[steps[0]])

    @property
    def failure_time_s(self) -> float | None:
        """When the controller first lost feasibility: the first step after the start whose
        hard problem was infeasible (from there on a controller without the soft problem would
        have stopped), or the step at which the plant left its domain; None if neither
        happened. The first step is left out: it starts from a measured state, and a plant
        state on a bound is measured outside it half of the time (:attr:`infeasible_at_start`).
        """
        steps = np.flatnonzero(self.hard_infeasible[1:]) + 1
        k = int(steps[0]) if steps.size else None
        if self.failed_at is not None and (k is None or self.failed_at < k):
            k = self.failed_at
        return None if k is None else float(self.t[k])

    @property
    def infeasible_at_start(self) -> bool:
        """Whether the hard problem of the first step was infeasible."""
        return bool(self.hard_infeasible.size and self.hard_infeasible[0])

    def steady_state_error_kw(self, settle_s: float = 4.0) -> float:
        """Mean absolute power error over the last ``5 − settle_s`` s before each request change
        (and before the end), i.e. after the transient of each 5 s level has settled: the
        paper's "final tracking error" (Fig. 2)."""
        return self.steady_state_error_of(self.t, self.p_ref, self.power_kw, self.dt,
                                          settle_s)

    @staticmethod
    def steady_state_error_of(t: np.ndarray, p_ref: np.ndarray, power_kw: np.ndarray,
                              dt: float, settle_s: float = 4.0) -> float:
        """:meth:`steady_state_error_kw` of any power trace (kW) against its request."""
        k_settle = round(settle_s / dt)
        p_ref, power_kw = np.asarray(p_ref), np.asarray(power_kw)
        changes = [*request_changes(p_ref), len(p_ref)]
        errs = []
        start = 0
        for end in changes:
            if end - start > k_settle:
                seg = slice(start + k_settle, end)
                errs.append(np.abs(power_kw[seg] - p_ref[seg]))
            start = end
        return float(np.mean(np.concatenate(errs))) if errs else float("nan")

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: cumulative cost, violations, steady-state error, failure time."""
        name, worst = self.worst_violation
        st = np.asarray(self.solve_time_s) * 1e3
        return {
            "name": self.name,
            "steps": len(self.t),
            "cumulative_cost": self.cumulative_cost,
            "violations": {"count": self.n_violations, "worst": worst, "worst_constraint": name,
                           "first_time_s": self.first_violation_time_s},
            "steady_state_error_kw": self.steady_state_error_kw(),
            "failure_time_s": self.failure_time_s,
            "infeasible_at_start": self.infeasible_at_start,
            "fallback_steps": int(sum(f != "none" for f in self.fallback)),
            "soft_steps": int(sum(f == "soft" for f in self.fallback)),
            "candidate_steps": int(sum(f == "candidate" for f in self.fallback)),
            "w_outside_steps": int(np.sum(~self.w_in_W)),
            "hard_infeasible_steps": int(np.sum(self.hard_infeasible)),
            "solve_time_ms": {"median": float(np.median(st)) if st.size else float("nan"),
                              "p99": float(np.percentile(st, 99)) if st.size else float("nan")},
        }


def plant_violations(genset: Any, x: np.ndarray, u: np.ndarray, u_prev: np.ndarray | None,
                     lam: float) -> np.ndarray:
    """Normalised margins of every constraint of Table I and λ ≥ 1.4 on the plant.

    Parameters
    ----------
    genset : rempc.engine.Genset
        The plant (its ``limits`` give the bounds).
    x : ndarray, shape (5,)
        Plant state.
    u : ndarray, shape (3,)
        Applied input.
    u_prev : ndarray, shape (3,) or None
        Input applied at the previous step (for the VGT slew), None at the first step.
    lam : float
        The plant's air-fuel ratio over the step.

    Returns
    -------
    ndarray, shape (12,)
        Margins (≥ 0 satisfied), each divided by the width of its range; order
        ``CONSTRAINT_NAMES``.
    """
    lim = genset.limits
    pairs = [(x[0], lim.omega_e), (x[3], lim.omega_t), (u[0], lim.t_delta),
             (u[1], lim.tau_load), (u[2], lim.u_vgt)]
    out = []
    for v, (lo, hi) in pairs:
        w = hi - lo
        out += [(v - lo) / w, (hi - v) / w]
    du = 0.0 if u_prev is None else abs(u[2] - u_prev[2])
    out.append((lim.du_vgt - du) / (2.0 * lim.du_vgt))
    out.append((lam - lim.lambda_min) / lim.lambda_min)
    return np.asarray(out)


def simulate_closed_loop(
    controller: Any,
    genset: Any,
    reduced: Any,
    p_ref: Any,
    *,
    psi: float,
    x0: Any = None,
    u_prev0: Any = None,
    noise_std: Any = None,
    seed: int | None = 0,
    name: str | None = None,
    progress: bool = False,
    measured: bool | None = None,
) -> ClosedLoopResult:
    """Run ``controller`` against the full genset over the request ``p_ref``.

    Parameters
    ----------
    controller : rempc.controllers.HorizonController
        Any of the six controllers; its model is the reduced genset model (optionally
        slew-augmented), in absolute coordinates through its offsets.
    genset : rempc.engine.Genset
        The plant.
    reduced : rempc.engine.ReducedModel
        The reduction the controller's model came from: gives the linear predictor for ``w``.
    p_ref : array_like, shape (K,)
        Requested power per step, kW.
    psi : float
        Fuel weight Ψ of the economic cost (the same as the controller's).
    x0 : array_like, shape (5,), optional
        Initial plant state; default the plant's fuel-optimal steady state for ``p_ref[0]``
        (where a running plant would be; the same for every controller).
    u_prev0 : array_like, shape (3,), optional
        Input applied before the first step (the slew constraint's ``u_prev``); default the
        steady-state input when ``x0`` is defaulted, else the reduced model's operating input.
    noise_std : array_like, shape (3,), optional
        Measurement-noise standard deviations of ``[ω_e, ω_t, x_vgt]``
        (default :data:`DEFAULT_NOISE_STD`; zeros for none).
    seed : int or None
        Seed of the measurement noise.
    name : str, optional
        Label stored in the result (default the controller's class name).
    progress : bool
        Show a tqdm progress bar.
    measured : bool, optional
        Step from the measurements through the controller's observer
        (``step_measured``; default: when the controller has one). The observer starts at
        the first measurement with the input applied before, and ``w`` is then the
        controller's residual ``x̂⁺ − (A x̂ + B u + B_d d̂)`` on the physical states
        (docs/method.md §9) instead of the measured one-step error; ``info`` then holds
        the observer's ``"estimation_error"`` ``x − x̂`` (K, 3) on the reduced state and its
        estimates ``"x_hat"`` (K, n; absolute) and ``"d_hat"`` (K, n_d).

    Returns
    -------
    ClosedLoopResult
        The log; never raises for a controller outcome. A plant state outside its physical
        domain ends the run early (``failed_at``).

    Raises
    ------
    InvalidArgumentError
        If ``p_ref`` is empty or not finite, or ``psi`` is negative.
    """
    p_ref = np.asarray(p_ref, dtype=float).ravel()
    if p_ref.size == 0 or not np.all(np.isfinite(p_ref)):
        raise InvalidArgumentError("p_ref: expected a non-empty finite 1-D array of kW")
    if not (math.isfinite(psi) and psi >= 0):
        raise InvalidArgumentError(f"psi: expected a finite non-negative weight, got {psi}")
    dt = float(reduced.dt)
    noise = DEFAULT_NOISE_STD if noise_std is None else np.asarray(noise_std, float).ravel()
    if noise.shape != (3,) or np.any(noise < 0):
        raise InvalidArgumentError("noise_std: expected three non-negative standard deviations")
    rng = np.random.default_rng(seed)
    model = controller.model
    augmented = model.n == model.n_physical + model.m
    if x0 is None:
        # a running plant: the fuel-optimal steady state of the first request, whatever the
        # controller (the same start for every comparison)
        ss = genset.steady_state(float(p_ref[0]))
        x = np.asarray(ss.x, float).copy()
        u_prev = np.asarray(ss.u, float).copy()
    else:
        x = np.asarray(x0, float).copy()
        u_prev = None if u_prev0 is None else np.asarray(u_prev0, float).copy()
    if measured is None:
        measured = getattr(controller, "observer", None) is not None
    controller.reset()
    K = p_ref.size
    w_res = np.full((K, model.n_physical), np.nan)
    eps = np.full((K, model.n_physical), np.nan)
    est: list[tuple[np.ndarray, np.ndarray]] = []
    xs = np.empty((K + 1, 5))
    xs[0] = x
    Y = np.empty((K, 3))
    U = np.empty((K, 3))
    power = np.empty(K)
    lam = np.empty(K)
    mf = np.empty(K)
    margins = np.empty((K, len(CONSTRAINT_NAMES)))
    status: list[str] = []
    fallback: list[str] = []
    solve = np.empty(K)
    w_ok = np.ones(K, bool)
    hard_inf = np.zeros(K, bool)
    failed_at = None
    iterator: Any = range(K)
    if progress:
        from tqdm.auto import tqdm

        iterator = tqdm(iterator, desc=name or type(controller).__name__, leave=False)
    k_done = 0
    for k in iterator:
        y = reduced.project(x) + rng.normal(0.0, 1.0, 3) * noise
        Y[k] = y
        up = u_prev if u_prev is not None else np.asarray(reduced.u_op, float)
        x_hat = model.augment_state(y, up) if augmented else y
        if measured:
            if k == 0:
                controller.set_estimate(x_hat)
            res = controller.step_measured(y, [p_ref[k]])
            if res.w is not None:
                w_res[k] = np.asarray(res.w)[:model.n_physical]
            eps[k] = reduced.project(x) - np.asarray(res.x_hat)[:model.n_physical]
            est.append((np.asarray(res.x_hat), np.asarray(res.d_hat)))
        else:
            res = controller.step(x_hat, [p_ref[k]])
        u = np.asarray(res.u, float)
        U[k] = u
        status.append(str(res.status))
        fallback.append(str(res.fallback))
        solve[k] = float(res.solve_time_s)
        w_ok[k] = res.w_in_W is not False
        hard_inf[k] = bool(getattr(res, "hard_infeasible", False))
        out = genset.outputs(x, u)
        power[k] = out.power / 1e3
        lam[k] = out.lam
        mf[k] = out.mdot_f
        margins[k] = plant_violations(genset, x, u, u_prev, out.lam)
        k_done = k + 1
        try:
            x = genset.step(x, u, dt)
        except DomainError:
            failed_at = k
            break
        xs[k + 1] = x
        u_prev = u
    K = k_done
    cost = (power[:K] - p_ref[:K]) ** 2 + (psi * mf[:K]) ** 2
    # one-step prediction errors of the reduced linear model, measured coordinates
    A, B = np.asarray(reduced.A), np.asarray(reduced.B)
    xo, uo = np.asarray(reduced.x_op), np.asarray(reduced.u_op)
    w = Y[1:K] - (xo + (Y[:K - 1] - xo) @ A.T + (U[:K - 1] - uo) @ B.T)
    if measured:
        w = w_res[1:K]
    return ClosedLoopResult(
        name=name or type(controller).__name__, dt=dt, t=np.arange(K) * dt, p_ref=p_ref[:K],
        x=xs[:K + 1] if failed_at is None else xs[:K], y_meas=Y[:K], u=U[:K], power_kw=power[:K],
        lam=lam[:K], mdot_f=mf[:K], stage_cost=cost, status=status, fallback=fallback,
        solve_time_s=solve[:K], w=w, margins=margins[:K], w_in_W=w_ok[:K],
        hard_infeasible=hard_inf[:K], failed_at=failed_at,
        info={"estimation_error": eps[:K], "x_hat": np.array([e[0] for e in est]),
              "d_hat": np.array([e[1] for e in est])} if measured else {})
