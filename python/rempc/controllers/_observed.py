"""A controller driven by an observer: steps from measured outputs (docs/method.md §9).

:class:`_ObserverLink` checks the observer against the controller's model once and then runs
each :meth:`HorizonController.step_measured`:

- a steady-state observer (:class:`rempc.estimation.KalmanFilter` or
  :class:`rempc.estimation.OffsetFreeObserver` with ``steady_state=True``) is handed to the
  native step (``_core.HorizonStep``): the observer update, ``c = B_d d̂`` and the whole
  controller step are one native call;
- a time-varying one is updated in Python, and the native step is called with ``c``.

Coordinates: the observer's model is the controller's in *model coordinates* (deviations
from the operating point, as ``LinearModel.A``, ``B``); a measurement in absolute units is
``y_m = C_m x_abs (+ C_d d)``, so ``C_m x_offset`` is subtracted before the update.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from rempc.errors import DimensionError, InvalidArgumentError

if TYPE_CHECKING:
    from rempc.controllers._base import HorizonController
    from rempc.controllers._result import StepResult

__all__: list[str] = []


def _parts(observer: Any) -> dict[str, Any]:
    """The matrices of a KalmanFilter or OffsetFreeObserver, as the native step needs them."""
    from rempc.estimation import KalmanFilter, OffsetFreeObserver

    if isinstance(observer, OffsetFreeObserver):
        kf = observer._kf
        n, nd = observer.n, observer.n_d
        return dict(A=observer.A, B=observer.B, B_d=observer.B_d, C_m=observer.C_m,
                    C_d=observer.C_d, kf=kf, x0=kf._x0[:n], d0=kf._x0[n:], n_d=nd)
    if isinstance(observer, KalmanFilter):
        n, p = observer.n, observer.p
        return dict(A=observer.A, B=observer.B, B_d=np.zeros((n, 0)), C_m=observer.C_m,
                    C_d=np.zeros((p, 0)), kf=observer, x0=observer._x0, d0=np.zeros(0),
                    n_d=0)
    raise InvalidArgumentError("observer: expected a rempc.estimation.KalmanFilter or "
                               "rempc.estimation.OffsetFreeObserver, got "
                               f"{type(observer).__name__}")


class _ObserverLink:
    """The observer of one controller (see the module docs)."""

    def __init__(self, ctrl: HorizonController, observer: Any) -> None:
        parts = _parts(observer)
        model = ctrl.model
        n, m = model.n, model.m
        A, B = np.asarray(parts["A"], float), np.asarray(parts["B"], float)
        if A.shape != (n, n) or B.shape != (n, m):
            raise DimensionError(f"observer: its model has A {A.shape} and B {B.shape}; the "
                                 f"controller's has A ({n}, {n}) and B ({n}, {m}) (the "
                                 "observer must use the controller's model, slew-augmented "
                                 "included)")
        scale = 1.0 + max(float(np.abs(model.A).max()), float(np.abs(model.B).max()))
        if (np.abs(A - model.A).max() > 1e-9 * scale
                or np.abs(B - model.B).max() > 1e-9 * scale):
            raise InvalidArgumentError("observer: its model (A, B) is not the controller's; "
                                       "build it from the controller's model (model "
                                       "coordinates)")
        if ctrl._native is None:
            raise InvalidArgumentError("observer: a controller driven by an observer needs "
                                       "the native backend (backend='native')")
        self.ctrl = ctrl
        self.observer = observer
        self.B_d = np.asarray(parts["B_d"], float)
        self.C_m = np.asarray(parts["C_m"], float)
        self.y_off = self.C_m @ np.asarray(model.x_offset, float)
        self._d0 = np.asarray(parts["d0"], float)
        kf = parts["kf"]
        self.native = bool(kf.steady_state)
        self._zero = np.zeros(n)
        if self.native:
            L, S = kf._gain(kf.P_steady)
            bound = kf.innovation_bound * np.sqrt(np.diag(S))
            ctrl._native.set_observer(A, B, self.B_d, self.C_m, np.asarray(parts["C_d"], float),
                                      L, bound, np.asarray(parts["x0"], float),
                                      np.asarray(parts["d0"], float), self.y_off)
        self.reset()

    def reset(self) -> None:
        """Back to the observer's initial estimate (the native one is reset by the step)."""
        if not self.native:
            self.observer.reset()

    def set_estimate(self, x_hat: Any, d_hat: Any) -> None:
        """Start from ``x_hat`` (absolute) and ``d_hat`` (None: the initial one)."""
        from rempc import _validate
        from rempc.estimation import OffsetFreeObserver

        model = self.ctrl.model
        x = _validate.vector("x_hat", x_hat, model.n) - np.asarray(model.x_offset, float)
        n_d = self.B_d.shape[1]
        d = (self._d0 if d_hat is None else _validate.vector("d_hat", d_hat, n_d))
        if self.native:
            self.ctrl._native.set_observer_estimate(x, d, True)
        elif isinstance(self.observer, OffsetFreeObserver):
            self.observer.reset(x, d)
        else:
            self.observer.reset(x)

    def step(self, y_meas: Any, p: Any) -> StepResult:
        """One measured step (the controller's lock is held by the caller)."""
        ctrl = self.ctrl
        t0 = time.perf_counter()
        if not (type(p) is np.ndarray and p.ndim == 1):
            p = ctrl._p(p)
        if self.native:
            out = ctrl._native.step_measured(y_meas, p, ctrl.fail_next, ctrl.fail_status)
            res = ctrl._native_result(out, t0)
            x_hat, d_hat, innovation, ok = out.x_hat, out.d_hat, out.innovation, out.innovation_ok
        else:
            from rempc import _validate

            y = _validate.vector("y_meas", y_meas, self.C_m.shape[0])
            state = ctrl._native.state()
            u_prev = state[1] if state[1] is not None else np.zeros(ctrl.model.m)
            est = self.observer.update(u_prev, y - self.y_off)
            x_hat, d_hat, innovation, ok = est.x, est.d, est.innovation, est.innovation_ok
            c = self.B_d @ d_hat if d_hat.size else self._zero
            out = ctrl._native.step(x_hat + ctrl.model.x_offset, p, ctrl.fail_next,
                                    ctrl.fail_status, affine=c)
            res = ctrl._native_result(out, t0)
        res.x_hat = np.asarray(x_hat) + ctrl.model.x_offset
        res.d_hat = np.asarray(d_hat)
        res.innovation = np.asarray(innovation)
        res.innovation_ok = bool(ok)
        if not ok:
            res.message += "; the innovation left the observer's bound (measurement jump?)"
        res.step_time_s = time.perf_counter() - t0
        return res
