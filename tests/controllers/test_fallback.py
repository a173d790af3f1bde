"""The candidate fallback of Theorem 1 under injected solver failures, and w outside W."""

from __future__ import annotations

import numpy as np
import pytest

from rempc.controllers import STATUS, CtTempc

HALF = 0.02


def _draw(rng):
    if rng.random() < 0.5:
        return HALF * rng.choice([-1.0, 1.0], size=2)
    return HALF * rng.uniform(-1.0, 1.0, size=2)


@pytest.fixture(params=["auto", "casadi"])
def ctrl_model(request, helpers):
    model, cost = helpers.theorem1_case(HALF)
    return CtTempc(
        model, cost, N=6, QV=20.0, RV=20.0, feedback="deadbeat", backend=request.param
    ), model


def test_injected_failures_run_on_the_candidate(ctrl_model):
    ctrl, model = ctrl_model
    rng = np.random.default_rng(5)
    H, h = np.asarray(model.Y.H), np.asarray(model.Y.h)
    x = np.zeros(2)
    log = []
    for k in range(60):
        if k == 20:
            ctrl.fail_next = 8  # eight consecutive solver failures mid-run
        prev_plan = ctrl.plan
        res = ctrl.step(x, [2.0])
        log.append((res.status, res.fallback))
        if 20 <= k < 28:
            assert (res.status, res.fallback) == ("injected_failure", "candidate")
            assert not res.success and res.w_in_W
            # the applied input is the shifted plan corrected by M_0 w (Theorem 1's candidate)
            expected = prev_plan[1] + ctrl.feedback.M[0] @ res.w + model.u_offset
            assert np.allclose(res.u, expected, atol=1e-12)
            assert res.max_violation <= 1e-7  # the candidate is certified feasible
        else:
            assert res.status == "solved" and res.fallback == "none"
        y = model.output(x, res.u)
        assert np.max(H @ y - h) <= 1e-7  # no constraint violated on the plant
        x = model.next_state(x, res.u, _draw(rng))
    assert log[28] == ("solved", "none")  # the solver takes over again


def test_solver_exception_is_an_outcome(ctrl_model):
    ctrl, model = ctrl_model
    x = np.zeros(2)
    res = ctrl.step(x, [2.0])
    x = model.next_state(x, res.u)

    class Broken:
        def solve(self, *a, **k):
            raise RuntimeError("boom")

        def reset_warm_start(self):
            pass

    good, ctrl._solver = ctrl._solver, Broken()
    res = ctrl.step(x, [2.0])
    assert (res.status, res.fallback) == ("solver_error", "candidate") and "solver" in res.message
    assert "solver_error" in STATUS
    ctrl._solver = good


def _settled(ctrl, model, steps=15):
    x = np.zeros(2)
    for _ in range(steps):
        x = model.next_state(x, ctrl.step(x, [2.0]).u)
    return x


def test_w_outside_W_keeps_the_hard_problem_while_it_is_feasible(ctrl_model):
    """w ∉ W alone is no reason to leave the hard problem (docs/method.md §5)."""
    ctrl, model = ctrl_model
    x = _settled(ctrl, model)
    u = ctrl.step(x, [2.0]).u
    x = model.next_state(x, u, np.array([0.0, -0.3]))  # 15x the bound of W, still feasible
    res = ctrl.step(x, [2.0])
    assert res.w_in_W is False and "outside W" in res.message
    assert not res.hard_infeasible and res.hard_status == "solved"
    assert res.fallback == "none" and res.status == "solved" and res.success
    assert res.max_violation <= 1e-7  # the hard plan is certified


def test_soft_problem_only_when_the_hard_problem_is_infeasible(ctrl_model):
    ctrl, model = ctrl_model
    H, h = np.asarray(model.Y.H), np.asarray(model.Y.h)
    x = _settled(ctrl, model)
    u = ctrl.step(x, [2.0]).u
    x = model.next_state(x, u, np.array([0.4, 0.0]))  # x1 beyond its bound: no hard plan
    assert np.max(H @ model.output(x, u) - h) > 0.0
    res = ctrl.step(x, [2.0])
    assert res.w_in_W is False and res.hard_infeasible and res.hard_status == "infeasible"
    assert res.fallback == "soft" and res.status == "solved" and res.success
    assert "hard problem is infeasible" in res.message
    # the hard problem infeasible and the soft solve failing too: the candidate, no exception
    x = model.next_state(x, res.u, np.array([0.4, 0.0]))
    ctrl.fail_status, ctrl.fail_next = "infeasible", 2
    res = ctrl.step(x, [2.0])
    assert res.hard_infeasible and res.fallback == "candidate"
    assert np.all(np.isfinite(res.u))
    # back inside W: hard solves resume
    for _ in range(4):
        x = model.next_state(x, res.u)
        res = ctrl.step(x, [2.0])
    assert res.w_in_W and not res.hard_infeasible and res.fallback == "none"


def test_a_failed_hard_solve_runs_on_the_candidate_not_the_soft_problem(ctrl_model):
    ctrl, model = ctrl_model
    x = _settled(ctrl, model)
    u = ctrl.step(x, [2.0]).u
    x = model.next_state(x, u, np.array([0.0, -0.3]))
    ctrl.fail_next = 1  # a numerical failure, not infeasibility
    res = ctrl.step(x, [2.0])
    assert res.w_in_W is False and not res.hard_infeasible
    assert (res.status, res.fallback) == ("injected_failure", "candidate")


