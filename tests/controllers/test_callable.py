"""Costs outside the quadratic family: Python callables (residual + Jacobian) and CasADi
Functions, solved through the CasADi path, give the same plan as the native family."""

from __future__ import annotations

import casadi as ca
import numpy as np

import rempc
from rempc.controllers import CtTempc


def test_callable_cost_matches_residual_cost(helpers):
    model, quad = helpers.theorem1_case()
    a1, a2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])

    def res(z, p):
        return np.array([a1 @ z - p[0], 0.1 * (a2 @ z)])  # 0.1² = weight 0.01

    def jac(z, p):
        return np.vstack([a1, 0.1 * a2])

    call = rempc.CallableCost(res, jac, dim=3, n_params=1)
    zs, ps = ca.SX.sym("z", 3), ca.SX.sym("p", 1)
    fun = ca.Function("r", [zs, ps], [ca.vertcat(zs[0] - ps[0], 0.1 * zs[2])])
    sym = rempc.CallableCost(fun, None, dim=3, n_params=1)
    x = np.array([0.2, -0.1])
    plans = []
    for cost in (quad, call, sym):
        ctrl = CtTempc(model, cost, N=6, QV=20.0, RV=20.0, feedback="deadbeat")
        if cost is not quad:
            assert ctrl.backend == "casadi"  # callables always take the CasADi path
        r = ctrl.step(x, [2.0])
        assert r.status == "solved" and r.fallback == "none"
        plans.append(r)
    ref = plans[0]
    for r in plans[1:]:
        assert np.allclose(r.target[0], ref.target[0], atol=1e-5)
        assert abs(r.cost - ref.cost) <= 1e-5 * max(1.0, abs(ref.cost))
        assert np.allclose(r.u, ref.u, atol=1e-4)
