"""The economic target against an independent scipy (SLSQP) solve, and on the genset."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

import rempc
from rempc.controllers import CtTempc


def scipy_target(model, cost, H, hs, p, z0):
    n = model.n
    S, s0 = model.cost_selection()
    cm = cost.compose_affine(S, s0)
    cons = [
        {"type": "eq", "fun": lambda z: z[:n] - model.A @ z[:n] - model.B @ z[n:]},
        {"type": "ineq", "fun": lambda z: hs - H @ (model.C @ z[:n] + model.D @ z[n:])},
    ]
    r = minimize(
        lambda z: cm.value(z, p),
        z0,
        jac=lambda z: cm.gradient(z, p),
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert r.success
    return r.x, r.fun


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("backend", ["auto", "casadi"])
def test_target_matches_scipy(helpers, seed, backend):
    model, cost = helpers.random_instance(seed)
    ctrl = CtTempc(model, cost, N=6, backend=backend)
    for p in ([1.0], [-2.0], [4.0]):
        status, xs, us = ctrl.target_model(p)
        assert status == "solved"
        _, f = scipy_target(
            model, cost, ctrl.normals, ctrl.steady_offsets, p, np.zeros(model.n + model.m)
        )
        mine = ctrl._cost_model.value(np.concatenate([xs, us]), p)
        assert mine <= f + 1e-7 * max(1.0, abs(f))
        assert abs(mine - f) <= 1e-6 * max(1.0, abs(f))


def test_steady_target_function_on_the_genset():
    from _fixtures.genset import genset_cost, spec_genset_model

    model = spec_genset_model()
    cost = genset_cost(model)
    for P in (20.0, 40.0, 57.0):
        t = rempc.steady_target(model, cost, [P], feedback="optimal")
        assert t.status == "solved"
        omega, tau = t.x[0], t.u[1]  # steady: τ_eng = τ_load
        assert abs(omega * tau / 1000 - P) < 0.5  # power delivered (fuel trades a little)
        assert np.all(np.asarray(model.Y.H) @ t.y <= np.asarray(model.Y.h) + 1e-6)
        assert np.allclose(t.x[3:], t.u)  # augmented block holds u_prev = u


@pytest.mark.parametrize("seed", [0, 2, 8, 10])
def test_target_with_a_slow_pole_matches_ipopt(native, seed):
    """An eigenvalue of A at 1 − 1e-6 or 1 − 1e-7 makes (I − A)⁻¹ huge: the target's SQP on
    the orthonormal steady-state coordinates still solves, at IPOPT's optimum (IPOPT started
    from rempc's answer; on θ = u coordinates these systems stopped up to 1e-4 above it or
    failed)."""
    from rempc import _core
    from rempc.backends.casadi import CasadiTargetSolver
    from rempc.bench.mpc import random_economic_system

    model, cost = random_economic_system(6, 2, seed)
    ctrl = CtTempc(model, cost, N=10, QV=10.0, RV=10.0)
    A = np.asarray(model.A)
    lam, V = np.linalg.eig(A)
    real = np.flatnonzero(np.abs(lam.imag) < 1e-12)
    j = real[np.argmax(lam[real].real)]
    B, C, D = (np.asarray(M) for M in (model.B, model.C, model.D))
    for k in (6, 7):
        lam2 = lam.copy()
        lam2[j] = 1.0 - 10.0**-k
        A2 = np.real(V @ np.diag(lam2) @ np.linalg.inv(V))
        ts = _core.SteadyTargetSolver(A2, B, C, D, ctrl.normals, ctrl._cost_model)
        ref = CasadiTargetSolver(A2, B, C, D, ctrl.normals, ctrl._cost_model)
        for p in (-0.3, 0.0, 0.4):
            r = ts.solve(ctrl.steady_offsets, np.array([p]))
            assert str(r.status) == "solved", (k, p, r.status)
            assert np.abs(A2 @ r.x + B @ r.u - r.x).max() <= 1e-8
            rc = ref.solve(ctrl.steady_offsets, np.array([p]), np.r_[r.x, r.u])
            assert str(rc.status) == "solved"
            assert abs(r.cost - rc.cost) <= 1e-8 * max(abs(rc.cost), 1e-3), (k, p, r.cost, rc.cost)
