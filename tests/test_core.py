"""Round trips through the native cost and MPC bindings (rempc._core)."""

from __future__ import annotations

import numpy as np
import pytest

import rempc
from rempc import _core


def test_product_residual_round_trip() -> None:
    a1 = np.array([1.0, 0.0, 2.0])
    a2 = np.array([0.0, 3.0, -1.0])
    r = _core.QuadraticResidual.product(a1, 0.5, a2, -1.0, param=0, weight=2.0)
    z = np.array([0.3, -0.2, 0.7])
    p = np.array([0.25])
    direct = (a1 @ z + 0.5) * (a2 @ z - 1.0) - 0.25
    assert r.value(z, p) == pytest.approx(direct, rel=1e-14)
    assert r.Q.shape == (3, 3)
    np.testing.assert_allclose(r.Q, r.Q.T)
    assert r.q.shape == (3,)
    assert (r.param, r.weight, r.dim) == (0, 2.0, 3)
    cost = _core.ResidualCost([r, _core.QuadraticResidual.affine(a1, 1.0)], 1)
    assert len(cost) == 2 and cost.dim == 3 and cost.n_params == 1
    res = cost.residuals(z, p)
    assert res.shape == (2,)
    assert cost.value(z, p) == pytest.approx(2.0 * res[0] ** 2 + res[1] ** 2, rel=1e-14)
    jac = cost.jacobian(z, p)
    assert jac.shape == (2, 3)
    np.testing.assert_allclose(jac[1], a1)
    S = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    s0 = np.array([0.1, 0.2, 0.3])
    zeta = np.array([0.4, -0.5])
    composed = cost.compose_affine(S, s0)
    assert composed.dim == 2
    assert composed.value(zeta, p) == pytest.approx(cost.value(S @ zeta + s0, p), rel=1e-12)
    # lists are accepted as arrays
    assert _core.QuadraticResidual([[1.0]], [0.0], 2.0).value([3.0], []) == pytest.approx(11.0)


def test_cost_bad_input_raises_dimension_error() -> None:
    with pytest.raises(rempc.DimensionError):
        _core.QuadraticResidual(np.eye(2), np.zeros(3), 0.0)
    with pytest.raises(rempc.DimensionError):
        _core.QuadraticResidual(np.zeros(2), np.zeros(2), 0.0)  # 1-D Q
    r = _core.QuadraticResidual.affine(np.ones(2), 0.0, param=0)
    with pytest.raises(rempc.DimensionError):
        r.value(np.zeros(3), np.zeros(1))
    with pytest.raises(rempc.InvalidArgumentError):
        _core.ResidualCost([r], 0)  # param index out of range
    with pytest.raises(rempc.InvalidArgumentError):
        _core.QuadraticResidual.affine(np.ones(2), 0.0, weight=-1.0)
    cost = _core.ResidualCost([r], 1)
    with pytest.raises(rempc.DimensionError):
        cost.jacobian(np.array([np.nan, 0.0]), np.zeros(1))


def _genset() -> dict[str, np.ndarray]:
    A = np.array([[0.949, 3.5e-4, -0.054], [15.9, 0.789, 19.6], [0.0, 0.0, 0.368]])
    B = np.array([[94.0, -0.162, -0.033], [2797.0, -1.39, 12.2], [0.0, 0.0, 0.632]])
    C = np.zeros((5, 3))
    C[0, 0] = C[1, 1] = 1.0
    D = np.zeros((5, 3))
    D[2, 0] = D[3, 1] = D[4, 2] = 1.0
    lo = np.array([157.0 - 170.0, 5236.0 - 10000.0, 0.35 - 0.6, -200.0, -10.0])
    hi = np.array([262.0 - 170.0, 14661.0 - 10000.0, 1.0 - 0.6, 200.0, 10.0])
    H = np.vstack([np.eye(5), -np.eye(5)])
    return {"A": A, "B": B, "C": C, "D": D, "H": H, "h": np.concatenate([hi, -lo])}


