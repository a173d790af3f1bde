"""Controllers driven by an observer (docs/method.md §9): offset-free convergence under a
constant unknown disturbance with the constraints held while w sits on W's vertices, the
native observer update against the Python filter, Theorem 1 with a constant d̂, and bad
input."""

from __future__ import annotations

import numpy as np
import pytest

import rempc
from rempc.controllers import CtEmpc, CtEmpcD, CtTempc, CtTempcH, CtTmpc, Tempc
from rempc.estimation import KalmanFilter, OffsetFreeObserver

A = np.array([[0.9, 0.2], [0.0, 0.8]])
B = np.array([[0.0], [1.0]])
C_M = np.eye(2)
D_TRUE = np.array([0.04, -0.03])       # the plant's constant unknown state disturbance
W_BOX = 0.01                           # the plant's bounded disturbance, |w_i| ≤ 0.01
X1_MAX = 1.0


def _model(w_half: float) -> rempc.LinearModel:
    # y = [x1, x2, u]: x1 ≤ 1 is the constraint the economic target presses against
    C = np.vstack([np.eye(2), np.zeros((1, 2))])
    D = np.array([[0.0], [0.0], [1.0]])
    Y = rempc.Polytope.box([-2.0, -2.0, -1.0], [X1_MAX, 2.0, 1.0])
    W = rempc.Zonotope.box([-w_half, -w_half], [w_half, w_half])
    return rempc.LinearModel(A, B, C, D, Y, W, dt=0.1)


def _cost() -> rempc.ResidualCost:
    # (x1 − p)²: its steady optimum is x1 = p wherever that is admissible
    return rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0, 0.0], 0.0, param=0)],
                              1)


def _observer(Q_d: float = 1e-3, d0: np.ndarray | None = None, R_v: float = 1e-8,
              Q_w: float = 1e-4, **kw: object) -> OffsetFreeObserver:
    return OffsetFreeObserver(A, B, C_M, "state", Q_w=Q_w * np.eye(2), Q_d=Q_d * np.eye(2),
                              R_v=R_v * np.eye(2), d0=d0, **kw)


def _vertex(rng: np.random.Generator) -> np.ndarray:
    return W_BOX * rng.choice([-1.0, 1.0], size=2)


def test_offset_free_convergence_with_constraints_held_on_ws_vertices():
    """Pannocchia & Rawlings' property: under a constant unknown disturbance the closed loop
    settles with zero error; before that, w on W's vertices, x1 ≤ 1 holds on the plant."""
    rng = np.random.default_rng(3)
    ctrl = CtTempc(_model(0.02), _cost(), N=8, observer=_observer())
    plain = CtTempc(_model(0.02), _cost(), N=8)
    x = np.zeros(2)
    xp = np.zeros(2)
    worst = -np.inf
    for k in range(160):
        p = [1.5] if k < 80 else [0.5]            # first against the bound, then inside
        w = _vertex(rng) if k < 80 else np.zeros(2)
        res = ctrl.step_measured(x, p)
        assert res.fallback in ("none", "soft", "candidate")
        x = A @ x + B @ res.u + D_TRUE + w
        worst = max(worst, x[0])
        u_p = plain.step(xp, p).u
        xp = A @ xp + B @ u_p + D_TRUE + w
    assert worst <= X1_MAX + 1e-9, "the plant left x1 ≤ 1"
    assert res.fallback == "none" and res.innovation_ok
    assert abs(x[0] - 0.5) <= 1e-6, f"steady error {x[0] - 0.5:.3g}"
    np.testing.assert_allclose(res.d_hat, D_TRUE, atol=1e-6)
    # the controller without the observer keeps an offset (the test can fail)
    assert abs(xp[0] - 0.5) >= 1e-2


@pytest.mark.parametrize("cls", [CtTempc, CtTempcH, Tempc, CtEmpc, CtEmpcD, CtTmpc])
def test_every_controller_steps_from_measurements(cls):
    ctrl = cls(_model(0.02), _cost(), N=8, observer=_observer())
    x = np.zeros(2)
    for _ in range(120):
        res = ctrl.step_measured(x, [0.5])
        x = A @ x + B @ res.u + D_TRUE
    assert res.d_hat is not None and res.x_hat is not None
    np.testing.assert_allclose(res.d_hat, D_TRUE, atol=1e-4)
    if cls is not CtEmpc:        # CT-EMPC keeps an offset at a short horizon (docs §4)
        assert abs(x[0] - 0.5) <= 1e-4, cls.__name__


