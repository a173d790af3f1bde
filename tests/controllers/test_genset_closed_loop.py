"""Theorem 1 on the genset's linear model (engine reduced model, smoke planes, slew): CT-TEMPC
stays feasible with y in Y under disturbances from W on a random power reference, while TEMPC
violates Y and reports infeasibility (the paper's Fig. 3 finding, on the linear model)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from _fixtures.controllers import genset_kind
from rempc.controllers import CtTempc, Tempc


@pytest.fixture(scope="module")
def genset_pair():
    from _fixtures.genset import genset

    return genset(power_kw=40.0)


def closed_loop(ctrl, model, reference, seed):
    half = np.abs(np.asarray(model.W.generators)).sum(axis=1)
    H, h = np.asarray(model.Y.H), np.asarray(model.Y.h)
    _, xs, _ = ctrl.target_model(reference[:1])
    x = xs + model.x_offset
    rng = np.random.default_rng(seed)
    worst, outcomes = -np.inf, Counter()
    for P in reference:
        res = ctrl.step(x, [P])
        outcomes[(res.status, res.fallback)] += 1
        outcomes["hard_infeasible"] += res.hard_infeasible
        worst = max(
            worst, float(np.max((H @ model.output(x, res.u) - h) / np.maximum(1.0, np.abs(h))))
        )
        w = half * np.where(
            rng.random(model.n) < 0.5,
            rng.choice([-1.0, 1.0], model.n),
            rng.uniform(-1.0, 1.0, model.n),
        )
        x = model.next_state(x, res.u, w)
    return worst, outcomes


def _run(genset_pair, steps, seed):
    from rempc.experiments.reference import random_power_reference

    model, cost = genset_pair
    reference = random_power_reference(steps * model.dt, dt=model.dt, seed=seed)
    robust = closed_loop(CtTempc(model, cost, N=10, QV=10.0, RV=10.0), model, reference, seed)
    nominal = closed_loop(Tempc(model, cost, N=10, QV=10.0, RV=10.0), model, reference, seed)
    return robust, nominal


def test_genset_ct_tempc_feasible_tempc_not(genset_pair, native):
    (worst, outcomes), (worst_t, outcomes_t) = _run(genset_pair, 150, seed=3)
    # never infeasible: every step applies the solver's own certified plan (a plan at the SQP
    # iteration limit is applied only if certified feasible, which is all Theorem 1 needs)
    assert set(outcomes) <= {("solved", "none"), ("max_iterations", "none"), "hard_infeasible"}, (
        outcomes
    )
    assert outcomes["hard_infeasible"] == 0
    assert worst <= 1e-7
    assert worst_t > 1e-3 and outcomes_t["hard_infeasible"] > 0


@pytest.mark.slow
def test_genset_ct_tempc_feasible_long_run(genset_pair, native):
    (worst, outcomes), _ = _run(genset_pair, 1500, seed=4)
    # never infeasible: every step applies the solver's own certified plan (a plan at the SQP
    # iteration limit is applied only if certified feasible, which is all Theorem 1 needs)
    assert set(outcomes) <= {("solved", "none"), ("max_iterations", "none"), "hard_infeasible"}, (
        outcomes
    )
    assert outcomes["hard_infeasible"] == 0
    assert worst <= 1e-7


@pytest.mark.parametrize("cls", [CtTempc, "CtTmpc"])
def test_active_set_and_clarabel_qp_methods_agree(genset_pair, native, cls):
    """The reduced dense active-set QPs (the default) and clarabel's interior point give the
    same closed loop on the genset: every plan certified, the same objective to 2e-5 relative
    + 1e-6. clarabel stops with ~1e-7 dynamics and ~1e-8 output residuals, which are worth up
    to ~1e-6 of objective (its plans look slightly cheaper than the exact optimum, see also
    tests/backends/test_casadi.py against IPOPT); the active-set answers hold every row to
    ~1e-11, and the economic plans differ along the cost's flat directions (e.g. the VGT
    position)."""
    from rempc.controllers import CtTmpc
    from rempc.experiments.reference import random_power_reference

    model, cost = genset_pair
    kw: dict = dict(N=10, QV=10.0, RV=10.0)
    if cls == "CtTmpc":
        cls = CtTmpc
        kw.update(
            Q=np.diag(1.0 / np.maximum(np.abs(model.x_offset), 1.0) ** 2),
            R=np.diag(1.0 / np.maximum(np.abs(model.u_offset), 1.0) ** 2),
        )
    fast = cls(model, cost, qp_method="active_set", **kw)
    ipm = cls(model, cost, qp_method="clarabel", **kw)
    reference = random_power_reference(6.0, dt=model.dt, seed=3)
    _, xs, _ = fast.target_model(reference[:1])
    xa = xb = xs + model.x_offset
    rng = np.random.default_rng(3)
    G = np.asarray(model.W.generators, float).reshape(model.n, -1)
    c = np.asarray(model.W.center, float)
    for P in reference:
        # each controller runs its own plant (its measured w is then its own), same draws
        a, b = fast.step(xa, [P]), ipm.step(xb, [P])
        assert (a.status, a.fallback) == ("solved", "none"), a
        assert (b.status, b.fallback) == ("solved", "none"), b
        assert a.max_violation <= 1e-8
        assert abs(a.cost - b.cost) <= 2e-5 * abs(b.cost) + 1e-6, (a.cost, b.cost)
        w = c + G @ rng.uniform(-1.0, 1.0, G.shape[1])
        xa, xb = model.next_state(xa, a.u, w), model.next_state(xb, b.u, w)


def test_qp_method_is_validated(genset_pair):
    import rempc

    model, cost = genset_pair
    with pytest.raises(rempc.InvalidArgumentError, match="qp_method"):
        CtTempc(model, cost, N=5, qp_method="simplex")


@pytest.mark.parametrize("name", ["CtTempc", "CtTmpc", "Tempc", "CtEmpc", "CtEmpcD", "CtTempcH"])
def test_structured_and_dense_qp_methods_agree(genset_pair, native, name):
    """The stage-wise (Riccati) active-set QPs and the dense reduced ones on every controller
    kind in closed loop (N = 6, where both apply, the SQP run to 1e-11): the same status and
    fallback at every step, every QP solved by the stage form itself (no clarabel), plans
    held to rounding level. CT-TMPC (a strictly convex QP) gives the same plan to 1e-9 and
    the same cost to 1e-9, or, where the plan sits on the kink of the L1 offset cost, to that
    cost's Lipschitz bound on the plans' difference (see below). The economic
    kinds agree in cost to 1e-7 at the median step; single steps may
    differ by up to 1e-4: the cost with products is non-convex and the two exact QP paths,
    which differ at rounding level (the dense one holds rows to ~1e-10, the stage form to
    ~1e-12), can lead the SQP into different local minima (docs/benchmarks.md, local
    optima). The QPs themselves agree to 1e-9 (rust/core/src/qp/structured/tests.rs)."""
    from rempc.experiments.reference import random_power_reference

    model, cost = genset_pair
    kw: dict = dict(N=6, tol=1e-11, max_iter=200)
    dense = genset_kind(name, model, cost, qp_method="dense", **kw)
    staged = genset_kind(name, model, cost, qp_method="structured", **kw)
    reference = random_power_reference(3.0, dt=model.dt, seed=5)
    _, xs, _ = dense.target_model(reference[:1])
    x = xs + model.x_offset
    rng = np.random.default_rng(5)
    G = np.asarray(model.W.generators, float).reshape(model.n, -1)
    c = np.asarray(model.W.center, float)
    gaps = []
    for k, P in enumerate(reference):
        a, b = dense.step(x, [P]), staged.step(x, [P])
        assert (a.status, a.fallback) == (b.status, b.fallback), (a, b)
        if a.fallback == "none" and a.status == "solved":
            assert b.extra.get("clarabel_qps", 0) == 0, b.extra
            assert b.max_violation <= 1e-9
            gaps.append(abs(a.cost - b.cost) / (1.0 + abs(a.cost)))
            if name == "CtTmpc":
                np.testing.assert_allclose(b.u_pred, a.u_pred, rtol=1e-9, atol=1e-9)
                np.testing.assert_allclose(b.x_pred, a.x_pred, rtol=1e-9, atol=1e-9)
                # The offset cost ‖QV (x_a − x*_s)‖₁ + ‖RV (u_a − u*_s)‖₁ is Lipschitz in the
                # plan, with x_a = x_N and u_a = u_{N−1}: where both plans sit on its kink
                # (the first step starts at the target, x_a = x*_s, a degenerate vertex) the
                # cost is the L1 norm of the rounding of the steady-state rows and the two
                # costs differ by up to that bound (2e-8 on an Intel Xeon, the plans 1e-12
                # apart relative to |x| ~ 1e4); elsewhere they agree to 1e-9.
                kink = (
                    np.abs(dense.QV @ (a.x_pred[-1] - b.x_pred[-1])).sum()
                    + np.abs(dense.RV @ (a.u_pred[-1] - b.u_pred[-1])).sum()
                )
                assert abs(a.cost - b.cost) <= 1e-9 * (1.0 + abs(a.cost)) + kink, (
                    k,
                    a.cost,
                    b.cost,
                    kink,
                )
        x = model.next_state(x, a.u, c + G @ rng.uniform(-1.0, 1.0, G.shape[1]))
    assert len(gaps) >= len(reference) // 2
    assert np.median(gaps) <= 1e-7 and max(gaps) <= 1e-4, (np.median(gaps), max(gaps))
