"""The benchmark's hand-built QP is the identical CT-TMPC problem (same optimum as rempc)."""

from __future__ import annotations

import numpy as np
import pytest

from rempc.controllers import CtTmpc


@pytest.mark.parametrize("seed", [0, 3])
def test_tracking_qp_matches_the_controller(helpers, seed):
    pytest.importorskip("clarabel")
    from rempc.bench.mpc import ClarabelQP

    model, cost = helpers.random_instance(seed)
    ctrl = CtTmpc(model, cost, N=6, QV=5.0, RV=5.0, Q=2.0, R=0.5)
    qp = ClarabelQP(ctrl)
    rng = np.random.default_rng(seed)
    _, xs, us = ctrl.target_model([1.0])
    for _ in range(3):
        x = xs + rng.normal(scale=0.3, size=model.n)
        res = ctrl.step(x, [1.0])
        assert res.status == "solved"
        U, _ = qp.solve(x, xs, us)
        X, _ = ctrl.simulate_plan(x, U)
        j_qp = ctrl.objective(X, U, xs, us, np.array([1.0]))
        j = ctrl.objective(res.x_pred, res.u_pred, xs, us, np.array([1.0]))
        assert max(ctrl.certify(X, U, xs).values()) <= 1e-6
        assert abs(j_qp - j) <= 1e-6 * max(1.0, abs(j))
        ctrl.reset()


def test_the_measured_step_bench_times_all_three_paths():
    from _fixtures.genset import genset
    from rempc.bench.mpc import measured

    model, cost = genset()
    rows = measured(model, cost, np.array([40.0] * 4 + [45.0] * 4), seed=0)
    assert [r["name"].split(" ")[0] for r in rows] == ["step_measured", "observer", "ctrl.step"]
    for r in rows:
        assert 0.0 < r["step"]["median"] <= r["step"]["max"]
