"""``multistart=k``: extra starts of the horizon solve for non-convex economic costs.

On the random systems of ``rempc.bench.mpc.random_economic_system`` (a product term in the
cost) from a state drawn in the box, CT-TEMPC's single start stops at a local minimum
where CasADi + IPOPT, started from rempc's own plan, finds a cheaper one (seed 4: 0.14 %,
seed 50: 60 % below; docs/benchmarks.md, "Local optima"). The option must find that
optimum (or a cheaper one) and never return a plan worse than the single start's. Seed 4
needs 8 starts since the first QP of a warm start keeps negative curvature (each spare's
second solve is warm): 4 starts end 0.14 % above it, as the single start does.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from rempc.controllers import CtTempc
from rempc.errors import InvalidArgumentError


def _instance(seed):
    from rempc.bench.mpc import random_economic_system

    model, cost = random_economic_system(6, 2, seed)
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-2.0, 2.0, 6)
    p = np.array([rng.uniform(-0.5, 0.5)])
    return model, cost, x0, p


def _ipopt_from(ctrl, x0, p, xs, us, U):
    """CasADi + IPOPT (tol 1e-10) started from the plan ``U``: its objective."""
    from rempc.backends.casadi import CasadiMpcSolver

    m = ctrl.model
    s = CasadiMpcSolver(
        m.A, m.B, m.C, m.D, ctrl.normals, ctrl.N, stage_cost=ctrl._stage_cost,
        terminal=ctrl._terminal, economic=ctrl._cost_model, QV=ctrl.QV, RV=ctrl.RV,
        tol=1e-10,
    )  # fmt: skip
    s.set_offsets(ctrl.offsets[: ctrl.N], ctrl.steady_offsets)
    X, _ = ctrl.simulate_plan(x0, U)

    def initial(x0_, xt, ut, nw):
        w0 = np.zeros(nw)
        N, n, mm = ctrl.N, m.n, m.m
        w0[: mm * N] = U.reshape(-1)
        w0[mm * N : mm * N + n * N] = X[1:].reshape(-1)
        return w0

    s._initial = initial  # the test's seam: IPOPT from rempc's plan
    sol = s.solve(x0, p, xs, us)
    assert sol.status == "solved"
    return ctrl.objective(sol.x, sol.u, xs, us, p)


@pytest.mark.parametrize(("seed", "starts"), [(4, 8), (50, 4)])
def test_multistart_finds_the_better_local_optimum(native, seed, starts):
    model, cost, x0, p = _instance(seed)
    single = CtTempc(model, cost, N=10, QV=10.0, RV=10.0)
    res1 = single.step(x0, p)
    _, xs, us = single.target_model(p)
    j1 = single.objective(res1.x_pred, res1.u_pred, xs, us, p)
    j_ipopt = _ipopt_from(single, x0, p, xs, us, res1.u_pred)
    assert j_ipopt < j1 * (1.0 - 1e-3)  # a better local optimum exists here

    ctrl = CtTempc(model, cost, N=10, QV=10.0, RV=10.0, multistart=starts)
    res = ctrl.step(x0, p)
    assert res.status == "solved" and res.fallback == "none"
    assert res.max_violation <= 1e-6
    assert max(ctrl.certify(res.x_pred, res.u_pred, xs).values()) <= 1e-6
    j = ctrl.objective(res.x_pred, res.u_pred, xs, us, p)
    assert j <= j_ipopt + 1e-6 * abs(j_ipopt)
    assert np.isclose(res.cost, j, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2, 4])
def test_multistart_never_returns_a_worse_plan(native, seed):
    """Each step keeps the cheapest plan, the single start's (the main solve from the same
    warm start) among them; the first step, from the same cold start, is at most the plain
    controller's."""
    from _fixtures.controllers import draw_w

    model, cost, x, p = _instance(seed)
    plain = CtTempc(model, cost, N=10, QV=10.0, RV=10.0)
    ctrl = CtTempc(model, cost, N=10, QV=10.0, RV=10.0, multistart=3)
    first = plain.step(x, p)
    rng = np.random.default_rng(seed)
    for k in range(4):
        res = ctrl.step(x, p)
        assert res.status == "solved" and res.fallback == "none"
        assert res.max_violation <= 1e-6
        costs = np.asarray(ctrl._solver.last_costs)
        assert costs.size == 4
        assert res.cost <= costs[0]
        # the cheapest, up to the margin by which a start must beat the kept plan
        assert res.cost <= np.nanmin(costs) + 1e-9 * max(1.0, abs(res.cost))
        if k == 0:
            assert res.cost <= first.cost
        x = model.next_state(x, res.u, draw_w(rng, np.full(model.n, 0.01)))


def test_multistart_is_seeded_and_reset_restarts_it(native):
    model, cost, x0, p = _instance(33)
    a = CtTempc(model, cost, N=10, QV=10.0, RV=10.0, multistart=2)
    b = CtTempc(model, cost, N=10, QV=10.0, RV=10.0, multistart=2)
    ua = a.step(x0, p).u_pred
    np.testing.assert_array_equal(ua, b.step(x0, p).u_pred)
    a.step(x0, p)
    a.reset()
    np.testing.assert_array_equal(ua, a.step(x0, p).u_pred)
    c = pickle.loads(pickle.dumps(a))
    np.testing.assert_array_equal(ua, c.step(x0, p).u_pred)


def test_multistart_argument_checks(native):
    model, cost, _, _ = _instance(0)
    with pytest.raises(InvalidArgumentError, match="multistart"):
        CtTempc(model, cost, N=10, multistart=-1)
    from rempc.controllers._multistart import MultistartSolver

    ctrl = CtTempc(model, cost, N=10)
    with pytest.raises(InvalidArgumentError, match="multistart"):
        MultistartSolver(ctrl, 0)
