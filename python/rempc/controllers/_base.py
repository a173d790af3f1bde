"""The common horizon controller: design once, then target → solve → certify → fallback per step.

Per step ``k`` (``step(x_hat, p)``):

1. recover ``w_{k−1} = x̂_k − A x̂_{k−1} − B u_{k−1}`` and test ``w ∈ W``;
2. the economic target ``(x*_s, u*_s)`` for ``p`` (cached per ``p``);
3. solve the hard problem, whether or not ``w ∈ W`` (``w ∉ W`` alone is no reason to leave
   it: docs/method.md §5); its plan is applied only if it passes the certificate (dynamics,
   tightened outputs, terminal condition, see :func:`rempc.controllers.plan_report`);
4. only if the hard problem is *infeasible* is the soft-constrained problem solved (exact L1
   penalty ``soft_penalty`` on every output-constraint violation; ``fallback="soft"``);
5. otherwise (a hard solve that failed numerically, or a soft solve that failed) the candidate
   of Theorem 1, ``û_j = u⁰_{j+1} + M_j w`` (last input repeated), is applied
   (``fallback="candidate"``); with no previous plan (first step after ``reset``) the
   previous input is held (``fallback="hold"``): the ``u_prev`` block of a slew-augmented
   state, else the operating-point input.

Every result says both things apart: ``w_in_W`` (the measured disturbance was inside W) and
``hard_infeasible`` (the hard problem had no solution at this step).

The soft problem relaxes every output row, inputs included, so its plan may exceed a bound
when no admissible plan exists; ``max_violation`` of the result says by how much.

Nothing in ``step`` raises for a solver outcome; bad input (shape, non-finite) raises
:class:`rempc.DimensionError`.

With the native backend the whole step (1–5, the certificate included) is one call into the
Rust core (``rempc._core.HorizonStep``: W's factorisation and the target table kept there);
the numpy certificate of :meth:`HorizonController.certify` stays as an independent check,
run beside it when ``check_plans`` is set (the tests do). The CasADi backend, and a solver
object replaced from outside, take the same steps in Python.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from rempc import _core, _validate
from rempc.controllers._design import (
    Feedback,
    check_offset_weights,
    design_feedback,
    tightened_offsets,
)
from rempc.controllers._docs import class_doc, constructor_for
from rempc.controllers._observed import _ObserverLink
from rempc.controllers._result import StepDiagnostics, StepResult, status_usable
from rempc.errors import ConcurrentStepError, DimensionError, InvalidArgumentError

if TYPE_CHECKING:
    from rempc._core import MpcSolution, StepOutcome

__all__ = ["HorizonController"]

#: Relative tolerance of the plan certificate (dynamics, outputs, terminal); the native
#: step's is the core's ``PLAN_TOL``, the same value.
PLAN_TOL = 1e-6

#: The last solve's numbers a step reports in ``StepResult.extra``.
_EXTRA = ("qp_iterations", "soft_slack", "max_violation", "clarabel_qps")


def _native_available() -> bool:
    return hasattr(_core, "MpcSolver") and hasattr(_core, "SteadyTargetSolver")


def _weights(name: str, V: Any, k: int, default: float) -> np.ndarray:
    """A weight matrix (?, k) from a matrix, a vector (its diagonal) or a scalar (times I);
    None: ``default`` times I."""
    if V is None:
        return default * np.eye(k)
    V_ = _validate.real_array(name, V)
    if V_.ndim == 0:
        return _validate.real(name, float(V_)) * np.eye(k)
    if V_.ndim == 1:
        return np.diag(_validate.vector(name, V_, k))
    return _validate.matrix(name, V_, (None, k))


#: The native SQP's QP methods (see ``qp_method`` in the controllers' docs): the core's list.
QP_METHODS: tuple[str, ...] = tuple(_core.QP_METHODS)


class HorizonController:
    """Base class of the six controllers (see the subclasses for the formulations).

    Every subclass gets this constructor as its own ``__init__`` (so that ``help`` shows it and
    an unknown keyword names the class the user called), and its docstring gains the
    Parameters, Raises and Examples sections of :func:`_constructor_doc`, with that class's
    defaults (docs/method.md §4).

    Notes
    -----
    **Threads.** The native solve releases the GIL, so controllers stepped in different
    threads run in parallel, each bitwise identical to running alone (tested). One
    controller carries the previous state, input and plan between steps, so a step is not
    re-entrant: a ``step`` called while another ``step`` of the *same* controller is
    running in another thread raises :class:`rempc.ConcurrentStepError` at once instead of
    interleaving the two (which would look like disturbances outside W). Use one
    controller per thread.

    **Pickling.** A controller pickles (for a process pool or a Dask worker) through its
    constructor arguments, the tracking weights and the failure seam included; the
    unpickled copy is a fresh controller as after :meth:`reset`: the previous state, plan
    and the solver's warm start are not carried over, so its next step equals the first
    step of the original after ``reset()`` (tested).
    """

    _stage_cost = "economic_shifted"
    _terminal = "steady"
    _tighten = True
    _offset_cost = True
    qv_default = 1.0

    def __init__(
        self,
        model: Any,
        cost: Any,
        N: int = 10,
        QV: Any = None,
        RV: Any = None,
        *,
        feedback: Any = "optimal",
        N_np: int | None = None,
        eps: float = 1e-6,
        lipschitz: float | None = None,
        backend: str = "auto",
        soft_penalty: float = 1e4,
        tol: float = 1e-8,
        max_iter: int = 50,
        time_limit_s: float | None = None,
        Q: Any = None,
        R: Any = None,
        qp_method: str = "active_set",
        observer: Any = None,
        multistart: int = 0,
    ) -> None:
        """Design the controller offline (feedback, tightened sets, solvers); the parameters
        are documented on the class."""
        from rempc.cost import CallableCost, ResidualCost
        from rempc.model import LinearModel

        if not isinstance(model, LinearModel):
            raise InvalidArgumentError(
                f"model: expected a rempc.LinearModel, got {type(model).__name__}"
            )
        if not isinstance(cost, (ResidualCost, CallableCost)):
            raise InvalidArgumentError(
                f"cost: expected a rempc.ResidualCost or CallableCost, got {type(cost).__name__}"
            )
        if cost.dim != model.n_physical + model.m:
            raise DimensionError(
                f"cost: expected dimension n_physical + m = "
                f"{model.n_physical + model.m}, got {cost.dim}"
            )
        self._init_args = (model, cost, N, QV, RV)
        self._init_kwargs = dict(
            feedback=feedback,
            N_np=N_np,
            eps=eps,
            lipschitz=lipschitz,
            backend=backend,
            soft_penalty=soft_penalty,
            tol=tol,
            max_iter=max_iter,
            time_limit_s=time_limit_s,
            Q=Q,
            R=R,
            qp_method=qp_method,
            observer=observer,
            multistart=multistart,
        )
        self._stepping = threading.Lock()
        N = _validate.integer("N", N, minimum=2)
        N_np = _validate.optional(_validate.integer, "N_np", N_np, minimum=1)
        eps = _validate.real("eps", eps, minimum=0.0)
        lipschitz = _validate.optional(_validate.real, "lipschitz", lipschitz, minimum=0.0)
        backend = _validate.choice("backend", backend, ("auto", "native", "casadi"))
        soft_penalty = _validate.real(
            "soft_penalty", soft_penalty, minimum=0.0, strict_minimum=True
        )
        tol = _validate.real("tol", tol, minimum=0.0, strict_minimum=True)
        max_iter = _validate.integer("max_iter", max_iter, minimum=1, maximum=10**6)
        time_limit_s = _validate.optional(
            _validate.real, "time_limit_s", time_limit_s, minimum=0.0, strict_minimum=True
        )
        qp_method = _validate.choice("qp_method", qp_method, QP_METHODS)
        multistart = _validate.integer("multistart", multistart, minimum=0, maximum=1000)
        if multistart and observer is not None:
            raise InvalidArgumentError("multistart: not available with an observer")
        self.model, self.cost, self.N = model, cost, N
        n, m = model.n, model.m
        S, s0 = model.cost_selection()
        self._cost_model = cost.compose_affine(S, s0)  # cost of model-coordinate z
        self.n_params = cost.n_params
        if backend == "auto":
            backend = (
                "native" if (_native_available() and isinstance(cost, ResidualCost)) else "casadi"
            )
        if backend == "native" and not isinstance(cost, ResidualCost):
            raise InvalidArgumentError("backend='native' needs a ResidualCost; use 'casadi'")
        self.backend = backend
        # ---- offline design: feedback, tightened offsets
        self.feedback: Feedback | None = design_feedback(model, feedback, self.N, N_np)
        self.eps = float(eps)
        self.normals, self.offsets, self.steady_offsets = tightened_offsets(
            model, self.feedback, self.N, self.eps, tighten=self._tighten
        )
        # ---- weights
        self.QV = _weights("QV", QV, n, self.qv_default) if self._offset_cost else None
        self.RV = _weights("RV", RV, m, self.qv_default) if self._offset_cost else None
        self.Q = self.R = None
        if self._stage_cost == "tracking":
            self.Q = _weights("Q", Q, n, 1.0)
            self.R = _weights("R", R, m, 1.0)
            if self.Q.shape != (n, n) or self.R.shape != (m, m):
                raise DimensionError(f"Q, R: expected ({n}, {n}) and ({m}, {m})")
        self.gamma0 = (
            check_offset_weights(self.QV, self.RV, self.feedback, lipschitz, stacklevel=4)
            if self._offset_cost
            else None
        )
        self.soft_penalty = float(soft_penalty)
        self._settings: dict[str, Any] = {
            "tol": tol,
            "max_iter": max_iter,
            "time_limit_s": time_limit_s,
            "qp_method": qp_method,
        }
        self._solver = self._make_solver()
        self._solver.set_offsets(self.offsets[: self.N], self.steady_offsets)
        self._target_solver = self._make_target_solver()
        self._target_cache: dict[bytes, tuple[str, np.ndarray, np.ndarray]] = {}
        self.fail_next = 0
        self.fail_status = "injected_failure"
        #: Also certify every native plan with the numpy certificate (:meth:`certify`) and
        #: store it in ``StepResult.extra.numpy_certificate`` (an independent check).
        self.check_plans = False
        self._native_solver = self._solver
        self._native = self._make_native_step()
        if multistart:  # the Python step on a solver that tries the extra starts
            from rempc.controllers._multistart import MultistartSolver

            self._solver = MultistartSolver(self, multistart)
        self.observer = None
        self._obs: _ObserverLink | None = None
        if observer is not None:
            self._obs = _ObserverLink(self, observer)
            self.observer = observer
        self.reset()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "__init__" not in cls.__dict__:
            cls.__init__ = constructor_for(cls, HorizonController.__init__)  # type: ignore[method-assign]
        cls.__doc__ = class_doc(cls)

    # ------------------------------------------------------------------ construction helpers
    def _make_solver(self) -> Any:
        m = self.model
        kw: dict[str, Any] = dict(
            stage_cost=self._stage_cost,
            terminal=self._terminal,
            economic=None,
            Q=self.Q,
            R=self.R,
            QV=self.QV if self._terminal == "steady" else None,
            RV=self.RV if self._terminal == "steady" else None,
            soft_penalty=self.soft_penalty,
        )
        if self.backend == "native":
            if self._stage_cost != "tracking":
                kw["economic"] = self._cost_model
            tl = self._settings["time_limit_s"]
            return _core.MpcSolver(
                np.array(m.A),
                np.array(m.B),
                np.array(m.C),
                np.array(m.D),
                self.normals,
                self.N,
                tol=self._settings["tol"],
                max_iter=self._settings["max_iter"],
                time_limit_s=tl,
                warm_start=True,
                qp_method=self._settings["qp_method"],
                **kw,
            )
        from rempc.backends.casadi import CasadiMpcSolver

        if self._stage_cost != "tracking":
            kw["economic"] = self._cost_model
        return CasadiMpcSolver(
            m.A,
            m.B,
            m.C,
            m.D,
            self.normals,
            self.N,
            tol=1e-10,
            max_iter=500,
            time_limit_s=self._settings["time_limit_s"],
            warm_start=True,
            **kw,
        )

    def _make_target_solver(self) -> Any:
        m = self.model
        if self.backend == "native":
            return _core.SteadyTargetSolver(
                np.array(m.A),
                np.array(m.B),
                np.array(m.C),
                np.array(m.D),
                self.normals,
                self._cost_model,  # type: ignore[arg-type]
            )
        from rempc.backends.casadi import CasadiTargetSolver

        return CasadiTargetSolver(m.A, m.B, m.C, m.D, self.normals, self._cost_model)

    def _make_native_step(self) -> Any:
        """The native per-step call (None for the CasADi backend, or a W the core's closed
        forms do not cover: then the Python step runs)."""
        if self.backend != "native":
            return None
        from rempc.errors import RempcError

        m = self.model
        M = None
        if self.feedback is not None and self.feedback.N_np > 0:
            M = np.ascontiguousarray(self.feedback.M, dtype=float)
        try:
            return _core.HorizonStep(
                self._solver,
                self._target_solver,
                x_offset=np.asarray(m.x_offset, float),
                u_offset=np.asarray(m.u_offset, float),
                y_offset=np.asarray(m.y_offset, float),
                n_physical=m.n_physical,
                feedback=M,
                W=m.W,
                tracking=self._stage_cost == "tracking",
            )
        except (RempcError, TypeError):  # pragma: no cover - a W without a closed form
            return None

    def _on_native(self) -> bool:
        """Whether this step runs natively (not when the solver was replaced from outside)."""
        return self._native is not None and self._solver is self._native_solver

    # ------------------------------------------------------------------ pickling
    def __reduce__(self) -> tuple[Any, ...]:
        kwargs = dict(self._init_kwargs)
        if self._stage_cost == "tracking":  # set_tracking_weights may have changed them
            kwargs["Q"], kwargs["R"] = self.Q, self.R
        return (
            _rebuild,
            (type(self), self._init_args, kwargs),
            {"fail_next": self.fail_next, "fail_status": self.fail_status},
        )

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.fail_next = state["fail_next"]
        self.fail_status = state["fail_status"]

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the previous step (plan, state, input) and the solver's warm start."""
        self._x_prev: np.ndarray | None = None
        self._u_prev: np.ndarray | None = None
        self._plan: np.ndarray | None = None
        self._target_prev: np.ndarray | None = None
        if self._native is not None:
            self._native.reset()
        link = getattr(self, "_obs", None)
        if link is not None:
            link.reset()
        self._solver.reset_warm_start()

    @property
    def plan(self) -> np.ndarray | None:
        """The last applied input plan (N, m), model coordinates (None before the first step)."""
        if self._native is not None:
            return self._native.state()[2]
        return None if self._plan is None else self._plan.copy()

    # ------------------------------------------------------------------ pieces
    def _p(self, p: Any) -> np.ndarray:
        p_ = _validate.real_array("p", p if p is not None else [])
        return _validate.vector("p", p_.reshape(-1), self.n_params)

    def target_model(self, p: Any) -> tuple[str, np.ndarray, np.ndarray]:
        """``(status, x*_s, u*_s)`` in model coordinates for ``p`` (cached)."""
        p_ = self._p(p)
        if self._native is not None:
            return self._native.target(p_)  # type: ignore[no-any-return]
        key = p_.tobytes()
        if key in self._target_cache:
            return self._target_cache[key]
        try:
            res = self._target_solver.solve(self.steady_offsets, p_, self._target_prev)
            status = str(res.status)
            xs, us = np.asarray(res.x, float), np.asarray(res.u, float)
        except Exception as exc:  # noqa: BLE001 - a solver failure is an outcome here
            status, xs, us = (
                f"error: {exc}",
                np.full(self.model.n, np.nan),
                np.full(self.model.m, np.nan),
            )
        if status == "solved":
            if len(self._target_cache) > 4096:
                self._target_cache.clear()
            self._target_cache[key] = (status, xs, us)
            self._target_prev = np.concatenate([xs, us])
        elif status != "infeasible":
            status = "numerical_error"
        return status, xs, us

    def simulate_plan(self, x0: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted states (N+1, n) and outputs (N, l) of a plan, model coordinates."""
        A, B, C, D = self.model.A, self.model.B, self.model.C, self.model.D
        X = np.empty((U.shape[0] + 1, A.shape[0]))
        X[0] = x0
        for j in range(U.shape[0]):
            X[j + 1] = A @ X[j] + B @ U[j]
        return X, X[:-1] @ C.T + U @ D.T

    def objective(
        self, X: np.ndarray, U: np.ndarray, xs: np.ndarray, us: np.ndarray, p: np.ndarray
    ) -> float:
        """The controller's objective of a plan (model coordinates)."""
        xa, ua = X[-1], U[-1]
        total = 0.0
        for j in range(self.N):
            if self._stage_cost == "tracking":
                dx, du = X[j] - xa, U[j] - ua
                total += float(dx @ self.Q @ dx + du @ self.R @ du)
            else:
                z = np.concatenate([X[j], U[j]])
                if self._stage_cost == "economic_shifted":
                    z = z - np.concatenate([xa, ua]) + np.concatenate([xs, us])
                total += self._cost_model.value(z, p)
        if self._terminal == "steady" and self.QV is not None:
            total += float(np.abs(self.QV @ (xa - xs)).sum() + np.abs(self.RV @ (ua - us)).sum())
        return total

    def certify(self, X: np.ndarray, U: np.ndarray, xs: np.ndarray | None) -> dict[str, float]:
        """Certificate of a plan against this controller's constraints.

        The quantities of :func:`rempc.controllers.plan_report` (a test checks they agree),
        with the matrices prepared once."""
        if not hasattr(self, "_cert"):
            m = self.model
            st = self.offsets[: self.N]
            ss = self.steady_offsets
            self._cert = (
                m.A.T.copy(),
                m.B.T.copy(),
                (self.normals @ m.C).T.copy(),
                (self.normals @ m.D).T.copy(),
                st,
                1.0 / np.maximum(1.0, np.abs(st)),
                ss,
                1.0 / np.maximum(1.0, np.abs(ss)),
                self.normals @ m.C,
                self.normals @ m.D,
                m.A,
                m.B,
            )
        At, Bt, HCt, HDt, st, ist, ss, iss, HC, HD, A, B = self._cert
        scale = 1.0 + float(np.max(np.abs(X)))
        out = {"dynamics": float(np.max(np.abs(X[1:] - X[:-1] @ At - U @ Bt))) / scale}
        g = (X[:-1] @ HCt + U @ HDt - st) * ist
        out["outputs"] = max(0.0, float(np.max(g)))
        term = 0.0
        if self._terminal == "steady":
            xa, ua = X[-1], U[-1]
            term = float(np.max(np.abs(xa - A @ xa - B @ ua))) / scale
            term = max(term, float(np.max((HC @ xa + HD @ ua - ss) * iss)))
        elif self._terminal == "fixed" and xs is not None:
            term = float(np.max(np.abs(X[-1] - xs))) / scale
        out["terminal"] = max(0.0, term)
        return out

    def w_in_W(self, w: np.ndarray, tol: float = 1e-7) -> bool:
        """Whether a disturbance (model coordinates) lies in W (relative tolerance)."""
        from rempc import Polytope, Zonotope

        W = self.model.W
        if W is None:
            ref = 0.0 if self._x_prev is None else float(np.max(np.abs(self._x_prev)))
            return bool(np.max(np.abs(w)) <= tol * (1.0 + ref))
        if isinstance(W, Polytope):
            H, h = np.asarray(W.H), np.asarray(W.h)
            return bool(np.all(H @ w <= h + tol * np.maximum(1.0, np.abs(h))))
        if isinstance(W, Zonotope):
            if not hasattr(self, "_zono"):
                G = np.asarray(W.generators, float).reshape(self.model.n, -1)
                # zero generators (a box with zero width on the previous-input block) do not
                # change the set; dropping them keeps G full column rank, so membership is the
                # closed form instead of an LP per step (2.6 ms of a ~10 ms genset step)
                G = G[:, np.any(G != 0.0, axis=0)]
                self._zono = (np.asarray(W.center, float), G)
            c, G = self._zono
            return _in_zonotope(w - c, G, tol)
        raise InvalidArgumentError("W: unsupported set type")  # pragma: no cover

    def _candidate(self, x: np.ndarray, w: np.ndarray | None) -> np.ndarray | None:
        """Theorem 1's shifted plan ``û_j = u⁰_{j+1} + M_j w``, ``û_{N−1} = u⁰_{N−1}``."""
        if self._plan is None:
            return None
        U = np.vstack([self._plan[1:], self._plan[-1:]]).copy()
        if w is not None and self.feedback is not None:
            for j in range(min(self.feedback.N_np, self.N - 1)):
                U[j] += self.feedback.M[j] @ w
        return U

    def _solve(
        self, x: np.ndarray, p: np.ndarray, xs: np.ndarray, us: np.ndarray, soft: bool
    ) -> tuple[str, MpcSolution | None, float]:
        if self.fail_next > 0:
            self.fail_next -= 1
            return self.fail_status, None, 0.0
        if self._stage_cost == "tracking":
            p = np.zeros(0)  # the tracking QP has no economic parameters
        try:
            sol = self._solver.solve(x, p, xs, us, soft)
        except Exception:  # noqa: BLE001 - an unhandled solver error is an outcome
            return "solver_error", None, 0.0
        return str(sol.status), sol, float(sol.solve_time_s)

    def _accept(self, sol: MpcSolution | None, status: str, xs: np.ndarray, soft: bool) -> bool:
        self._last_report = None
        if sol is None or not status_usable(status):
            return False
        U, X = np.asarray(sol.u, float), np.asarray(sol.x, float)
        if not (np.all(np.isfinite(U)) and np.all(np.isfinite(X))):
            return False
        rep = self.certify(X, U, xs)
        self._last_report = rep
        if soft:
            return rep["dynamics"] <= PLAN_TOL
        return max(rep.values()) <= PLAN_TOL

    # ------------------------------------------------------------------ the step
    def step(self, x_hat: Any, p: Any = ()) -> StepResult:
        """One receding-horizon step.

        Parameters
        ----------
        x_hat : array_like, shape (n,)
            Current state estimate, absolute units (augmented ``[x; u_prev]`` for a
            slew-augmented model, see :meth:`rempc.LinearModel.augment_state`).
        p : array_like, shape (n_params,)
            Economic parameters (the genset: ``[P_ref]`` in kW).

        Returns
        -------
        StepResult
            Never raises for a solver outcome; see :data:`rempc.controllers.STATUS`.

        Raises
        ------
        DimensionError
            ``x_hat`` or ``p`` of the wrong shape, dtype (complex, strings, ragged) or
            non-finite.
        ConcurrentStepError
            Another ``step`` of this controller is running in another thread.
        """
        if not self._stepping.acquire(blocking=False):
            raise ConcurrentStepError(
                f"{type(self).__name__}.step: called while another step of the same "
                "controller is running in another thread; a controller carries state between "
                "steps, so use one controller per thread"
            )
        try:
            return self._step(x_hat, p)
        finally:
            self._stepping.release()

    def _step(self, x_hat: Any, p: Any) -> StepResult:
        t_step = time.perf_counter()
        if self._native is not None:
            if self._solver is self._native_solver:
                return self._step_native(x_hat, p, t_step)
            # a solver replaced from outside: this step in Python, on the native step's memory
            self._x_prev, self._u_prev, self._plan = self._native.state()
        res = self._step_python(x_hat, p, t_step)
        if self._native is not None:
            self._native.set_state(self._x_prev, self._u_prev, self._plan)
        return res

    def _step_native(self, x_hat: Any, p: Any, t_step: float) -> StepResult:
        if not (type(p) is np.ndarray and p.ndim == 1):
            p = self._p(p)
        return self._native_result(
            self._native.step(x_hat, p, self.fail_next, self.fail_status), t_step
        )

    def _native_result(self, out: StepOutcome, t_step: float) -> StepResult:
        """The :class:`StepResult` of a native step's :class:`rempc._core.StepOutcome`."""
        status, fallback, hard_status = out.status, out.fallback, out.hard_status
        U, X, Y = out.u_pred, out.x_pred, out.y_pred
        xs, us, w, w_ok = out.x_target, out.u_target, out.w, out.w_in_W
        cost, iterations, solve_time = out.cost, out.iterations, out.solve_time_s
        cert, last, injected = out.certificate, out.last_solve, out.injected
        if injected:
            self.fail_next -= injected
        hard_status = hard_status or ""
        hard_infeasible = hard_status == "infeasible"
        # last_solve is (qp_iterations, soft_slack, max_violation, clarabel_qps): _EXTRA,
        # the order of StepDiagnostics' first fields
        extra = StepDiagnostics() if last is None else StepDiagnostics(*last)
        if self.check_plans:
            m = self.model
            xs_m = xs - m.x_offset
            extra = dataclasses.replace(
                extra,
                numpy_certificate=self.certify(
                    X - m.x_offset, U - m.u_offset, xs_m if np.all(np.isfinite(xs_m)) else None
                ),
                certificate=dict(zip(("dynamics", "outputs", "terminal"), cert, strict=True)),
            )
        return StepResult(
            u=U[0],
            status=status,
            fallback=fallback,
            success=fallback in ("none", "soft"),
            x_pred=X,
            u_pred=U,
            y_pred=Y,
            cost=cost,
            target=(xs, us),
            iterations=iterations,
            solve_time_s=solve_time,
            w=w,
            w_in_W=w_ok,
            hard_status=hard_status,
            hard_infeasible=hard_infeasible,
            max_violation=max(cert),
            message=_message(status, fallback, w_ok, hard_infeasible),
            step_time_s=time.perf_counter() - t_step,
            extra=extra,
        )

    def _step_python(self, x_hat: Any, p: Any, t_step: float) -> StepResult:
        model = self.model
        x = model.to_model_state(x_hat)
        p_ = self._p(p)
        w = None
        w_ok = None
        if self._x_prev is not None and self._u_prev is not None:
            w = x - model.A @ self._x_prev - model.B @ self._u_prev
            w_ok = self.w_in_W(w)
        tstatus, xs, us = self.target_model(p_)
        solve_time = 0.0
        iterations = 0
        fallback = "none"
        U = X = None
        status = tstatus
        sol: MpcSolution | None = None
        self._last_report = None
        hard_status = ""
        if tstatus == "solved":
            status, sol, dt = self._solve(x, p_, xs, us, False)
            hard_status = status
            solve_time += dt
            if sol is not None and self._accept(sol, status, xs, False):
                U, X = np.asarray(sol.u, dtype=float), np.asarray(sol.x, dtype=float)
                iterations = int(sol.iterations)
            elif sol is not None and status_usable(status):
                # the solver reported a usable plan that failed the certificate: say so
                # (reporting "solved" beside a candidate fallback would hide it)
                status = hard_status = "invalid_plan"
            elif status == "infeasible":
                # the hard problem has no solution: the soft problem (an exact penalty, so it
                # would return the hard optimum if there were one) keeps the plant running
                status, sol, dt = self._solve(x, p_, xs, us, True)
                solve_time += dt
                if sol is not None and self._accept(sol, status, xs, True):
                    U, X = np.asarray(sol.u, dtype=float), np.asarray(sol.x, dtype=float)
                    fallback = "soft"
                    iterations = int(sol.iterations)
        elif tstatus != "infeasible":
            status = "numerical_error"
        else:
            status = "target_infeasible"
        if U is None:
            Uc = self._candidate(x, w)
            if Uc is not None:
                U = Uc
                fallback = "candidate"
        if U is None:
            if self._u_prev is not None:
                u_hold = self._u_prev
            elif model.n == model.n_physical + model.m:
                # slew-augmented state [x; u_prev]: the input applied last is measured
                u_hold = x[model.n_physical :].copy()
            else:
                u_hold = np.zeros(model.m)
            U = np.tile(u_hold, (self.N, 1))
            fallback = "hold"
        if X is None or fallback == "candidate":
            X, Y = self.simulate_plan(x, U)
        else:
            Y = X[:-1] @ model.C.T + U @ model.D.T
        xs_c = xs if np.all(np.isfinite(xs)) else None
        if fallback in ("none", "soft") and self._last_report is not None:
            report = self._last_report
        elif xs_c is not None or self._terminal != "fixed":
            report = self.certify(X, U, xs_c)
        else:
            report = {"outputs": float("nan")}
        if fallback in ("none", "soft") and sol is not None:
            cost = float(sol.cost)  # the solver's own objective of its plan
        else:
            cost = self.objective(X, U, xs, us, p_) if tstatus == "solved" else float("nan")
        self._plan = U
        self._x_prev = x
        self._u_prev = U[0].copy()
        res = StepResult(
            u=U[0] + model.u_offset,
            status=status,
            fallback=fallback,
            success=fallback in ("none", "soft"),
            x_pred=X + model.x_offset,
            u_pred=U + model.u_offset,
            y_pred=Y + model.y_offset,
            cost=cost,
            target=(xs + model.x_offset, us + model.u_offset),
            iterations=iterations,
            solve_time_s=solve_time,
            w=w,
            w_in_W=w_ok,
            hard_status=hard_status,
            hard_infeasible=hard_status == "infeasible",
            max_violation=max(report.values()),
            message=_message(status, fallback, w_ok, hard_status == "infeasible"),
            step_time_s=time.perf_counter() - t_step,
            extra=StepDiagnostics()
            if sol is None
            else StepDiagnostics(**{k: getattr(sol, k) for k in _EXTRA}),
        )
        return res

    def set_estimate(self, x_hat: Any, d_hat: Any = None) -> None:
        """Start the observer from ``x_hat`` (absolute units) and ``d_hat`` (default its
        initial one); the next :meth:`step_measured` only corrects it with its measurement.

        Raises
        ------
        InvalidArgumentError
            The controller has no observer.
        DimensionError
            A vector of the wrong size or not finite.
        """
        if self._obs is None:
            raise InvalidArgumentError(
                f"{type(self).__name__}.set_estimate: the controller has no observer"
            )
        self._obs.set_estimate(x_hat, d_hat)

    def step_measured(self, y_meas: Any, p: Any = ()) -> StepResult:
        """One step from a measurement: the observer's update, then the step from its estimate.

        The observer (given to the constructor) is updated with the input applied last and
        ``y_meas``; the step then runs from its ``x̂`` with the known affine term
        ``c = B_d d̂`` in the predictions, the target and the artificial steady state
        (``x_s = A x_s + B u_s + B_d d̂``), all in one native call for a steady-state
        observer (docs/method.md §9). The result's ``w`` is the residual
        ``x̂_k − (A x̂_{k−1} + B u_{k−1} + B_d d̂_{k−1})`` that W must cover.
        A later state step :meth:`step` keeps the affine term of the last measured step.

        Parameters
        ----------
        y_meas : array_like, shape (p,)
            The measured outputs in absolute units, ``C_m x_abs (+ C_d d)``.
        p : array_like, shape (n_params,)
            Economic parameters.

        Returns
        -------
        StepResult
            With ``x_hat`` (absolute), ``d_hat``, ``innovation`` and ``innovation_ok``; a
            measurement jump beyond the observer's innovation bound is
            ``innovation_ok=False`` (the step still runs on the updated estimate), never an
            exception.

        Raises
        ------
        DimensionError
            ``y_meas`` of the wrong size or not finite, ``p`` malformed.
        InvalidArgumentError
            The controller has no observer.
        ConcurrentStepError
            Another step of this controller is running in another thread.

        Examples
        --------
        >>> import numpy as np, rempc
        >>> from rempc.controllers import CtTempc
        >>> from rempc.estimation import OffsetFreeObserver
        >>> Y = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
        >>> model = rempc.LinearModel([[0.9]], [[0.5]], [[1.0], [0.0]], [[0.0], [1.0]], Y,
        ...                           rempc.Zonotope.box([-0.01], [0.01]), dt=0.1)
        >>> cost = rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0], 0.0,
        ...                                                          param=0)], 1)
        >>> obs = OffsetFreeObserver([[0.9]], [[0.5]], [[1.0]], "input", Q_w=[[1e-4]],
        ...                          Q_d=[[1e-3]], R_v=[[1e-4]])
        >>> ctrl = CtTempc(model, cost, N=5, feedback="deadbeat", observer=obs)
        >>> x = 0.0
        >>> for _ in range(60):               # the plant has an unknown input offset 0.05
        ...     res = ctrl.step_measured([x], [0.5])
        ...     x = 0.9 * x + 0.5 * (float(res.u[0]) + 0.05)
        >>> round(x, 3), round(float(res.d_hat[0]), 3)
        (0.5, 0.05)
        """
        if self._obs is None:
            raise InvalidArgumentError(
                f"{type(self).__name__}.step_measured: the controller "
                "has no observer (pass observer= to the constructor)"
            )
        if not self._stepping.acquire(blocking=False):
            raise ConcurrentStepError(
                f"{type(self).__name__}.step_measured: called while another step of the same "
                "controller is running in another thread; use one controller per thread"
            )
        try:
            return self._obs.step(y_meas, p)
        finally:
            self._stepping.release()

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(N={self.N}, backend={self.backend!r}, "
            f"N_np={None if self.feedback is None else self.feedback.N_np}, "
            f"eps={self.eps})"
        )


HorizonController.__doc__ = class_doc(HorizonController)


def _rebuild(cls: type, args: tuple[Any, ...], kwargs: dict[str, Any]) -> HorizonController:
    """Unpickle a controller: a fresh one from its constructor arguments."""
    return cls(*args, **kwargs)  # type: ignore[no-any-return]


@functools.lru_cache(maxsize=256)
def _message(status: str, fallback: str, w_ok: bool | None, hard_infeasible: bool) -> str:
    # a pure function of a few dozen combinations, built once each: a step's result pays a
    # dictionary lookup instead of the string formatting
    from rempc.controllers._result import STATUS

    msg = STATUS.get(status, (status, False))[0]
    if hard_infeasible and fallback == "soft":
        msg = "the hard problem is infeasible; " + msg + " (soft problem)"
    if fallback != "none":
        msg += f"; applied: {fallback}"
    if w_ok is False:
        msg += "; the measured w is outside W"
    return msg


def _in_zonotope(v: np.ndarray, G: np.ndarray, tol: float) -> bool:
    """Whether ``v = G ξ`` for some ``‖ξ‖∞ ≤ 1``.

    Closed form when G has full column rank (ξ is then unique: least squares, accepted if it
    reproduces v), else a small LP (min ‖ξ‖∞ s.t. G ξ = v)."""
    n, k = G.shape
    scale = 1.0 + float(np.max(np.abs(G))) if G.size else 1.0
    if k <= n and k > 0:
        xi, _, rank, _ = np.linalg.lstsq(G, v, rcond=None)
        if rank == k:
            if np.max(np.abs(G @ xi - v)) > tol * scale:
                return False
            return bool(np.max(np.abs(xi)) <= 1.0 + tol)
    if k == 0:
        return bool(np.max(np.abs(v)) <= tol * scale)
    from scipy.optimize import linprog

    c = np.zeros(k + 1)
    c[-1] = 1.0
    A_ub = np.block([[np.eye(k), -np.ones((k, 1))], [-np.eye(k), -np.ones((k, 1))]])
    res = linprog(
        c,
        A_ub=A_ub,
        b_ub=np.zeros(2 * k),
        A_eq=np.hstack([G, np.zeros((n, 1))]),
        b_eq=v,
        bounds=[(None, None)] * k + [(0, None)],
        method="highs",
    )
    return bool(res.status == 0 and res.x[-1] <= 1.0 + tol)
