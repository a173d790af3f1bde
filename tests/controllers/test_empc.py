"""CT-EMPC-D reports infeasibility as a status; CT-EMPC's steady-state error shrinks with N."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import rempc
from rempc.controllers import CtEmpc, CtEmpcD


def slow_scalar(W_half=0.001):
    """x+ = 0.99 x + 0.01 u, y = [x, u] in [-1, 1]^2, l = (x - p)^2: the terminal equality
    x_N = x*_s is out of reach from far away with a short horizon."""
    Y = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
    W = rempc.Zonotope.box([-W_half], [W_half])
    model = rempc.LinearModel([[0.99]], [[0.01]], [[1.0], [0.0]], [[0.0], [1.0]], Y, W, dt=0.1)
    cost = rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0], 0.0, param=0)], 1)
    return model, cost


@pytest.mark.parametrize("backend", ["auto", "casadi"])
def test_ct_empc_d_reports_infeasibility(backend):
    model, cost = slow_scalar()
    ctrl = CtEmpcD(model, cost, N=5, feedback="deadbeat", backend=backend)
    # first step, terminal x_N = x*_s(0.9) ~ 0.9 unreachable from -0.9 in 5 steps
    res = ctrl.step([-0.9], [0.9])
    # the hard problem's verdict is reported; the soft problem (solved only because the hard
    # one is infeasible) gives a plan that violates its constraints, and says by how much
    assert res.hard_infeasible and res.hard_status == "infeasible"
    assert res.fallback == "soft" and res.status == "solved" and res.max_violation > 1.0
    assert np.all(np.isfinite(res.u))
    # feasible near its target, then a change of request makes it infeasible: the candidate
    # ends at the old target, so the soft problem (or, if it fails, the candidate) is applied
    ctrl.reset()
    x = np.array([-0.5])
    res = ctrl.step(x, [-0.5])
    assert res.status == "solved" and res.fallback == "none" and not res.hard_infeasible
    x = model.next_state(x, res.u)
    res = ctrl.step(x, [0.9])
    assert res.hard_infeasible and res.fallback in ("soft", "candidate")
    # the same request is feasible for CT-EMPC (no terminal equality)
    assert (
        CtEmpc(model, cost, N=5, feedback="deadbeat", backend=backend).step(x, [0.9]).status
        == "solved"
    )


def test_ct_empc_steady_state_error_shrinks_with_N():
    # x+ = 0.9 x + 0.1 u, l = (x - p)^2 + 0.5 u^2: the free-end horizon under-weights the
    # future, so the closed loop settles short of the economic target.
    Y = rempc.Polytope.box([-5.0, -5.0], [5.0, 5.0])
    model = rempc.LinearModel([[0.9]], [[0.1]], [[1.0], [0.0]], [[0.0], [1.0]], Y, dt=0.1)
    cost = rempc.ResidualCost(
        [
            rempc.QuadraticResidual.affine([1.0, 0.0], 0.0, param=0),
            rempc.QuadraticResidual.affine([0.0, 1.0], 0.0, weight=0.5),
        ],
        1,
    )
    xs = rempc.steady_target(model, cost, [1.0]).x[0]
    assert np.isclose(xs, 1.0 / 1.5, atol=1e-6)  # min (x-1)^2 + 0.5 x^2 with u = x
    errors = []
    for N in (3, 6, 12, 24):
        ctrl = CtEmpc(model, cost, N=N)
        x = np.zeros(1)
        for _ in range(200):
            x = model.next_state(x, ctrl.step(x, [1.0]).u)
        errors.append(abs(x[0] - xs))
    assert all(a > b for a, b in itertools.pairwise(errors)), errors
    assert errors[0] > 0.05 and errors[-1] < errors[0] / 4
