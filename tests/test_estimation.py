"""Kalman filters and the offset-free observer: gains against independent computations,
offset-free convergence under a constant unknown disturbance, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

import rempc
from rempc.estimation import KalmanFilter, OffsetFreeObserver, disturbance_model


def _random_system(seed, n=4, m=2, p=2):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= 1.05 / max(abs(np.linalg.eigvals(A)))  # slightly unstable: a real test
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(p, n))
    G = rng.normal(size=(n, n))
    return A, B, C, G @ G.T / n + 1e-3 * np.eye(n), np.diag(rng.uniform(0.1, 1.0, p))


def _riccati_by_iteration(A, C, Q, R, iters=20000):
    """The a-priori covariance by the Riccati recursion itself (no DARE solver)."""
    P = np.eye(A.shape[0])
    for _ in range(iters):
        S = C @ P @ C.T + R
        Pn = A @ (P - P @ C.T @ np.linalg.solve(S, C @ P)) @ A.T + Q
        if np.max(np.abs(Pn - P)) <= 1e-13 * max(1.0, np.max(np.abs(P))):
            return Pn
        P = Pn
    return P


@pytest.mark.parametrize("seed", range(6))
def test_steady_gain_solves_the_riccati_equation(seed):
    A, B, C, Q, R = _random_system(seed)
    kf = KalmanFilter(A, B, C, Q, R)
    P = _riccati_by_iteration(A, C, Q, R)
    np.testing.assert_allclose(kf.P_steady, P, rtol=1e-8, atol=1e-10)
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    np.testing.assert_allclose(kf.gain, L, rtol=1e-8, atol=1e-10)
    assert max(abs(np.linalg.eigvals(A - kf.predictor_gain @ C))) < 1.0  # a stable estimator


@pytest.mark.parametrize("seed", range(4))
def test_predictor_gain_is_python_controls_dlqe(seed):
    control = pytest.importorskip("control")
    A, B, C, Q, R = _random_system(seed)
    L, P, _ = control.dlqe(A, np.eye(A.shape[0]), C, Q, R)
    kf = KalmanFilter(A, B, C, Q, R)
    np.testing.assert_allclose(kf.predictor_gain, L, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(kf.P_steady, P, rtol=1e-7, atol=1e-9)


def test_time_varying_filter_converges_to_the_steady_one_and_tracks_the_state():
    A, B, C, Q, R = _random_system(1)
    rng = np.random.default_rng(0)
    kf = KalmanFilter(A, B, C, Q, R, steady_state=False, P0=10.0 * np.eye(4))
    x = rng.normal(size=4)
    errs = []
    for _ in range(400):
        u = rng.normal(size=2)
        x = A @ x + B @ u + rng.multivariate_normal(np.zeros(4), Q)
        y = C @ x + rng.multivariate_normal(np.zeros(2), R)
        est = kf.update(u, y)
        errs.append(np.linalg.norm(est.x - x))
    Pn = kf._P_prior
    np.testing.assert_allclose(Pn, kf.P_steady, rtol=1e-6, atol=1e-8)
    # the estimation error stays bounded by the filter's own covariance
    assert np.mean(errs[100:]) < 3.0 * np.sqrt(np.trace(kf.P))


@pytest.mark.parametrize("kind", ["input", "output"])
def test_offset_free_estimate_removes_a_constant_unknown_disturbance(kind):
    """Pannocchia & Rawlings: under a constant disturbance the observer's prediction of the
    measurement becomes exact (zero offset), whatever the disturbance's true entry point."""
    A = np.array([[0.9, 0.1], [0.0, 0.8]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    obs = OffsetFreeObserver(A, B, C, kind, Q_w=1e-6 * np.eye(2), Q_d=[[1e-4]], R_v=[[1e-6]])
    x = np.zeros(2)
    u = np.array([0.2])
    true_d = np.array([0.0, 0.05])  # enters the state, not where the model puts it
    for _ in range(400):
        x = A @ x + B @ u + true_d
        est = obs.update(u, C @ x)
    # one-step prediction of the measurement with the estimated disturbance is exact
    x_pred = A @ est.x + B @ u + obs.steady_target_rhs()
    y_pred = C @ x_pred + obs.C_d @ est.d
    np.testing.assert_allclose(y_pred, C @ (A @ x + B @ u + true_d), atol=1e-8)
    assert est.innovation_ok


def test_a_measurement_jump_is_reported_not_raised():
    obs = OffsetFreeObserver(
        [[0.9]], [[1.0]], [[1.0]], "input", Q_w=[[1e-4]], Q_d=[[1e-4]], R_v=[[1e-4]]
    )
    x = 0.0
    for _ in range(50):
        x = 0.9 * x + 0.1
        assert obs.update([0.1], [x]).innovation_ok
    est = obs.update([0.1], [x + 5.0])  # a sensor glitch of 500 sigma
    assert not est.innovation_ok and np.all(np.isfinite(est.x))


def test_detectability_is_checked_and_named():
    A = np.diag([1.0, 0.5])
    with pytest.raises(rempc.InvalidArgumentError, match=r"\(A, C_m\): not detectable"):
        KalmanFilter(A, np.eye(2), [[0.0, 1.0]], np.eye(2), [[1.0]])
    # two output disturbances but one measurement
    with pytest.raises(rempc.InvalidArgumentError, match="at most one"):
        OffsetFreeObserver(
            np.eye(2) * 0.5,
            np.eye(2),
            [[1.0, 0.0]],
            (np.eye(2), np.zeros((1, 2))),
            np.eye(2),
            np.eye(2),
            [[1.0]],
        )
    # an output offset on an integrator cannot be told from the integrator's own state
    A = np.array([[1.0]])
    with pytest.raises(rempc.InvalidArgumentError, match="rank"):
        OffsetFreeObserver(A, [[1.0]], [[1.0]], "output", [[1.0]], [[1.0]], [[1.0]])
    # the input offset of the same integrator can
    OffsetFreeObserver(A, [[1.0]], [[1.0]], "input", [[1.0]], [[1.0]], [[1.0]])


def test_bad_input_is_a_typed_error():
    kf = KalmanFilter([[0.5]], [[1.0]], [[1.0]], [[1.0]], [[1.0]])
    with pytest.raises(rempc.DimensionError, match="y_m"):
        kf.update([0.0], [1.0, 2.0])
    with pytest.raises(rempc.DimensionError, match="u"):
        kf.update([1j], [1.0])
    with pytest.raises(rempc.DimensionError, match="y_m"):
        kf.update([0.0], [np.nan])
    with pytest.raises(rempc.DimensionError, match="y_m"):
        kf.update([0.0], ["a"])
    with pytest.raises(rempc.InvalidArgumentError, match="R_v"):
        KalmanFilter([[0.5]], [[1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(rempc.DimensionError, match="C_m"):
        KalmanFilter([[0.5]], [[1.0]], [[1.0, 2.0]], [[1.0]], [[1.0]])
    with pytest.raises(rempc.InvalidArgumentError, match="kind"):
        disturbance_model("sideways", [[0.5]], [[1.0]], [[1.0]])