def test_the_native_update_is_the_python_filter():
    """The observer update inside the native step is the Python OffsetFreeObserver's."""
    rng = np.random.default_rng(0)
    ctrl = CtTempc(_model(0.02), _cost(), N=6, observer=_observer())
    ref = _observer()
    x = np.zeros(2)
    u_prev = np.zeros(1)
    for _ in range(30):
        y = x + rng.normal(0.0, 1e-3, 2)
        res = ctrl.step_measured(y, [0.8])
        est = ref.update(u_prev, y)
        np.testing.assert_allclose(res.x_hat, est.x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(res.d_hat, est.d, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(res.innovation, est.innovation, rtol=1e-9, atol=1e-12)
        # the prediction carries B_d d̂; the target is a steady state of it
        xs, us = res.target
        np.testing.assert_allclose(A @ xs + B @ us + res.d_hat, xs, atol=1e-8)
        X, U = res.x_pred, res.u_pred
        np.testing.assert_allclose(X[1:], X[:-1] @ A.T + U @ B.T + res.d_hat, atol=1e-8)
        u_prev = res.u
        x = A @ x + B @ res.u + D_TRUE
    # a time-varying filter takes the Python update path and agrees with its own filter
    tv = CtTempc(_model(0.02), _cost(), N=6, observer=_observer(steady_state=False))
    ref_tv = _observer(steady_state=False)
    x = np.zeros(2)
    u_prev = np.zeros(1)
    for _ in range(10):
        res = tv.step_measured(x, [0.8])
        est = ref_tv.update(u_prev, x)
        np.testing.assert_allclose(res.d_hat, est.d, rtol=1e-10, atol=1e-12)
        u_prev = res.u
        x = A @ x + B @ res.u + D_TRUE


def test_theorem1_with_a_constant_disturbance_estimate():
    """docs/method.md §9 (i): with d̂ constant (Q_d = 0) and the residual
    x̂⁺ − (A x̂ + B u + B_d d̂) on W's vertices, Theorem 1's candidate is feasible at every
    step: applied at every step (each solve failed by the test seam), it passes the
    certificate and the plant keeps x1 ≤ 1."""
    rng = np.random.default_rng(7)
    # R_v ≪ Q_w: x̂ is the measured state (to 1e-10), so the residual is the plant's w
    ctrl = CtTempc(_model(W_BOX), _cost(), N=8, feedback="deadbeat",
                   observer=_observer(Q_d=0.0, d0=D_TRUE, R_v=1e-10, Q_w=1.0))
    x = np.zeros(2)
    for k in range(60):
        p = [1.5]                                 # the target on the tightened bound
        if k >= 5:
            ctrl.fail_next = 1                    # apply the candidate from here on
        res = ctrl.step_measured(x, p)
        if k >= 5:
            assert res.fallback == "candidate"
            assert res.max_violation <= 1e-6, (k, res.max_violation)
        else:
            assert res.fallback == "none"
        np.testing.assert_allclose(res.d_hat, D_TRUE, rtol=0, atol=1e-12)   # L_d ≈ 1e-16
        if res.w is not None:
            assert res.w_in_W, (k, res.w)
        x = A @ x + B @ res.u + D_TRUE + _vertex(rng)
        assert x[0] <= X1_MAX + 1e-9
    # the same with d̂ away from the truth: the residual leaves W (the condition is real)
    off = CtTempc(_model(W_BOX), _cost(), N=8, feedback="deadbeat",
                  observer=_observer(Q_d=0.0, d0=np.zeros(2)))
    x = np.zeros(2)
    outside = 0
    for _ in range(20):
        res = off.step_measured(x, [1.5])
        outside += res.w_in_W is False
        x = A @ x + B @ res.u + D_TRUE + _vertex(rng)
    assert outside >= 10


def test_a_changed_estimate_keeps_the_candidate_steady():
    """docs/method.md §9 (ii): the identity (A − I) Σ L_j + B Σ M_j = −I of any nilpotent
    feedback, which makes the candidate's corrected terminal pair a steady state of the new
    affine term."""
    ctrl = CtTempc(_model(W_BOX), _cost(), N=8)
    fb = ctrl.feedback
    S = sum(fb.L[: fb.N_np])
    T = sum(fb.M)
    np.testing.assert_allclose((A - np.eye(2)) @ S + B @ T, -np.eye(2), atol=1e-9)


def test_bad_measurements_and_mismatched_observers_are_typed_errors():
    ctrl = CtTempc(_model(0.02), _cost(), N=6, observer=_observer())
    with pytest.raises(rempc.DimensionError, match="y_meas"):
        ctrl.step_measured([0.0, 0.0, 0.0], [0.5])
    with pytest.raises(rempc.DimensionError):
        ctrl.step_measured([np.nan, 0.0], [0.5])
    with pytest.raises(rempc.DimensionError):
        ctrl.step_measured([0.0, 0.0], [0.5, 1.0])
    plain = CtTempc(_model(0.02), _cost(), N=6)
    with pytest.raises(rempc.InvalidArgumentError, match="no observer"):
        plain.step_measured([0.0, 0.0], [0.5])
    other = OffsetFreeObserver(0.5 * A, B, C_M, "state", Q_w=1e-4 * np.eye(2),
                               Q_d=1e-3 * np.eye(2), R_v=1e-4 * np.eye(2))
    with pytest.raises(rempc.InvalidArgumentError, match="not the controller's"):
        CtTempc(_model(0.02), _cost(), N=6, observer=other)
    small = KalmanFilter([[0.9]], [[1.0]], [[1.0]], Q_w=[[1e-4]], R_v=[[1e-4]])
    with pytest.raises(rempc.DimensionError, match="observer"):
        CtTempc(_model(0.02), _cost(), N=6, observer=small)
    with pytest.raises(rempc.InvalidArgumentError, match="KalmanFilter"):
        CtTempc(_model(0.02), _cost(), N=6, observer="kalman")
    with pytest.raises(rempc.InvalidArgumentError, match="native"):
        CtTempc(_model(0.02), _cost(), N=6, observer=_observer(), backend="casadi")


def test_a_measurement_jump_is_reported_in_the_result():
    ctrl = CtTempc(_model(0.02), _cost(), N=6, observer=_observer())
    x = np.zeros(2)
    for _ in range(10):
        res = ctrl.step_measured(x, [0.5])
        assert res.innovation_ok
        x = A @ x + B @ res.u
    res = ctrl.step_measured(x + np.array([0.5, 0.0]), [0.5])
    assert res.innovation_ok is False
    assert "innovation" in res.message
    assert res.status in rempc.controllers.STATUS


def test_reset_and_pickle_restart_the_observer():
    import pickle

    ctrl = CtTempc(_model(0.02), _cost(), N=6, observer=_observer())
    x = np.zeros(2)
    first = ctrl.step_measured(x, [0.5])
    for _ in range(5):
        res = ctrl.step_measured(x, [0.5])
        x = A @ x + B @ res.u + D_TRUE
    ctrl.reset()
    again = ctrl.step_measured(np.zeros(2), [0.5])
    np.testing.assert_array_equal(again.d_hat, first.d_hat)
    np.testing.assert_array_equal(again.u, first.u)
    copy = pickle.loads(pickle.dumps(ctrl))
    np.testing.assert_array_equal(copy.step_measured(np.zeros(2), [0.5]).u, first.u)


def test_a_plain_kalman_filter_drives_a_controller():
    kf = KalmanFilter(A, B, C_M, Q_w=1e-4 * np.eye(2), R_v=1e-6 * np.eye(2))
    ctrl = CtTempc(_model(0.02), _cost(), N=6, observer=kf)
    x = np.zeros(2)
    for _ in range(60):
        res = ctrl.step_measured(x, [0.5])
        x = A @ x + B @ res.u
    assert res.d_hat.shape == (0,)
    assert abs(x[0] - 0.5) <= 1e-4