def _genset_cost() -> _core.ResidualCost:
    a1 = np.zeros(6)
    a1[0] = 1e-3
    a2 = np.zeros(6)
    a2[0], a2[3] = -0.3, 330.0
    af = np.zeros(6)
    af[0], af[3] = 1.5e-3, 0.4
    power = _core.QuadraticResidual.product(a1, 0.17, a2, 200.0, param=0)
    fuel = _core.QuadraticResidual.affine(af, 0.25)
    return _core.ResidualCost([power, fuel], 1)


def test_mpc_solver_round_trip() -> None:
    g = _genset()
    cost = _genset_cost()
    target = _core.SteadyTargetSolver(g["A"], g["B"], g["C"], g["D"], g["H"], cost)
    t = target.solve(g["h"], np.array([35.0]))
    assert t.status == "solved"
    assert t.x.shape == (3,) and t.u.shape == (3,)
    np.testing.assert_allclose(g["A"] @ t.x + g["B"] @ t.u, t.x, atol=1e-7)
    N = 10
    solver = _core.MpcSolver(
        g["A"], g["B"], g["C"], g["D"], g["H"], N,
        stage_cost="economic_shifted", terminal="steady", economic=cost,
        QV=np.diag([0.5, 1e-3, 0.1]), RV=np.diag([10.0, 0.05, 0.1]),
    )
    assert solver.N == N
    solver.set_offsets(np.tile(g["h"], (N, 1)), g["h"])
    x0 = np.array([5.0, 300.0, 1.0])
    res = solver.solve(x0, np.array([38.0]), t.x, t.u)
    assert isinstance(res, _core.MpcSolution) and isinstance(t, _core.TargetSolution)
    assert res.status == "solved"
    assert res.u.shape == (N, 3) and res.x.shape == (N + 1, 3) and res.y.shape == (N, 5)
    np.testing.assert_allclose(res.x[0], x0)
    for j in range(N):
        np.testing.assert_allclose(
            res.x[j + 1], g["A"] @ res.x[j] + g["B"] @ res.u[j], atol=1e-6
        )
        assert np.all(g["H"] @ res.y[j] <= g["h"] + 1e-6)
    assert res.max_violation < 1e-6 and res.soft_slack == 0.0
    assert res.iterations >= 1 and res.qp_iterations >= 1 and res.solve_time_s > 0
    tracking = _core.MpcSolver(
        g["A"], g["B"], g["C"], g["D"], g["H"], N, stage_cost="tracking", terminal="steady",
        Q=np.diag([1e-2, 1e-6, 1e-2]), R=np.diag([10.0, 1e-4, 1e-2]),
    )
    tracking.set_offsets(np.tile(g["h"], (N, 1)), g["h"])
    tr = tracking.solve(x0, np.zeros(0), t.x, t.u)
    assert tr.status == "solved" and tr.iterations == 1
    # a state far outside Y: infeasible as a status, soft mode recovers
    bad = np.array([-20.0, 0.0, 0.0])
    assert solver.solve(bad, np.array([30.0]), t.x, t.u).status == "infeasible"
    soft = solver.solve(bad, np.array([30.0]), t.x, t.u, soft=True)
    assert soft.status == "solved" and soft.soft_slack > 0
    solver.reset_warm_start()


