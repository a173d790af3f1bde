"""The soft problem (exact L1 penalty on every output row) on the native active-set path: the
same plan as the hard problem wherever that one is feasible, on every controller kind, and
its steps from outside the feasible set solved without a clarabel QP."""

from __future__ import annotations

import numpy as np
import pytest

from _fixtures.controllers import genset_kind

KINDS = ["CtTempc", "CtTmpc", "Tempc", "CtEmpc", "CtEmpcD", "CtTempcH"]


@pytest.fixture(scope="module")
def genset_pair():
    from _fixtures.genset import genset

    return genset(power_kw=40.0)


def _controller(name, model, cost, **extra):
    return genset_kind(name, model, cost, **{"N": 6, "tol": 1e-11, "max_iter": 200, **extra})


def _solve(ctrl, x, P, soft):
    """The horizon problem at ``x`` (absolute) from a cold start: the economic costs are
    non-convex and blind to some directions, so two SQPs from different warm starts may stop
    at different points of a flat optimal set or in different local minima."""
    ctrl._solver.reset_warm_start()
    p = np.array([P])
    _, xs, us = ctrl.target_model(p)
    if ctrl._stage_cost == "tracking":
        p = np.zeros(0)
    return ctrl._solver.solve(x - ctrl.model.x_offset, p, xs, us, soft)


@pytest.mark.parametrize("name", KINDS)
def test_soft_and_hard_give_the_same_plan_where_the_hard_problem_is_feasible(
    genset_pair, native, name
):
    from rempc.experiments.reference import random_power_reference

    model, cost = genset_pair
    # an exact penalty gives the hard problem's optimum once it is above every multiplier
    # of the hard problem, in each row's own units: the default 1e4 is, except on CT-TMPC's
    # rows in kg/s (ṁ_f), whose soft plan then pays ~1e-12 of violation to save ~1e-8
    rho = 1e6 if name == "CtTmpc" else 1e4
    ctrl = _controller(name, model, cost, soft_penalty=rho)
    reference = random_power_reference(1.5, dt=model.dt, seed=7)
    _, xs, _ = ctrl.target_model(reference[:1])
    x = xs + model.x_offset
    rng = np.random.default_rng(7)
    G = np.asarray(model.W.generators, float).reshape(model.n, -1)
    c = np.asarray(model.W.center, float)
    compared = 0
    with_clarabel = 0
    for P in reference:
        hard = _solve(ctrl, x, P, False)
        soft = _solve(ctrl, x, P, True)
        # where the hard plan holds its rows to rounding (TEMPC's untightened problem near
        # infeasibility is solved with rows ~4e-9 over, within the certificate's tolerance,
        # which the soft plan pays for or holds exactly instead)
        if str(hard.status) == "solved" and hard.max_violation <= 1e-9:
            compared += 1
            assert str(soft.status) == "solved", soft
            with_clarabel += soft.clarabel_qps > 0
            # the same optimum; a rounding-level slack is paid where the hard problem is
            # feasible only at a degenerate point (TEMPC near infeasibility, ~1e-8 short)
            assert soft.soft_slack <= 1e-8, soft
            # and where clarabel solved a soft QP (the edge states below) its interior-point
            # answer leaves rows ~1e-10 off the kink of their penalty: the soft SQP can stop
            # ρ·1e-10 from the hard optimum (TEMPC, step 7: 5.6e-8 above it)
            gap = abs(soft.cost - hard.cost) - rho * soft.soft_slack
            tol = 1e-9 * (1.0 + abs(hard.cost)) + rho * 1e-10
            assert gap <= tol, (soft.cost, hard.cost, soft.soft_slack)
            if name == "CtTmpc":  # a strictly convex QP: the plan is unique
                np.testing.assert_allclose(soft.u, hard.u, rtol=1e-8, atol=1e-9)
                np.testing.assert_allclose(soft.x, hard.x, rtol=1e-8, atol=1e-9)
        res = ctrl.step(x, [P])
        x = model.next_state(x, res.u, c + G @ rng.uniform(-1.0, 1.0, G.shape[1]))
    # TEMPC's untightened problem turns infeasible after the first disturbances
    assert compared >= (2 if name == "Tempc" else len(reference) // 2), compared
    # every soft step on the active-set path, but for states of TEMPC's untightened
    # problem at the edge of feasibility (steps 6 and 7 of this reference): there the first
    # QP of the cold start (from the target) is answered by the dense method with a row just
    # past the 1e-9 check, and the soft problem, which has no stage-form path, solves that
    # QP by clarabel (the hard one by the stage form)
    assert with_clarabel <= (2 if name == "Tempc" else 0), with_clarabel


@pytest.mark.parametrize("name", KINDS)
def test_steps_from_outside_the_feasible_set_apply_the_soft_plan_natively(
    genset_pair, native, name
):
    model, cost = genset_pair
    ctrl = _controller(name, model, cost)
    _, xs, _ = ctrl.target_model([40.0])
    vertex = np.abs(np.asarray(model.W.generators, float).reshape(model.n, -1)).sum(axis=1)
    rng = np.random.default_rng(3)
    x = xs + model.x_offset
    for _ in range(5):
        # a disturbance 30 times W's vertex: the hard problem is infeasible
        xp = x + 30.0 * vertex * rng.choice([-1.0, 1.0], model.n)
        res = ctrl.step(xp, [40.0])
        assert res.hard_infeasible and res.fallback == "soft", res
        assert res.extra["clarabel_qps"] == 0, res.extra
        x = model.next_state(x, ctrl.step(x, [40.0]).u, np.zeros(model.n))