def test_target_infeasible_is_a_status(helpers):
    import rempc

    # an integrator can only be steady with u = 0, which the input bounds exclude
    Y = rempc.Polytope.box([-1.0, 0.5], [1.0, 1.0])
    model = rempc.LinearModel([[1.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], Y, dt=1.0)
    cost = rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0], 0.0, param=0)], 1)
    ctrl = CtTempc(model, cost, N=4, backend="casadi")
    res = ctrl.step([0.0], [0.5])
    assert res.status == "target_infeasible" and res.fallback == "hold"
    with pytest.raises(rempc.InfeasibleError):
        rempc.steady_target(model, cost, [0.5], backend="casadi")


@pytest.mark.parametrize("k", [2, 3, 5])
def test_zonotope_membership_closed_form_agrees_with_lp(k):
    from scipy.optimize import linprog

    from rempc.controllers._base import _in_zonotope

    rng = np.random.default_rng(k)
    G = rng.normal(size=(3, k))
    for _ in range(40):
        v = G @ rng.uniform(-1.3, 1.3, size=k) if rng.random() < 0.7 else rng.normal(size=3)
        c = np.r_[np.zeros(k), 1.0]
        A_ub = np.block([[np.eye(k), -np.ones((k, 1))], [-np.eye(k), -np.ones((k, 1))]])
        r = linprog(
            c,
            A_ub=A_ub,
            b_ub=np.zeros(2 * k),
            A_eq=np.hstack([G, np.zeros((3, 1))]),
            b_eq=v,
            bounds=[(None, None)] * k + [(0, None)],
            method="highs",
        )
        inside = r.status == 0 and r.x[-1] <= 1.0
        if r.status == 0 and abs(r.x[-1] - 1.0) < 1e-6:
            continue  # on the boundary: either answer is fine
        assert _in_zonotope(v, G, 1e-9) == inside


def test_first_step_failure_holds_the_measured_previous_input(helpers):
    """With no plan yet, a failed first step holds the input applied last: for a slew-augmented
    model that is the ``u_prev`` block of the state, not the operating-point input."""
    model, cost = helpers.theorem1_case(HALF)
    aug = model.augment_slew([0], [2.0])
    ctrl = CtTempc(aug, cost, N=6, QV=20.0, RV=20.0, feedback="deadbeat")
    ctrl.fail_next = 1
    u_prev = np.array([0.3])
    res = ctrl.step(aug.augment_state(np.zeros(model.n), u_prev), [2.0])
    assert res.fallback == "hold"
    np.testing.assert_allclose(res.u, u_prev)


class _Tamper:
    """A solver proxy that hands the controller a real solution with something changed:
    ``status`` replaced, or the first input pushed out of the input bound while the status
    still says "solved" (a plan the certificate must reject)."""

    def __init__(self, solver, *, status=None, push=0.0):
        self._solver, self._status, self._push = solver, status, push
        self.calls = 0

    def __getattr__(self, name):
        return getattr(self._solver, name)

    def solve(self, x, p, xs, us, soft=False):
        from rempc._core import MpcSolution

        sol = self._solver.solve(x, p, xs, us, soft)
        self.calls += 1
        u, xx = np.array(sol.u), np.array(sol.x)
        u[0] += self._push
        return MpcSolution(
            status=self._status or str(sol.status),
            u=u,
            x=xx,
            y=np.array(sol.y),
            cost=sol.cost,
            iterations=sol.iterations,
            max_violation=sol.max_violation,
        )


def _two_steps(ctrl, model, tamper):
    x = np.zeros(2)
    first = ctrl.step(x, [2.0])
    assert first.fallback == "none"
    x = model.next_state(x, first.u, np.array([HALF, -HALF]))
    ctrl._solver = tamper(ctrl._solver)
    return first, ctrl.step(x, [2.0])


def test_a_plan_failing_the_certificate_is_rejected_for_the_candidate(helpers, native):
    model, cost = helpers.theorem1_case(HALF)
    ctrl = CtTempc(model, cost, N=6, QV=20.0, RV=20.0, feedback="deadbeat", backend="native")
    first, res = _two_steps(ctrl, model, lambda s: _Tamper(s, push=5.0))
    assert ctrl._solver.calls == 1  # the hard solve ran and was refused
    assert (res.status, res.fallback) == ("invalid_plan", "candidate")
    assert not res.success and res.w_in_W
    expected = first.u_pred[1] + ctrl.feedback.M[0] @ res.w
    assert np.allclose(res.u, expected, atol=1e-12)  # Theorem 1's candidate, not the plan
    assert res.max_violation <= 1e-7  # the candidate is certified


def test_a_numerical_error_of_the_solver_runs_on_the_candidate(helpers, native):
    model, cost = helpers.theorem1_case(HALF)
    ctrl = CtTempc(model, cost, N=6, QV=20.0, RV=20.0, feedback="deadbeat", backend="native")
    first, res = _two_steps(ctrl, model, lambda s: _Tamper(s, status="numerical_error"))
    assert (res.status, res.fallback) == ("numerical_error", "candidate")
    assert not res.hard_infeasible  # a failure, not infeasibility
    assert np.allclose(res.u, first.u_pred[1] + ctrl.feedback.M[0] @ res.w, atol=1e-12)