def test_mpc_solver_bad_input() -> None:
    g = _genset()
    cost = _genset_cost()
    with pytest.raises(rempc.DimensionError):
        _core.MpcSolver(g["A"][:2], g["B"], g["C"], g["D"], g["H"], 5,
                        stage_cost="economic", terminal="free", economic=cost)
    with pytest.raises(rempc.InvalidArgumentError):
        _core.MpcSolver(g["A"], g["B"], g["C"], g["D"], g["H"], 5,
                        stage_cost="nonsense", terminal="free", economic=cost)
    with pytest.raises(rempc.InvalidArgumentError):
        _core.MpcSolver(g["A"], g["B"], g["C"], g["D"], g["H"], 5,
                        stage_cost="economic", terminal="free")  # no economic cost
    with pytest.raises(rempc.InvalidArgumentError, match="qp_method"):
        _core.MpcSolver(g["A"], g["B"], g["C"], g["D"], g["H"], 5, stage_cost="economic",
                        terminal="free", economic=cost, qp_method="simplex")
    solver = _core.MpcSolver(g["A"], g["B"], g["C"], g["D"], g["H"], 5,
                             stage_cost="economic", terminal="free", economic=cost)
    with pytest.raises(rempc.DimensionError):
        solver.set_offsets(np.tile(g["h"], (4, 1)), g["h"])
    solver.set_offsets(np.tile(g["h"], (5, 1)), g["h"])
    with pytest.raises(rempc.DimensionError):
        solver.solve(np.zeros(2), np.array([30.0]), np.zeros(3), np.zeros(3))
    with pytest.raises(rempc.DimensionError):
        solver.solve(np.zeros(3), np.array([30.0, 1.0]), np.zeros(3), np.zeros(3))
    target = _core.SteadyTargetSolver(g["A"], g["B"], g["C"], g["D"], g["H"], cost)
    with pytest.raises(rempc.DimensionError):
        target.solve(g["h"][:3], np.array([30.0]))


def test_solution_types_are_built_and_validated() -> None:
    """The result classes the CasADi backend builds: typed, frozen, validated."""
    u, x, y = np.zeros((3, 2)), np.ones((4, 1)), np.zeros((3, 5))
    sol = _core.MpcSolution(status="solved", u=u, x=x, y=y, cost=1.5, iterations=7,
                            max_violation=0.0)
    assert (sol.status, sol.cost, sol.iterations, sol.qp_iterations) == ("solved", 1.5, 7, 0)
    assert sol.u.shape == (3, 2) and sol.x.shape == (4, 1) and sol.y.shape == (3, 5)
    assert sol.solve_time_s == 0.0 and sol.soft_slack == 0.0 and "solved" in repr(sol)
    with pytest.raises(AttributeError):
        sol.cost = 2.0
    with pytest.raises(rempc.InvalidArgumentError, match="status"):
        _core.MpcSolution(status="optimal", u=u, x=x, y=y, cost=0.0, iterations=0,
                          max_violation=0.0)
    with pytest.raises(rempc.DimensionError, match="x"):
        _core.MpcSolution(status="solved", u=u, x=x[:3], y=y, cost=0.0, iterations=0,
                          max_violation=0.0)
    t = _core.TargetSolution(status="infeasible", x=[1.0, 2.0], u=[3.0], cost=0.5,
                             iterations=2)
    assert (t.status, t.x.tolist(), t.u.tolist(), t.cost, t.iterations) == (
        "infeasible", [1.0, 2.0], [3.0], 0.5, 2)


_STEP_FIELDS = ("status", "fallback", "hard_status", "u_pred", "x_pred", "y_pred", "cost",
                "x_target", "u_target", "iterations", "solve_time_s", "w", "w_in_W",
                "certificate", "last_solve", "injected")


def test_horizon_step_returns_a_typed_outcome(helpers, native) -> None:
    """``HorizonStep.step`` returns a ``StepOutcome`` whose attributes are, in order, what it
    unpacks into (the former 16-tuple)."""
    from rempc.controllers import CtTempc

    model, cost = helpers.random_instance(1)
    ctrl = CtTempc(model, cost, N=5)
    hs = ctrl._native
    assert isinstance(hs, _core.HorizonStep)
    x = np.zeros(model.n)
    for k in range(2):   # the second step has a recovered w
        out = hs.step(x, np.array([0.5]))
        assert type(out) is _core.StepOutcome and len(out) == len(_STEP_FIELDS)
        for name, item in zip(_STEP_FIELDS, out, strict=True):
            attr = getattr(out, name)
            if isinstance(attr, np.ndarray):
                np.testing.assert_array_equal(attr, item)
            else:
                assert attr == item, name
        assert out.status == "solved" and out.fallback == "none"
        assert (out.w is None) == (k == 0)
        x = out.x_pred[1] - model.x_offset
