"""Theorem 1 on the linear model: with w drawn from W (vertices included) CT-TEMPC never becomes
infeasible and y never leaves Y; TEMPC under the same disturbances does leave Y."""

from __future__ import annotations

import numpy as np
import pytest

from rempc.controllers import CtTempc, Tempc

HALF = 0.02


def run(ctrl, model, steps, seed, p=2.0):
    rng = np.random.default_rng(seed)
    x = np.zeros(model.n)
    H, h = np.asarray(model.Y.H), np.asarray(model.Y.h)
    worst = -np.inf
    outcomes = []
    for _ in range(steps):
        res = ctrl.step(x, [p])
        outcomes.append((res.status, res.fallback, res.w_in_W, res.hard_infeasible))
        y = model.output(x, res.u)  # the actual output of the plant
        worst = max(worst, float(np.max(H @ y - h)))
        x = model.next_state(x, res.u, helpers_draw(rng))
    return worst, outcomes


def helpers_draw(rng):
    if rng.random() < 0.5:
        return HALF * rng.choice([-1.0, 1.0], size=2)
    return HALF * rng.uniform(-1.0, 1.0, size=2)


@pytest.mark.parametrize("feedback", ["deadbeat", "optimal"])
def test_ct_tempc_is_robustly_feasible(helpers, native, feedback):
    model, cost = helpers.theorem1_case(HALF)
    ctrl = CtTempc(model, cost, N=6, QV=20.0, RV=20.0, feedback=feedback)
    worst, outcomes = run(ctrl, model, 2000, seed=11)
    assert all(o == ("solved", "none", True, False) for o in outcomes[1:]), {
        o for o in outcomes[1:] if o != ("solved", "none", True, False)
    }
    assert worst <= 1e-7
    # the economic target is on the tightened x1 bound: the test is not vacuous
    assert ctrl.target_model([2.0])[1][0] > 0.9


def test_tempc_leaves_Y_under_the_same_disturbances(helpers, native):
    model, cost = helpers.theorem1_case(HALF)
    ctrl = Tempc(model, cost, N=6, QV=20.0, RV=20.0, feedback="deadbeat")
    worst, outcomes = run(ctrl, model, 300, seed=11)
    assert worst > 1e-3  # y left Y
    assert any(hard_inf for *_, hard_inf in outcomes)  # and the controller said so
    assert all(fb in ("none", "candidate", "soft", "hold") for _, fb, _, _ in outcomes)


@pytest.mark.slow
def test_ct_tempc_robust_feasibility_casadi_backend(helpers):
    model, cost = helpers.theorem1_case(HALF)
    ctrl = CtTempc(model, cost, N=6, QV=20.0, RV=20.0, feedback="deadbeat", backend="casadi")
    worst, outcomes = run(ctrl, model, 1000, seed=12)
    assert all(o[0] == "solved" and o[1] == "none" for o in outcomes)
    assert worst <= 1e-7
