"""rempc.invariant: closed forms, certificates checked independently (vertices by qhull,
worst-case disturbances), statuses and typed errors."""

from __future__ import annotations

import numpy as np
import pytest

import rempc
from rempc import invariant


def _stable(rng, n, radius=0.8):
    A = rng.normal(size=(n, n))
    return A * (radius / max(abs(np.linalg.eigvals(A))))


def _lqr(A, B, Q, R, iters=500):
    P = Q.copy()
    for _ in range(iters):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ K)
    return K


@pytest.mark.parametrize("n", [2, 3])
def test_robust_mpi_vertices_stay_inside_for_every_disturbance_vertex(n):
    rng = np.random.default_rng(n)
    A = _stable(rng, n)
    X = rempc.Polytope.box(-np.ones(n), np.ones(n))
    W = rempc.Polytope.box(-0.05 * np.ones(n), 0.05 * np.ones(n))
    O = invariant.max_positively_invariant(A, X, W)
    assert O.converged and O.certificate <= 1e-9
    V = O.set.vertices(backend="qhull")
    Wv = W.vertices(backend="qhull")
    nxt = (V @ A.T)[:, None, :] + Wv[None, :, :]
    assert O.set.contains(nxt.reshape(-1, n), tol=1e-8).all()
    assert X.contains(V, tol=1e-9).all()


def test_scalar_mrpi_closed_form_and_epsilon():
    for a in (0.5, -0.9):
        F = invariant.mrpi(np.array([[a]]), rempc.Zonotope.box([-1.0], [1.0]), epsilon=1e-8,
                           polytope=True)
        exact = 1.0 / (1.0 - abs(a))
        _lo, hi = F.polytope.bounding_box()
        assert exact - 1e-12 <= hi[0] <= exact + F.epsilon + 1e-12
        assert F.epsilon <= 1e-8 and F.certificate <= 1e-9


def test_mrpi_of_an_lqr_loop_contains_the_simulated_orbit():
    A = np.array([[1.0, 1.0], [0.0, 1.0]])
    B = np.array([[0.5], [1.0]])
    K = _lqr(A, B, np.eye(2), np.eye(1))
    AK = A - B @ K
    W = rempc.Zonotope.box([-0.1, -0.1], [0.1, 0.1])
    F = invariant.mrpi(AK, W, polytope=True)
    assert F.certificate <= 1e-9
    rng = np.random.default_rng(0)
    x = np.zeros(2)
    for _ in range(300):
        x = AK @ x + rng.choice([-0.1, 0.1], size=2)
        assert F.polytope.contains(x, tol=1e-9)


def test_bad_input_is_a_typed_error_or_a_status():
    W = rempc.Zonotope.box([-0.1], [0.1])
    with pytest.raises(rempc.InvalidArgumentError, match="Schur"):
        invariant.mrpi([[1.2]], W)
    with pytest.raises(rempc.InvalidArgumentError, match="origin"):
        invariant.mrpi([[0.5]], rempc.Polytope.box([0.1], [0.2]))
    with pytest.raises(rempc.UnboundedError):
        invariant.max_positively_invariant([[0.5]], rempc.Polytope([[1.0]], [1.0]))
    with pytest.raises(rempc.DimensionError):
        invariant.max_positively_invariant(np.eye(2), rempc.Polytope.box([-1.0], [1.0]))
    with pytest.raises(rempc.InvalidArgumentError):
        invariant.max_positively_invariant([[0.5]], rempc.Polytope.box([-1.0], [1.0]),
                                           max_iter=-1)
    r = invariant.max_positively_invariant([[0.5]], rempc.Polytope.box([-1.0], [1.0]),
                                           rempc.Polytope.box([-0.6], [0.6]))
    assert r.status == "empty"


def test_control_invariant_and_reachable_sets_of_a_double_integrator():
    A = np.array([[1.0, 1.0], [0.0, 1.0]])
    B = np.array([[0.5], [1.0]])
    X = rempc.Polytope.box([-5.0, -2.0], [5.0, 2.0])
    U = rempc.Polytope.box([-1.0], [1.0])
    W = rempc.Zonotope.box([-0.05, -0.05], [0.05, 0.05])
    C = invariant.max_control_invariant(A, B, X, U, W)
    assert C.converged and C.certificate <= 1e-9
    K = invariant.backward_reachable(A, B, X, U, C.set, 3, W)
    assert len(K) == 4
    for k in K:
        assert X.contains_set(k)
