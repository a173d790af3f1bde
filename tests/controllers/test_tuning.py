"""Offline CT-TMPC tuning: never worse than the start, recorded and reloaded without retuning."""

from __future__ import annotations

import numpy as np

from rempc.controllers import CtTmpc
from rempc.tuning import (
    TuningResult,
    cholesky_params,
    closed_loop_cost,
    tune_tracking_weights,
    weights_from_params,
)


def test_cholesky_parametrisation_roundtrip():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, 3))
    Q = A @ A.T + np.eye(3)
    R = np.array([[2.0]])
    Q2, R2 = weights_from_params(cholesky_params(Q, R), 3, 1)
    assert np.allclose(Q, Q2, atol=1e-8) and np.allclose(R, R2, atol=1e-8)
    Qr, _ = weights_from_params(rng.normal(size=7), 3, 1)       # any parameters: PD
    assert np.linalg.eigvalsh(Qr).min() > 0


def test_tuning_improves_and_records(helpers, tmp_path):
    model, cost = helpers.theorem1_case(nominal=True)
    reference = np.repeat([0.5, -0.5, 0.8], 8)
    path = tmp_path / "tuned.json"
    res = tune_tracking_weights(model, cost, reference, N=6, QV=20.0, RV=20.0, maxiter=15,
                                path=path)
    assert res.cost <= res.initial_cost and res.n_evaluations > 1
    # the recorded weights reproduce the recorded cost
    Q, R = res.weights()
    ctrl = CtTmpc(model, cost, N=6, QV=20.0, RV=20.0, Q=Q, R=R)
    total, _ = closed_loop_cost(ctrl, reference)
    assert np.isclose(total, res.cost, rtol=1e-6)
    # a second call loads the record instead of retuning
    again = tune_tracking_weights(model, cost, reference, path=path)
    assert again == TuningResult.load(path) and again.Q == res.Q


def test_saved_result_creates_its_folder_and_round_trips(tmp_path):
    from rempc.tuning import TuningResult

    res = TuningResult(Q=[[1.0]], R=[[2.0]], cost=1.0, initial_cost=2.0, method="Nelder-Mead",
                       n_evaluations=3, elapsed_s=0.1, settings={"N": 5})
    path = tmp_path / "not" / "there" / "weights.json"
    res.save(path)
    assert TuningResult.load(path) == res


def test_closed_loop_cost_needs_an_admissible_start():
    """Without x0 the loop starts at the target of the first reference; an empty Z_s is an
    InfeasibleError naming x0, not a loop started from NaN."""
    import pytest

    import rempc
    from rempc.tuning import closed_loop_cost

    # an integrator is steady only with u = 0, which the input bounds exclude
    Y = rempc.Polytope.box([-1.0, 0.5], [1.0, 1.0])
    model = rempc.LinearModel([[1.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [1.0]], Y, dt=1.0)
    cost = rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0], 0.0, param=0)], 1)
    ctrl = CtTmpc(model, cost, N=4, Q=[[1.0]], R=[[1.0]])
    with pytest.raises(rempc.InfeasibleError, match="x0"):
        closed_loop_cost(ctrl, [0.5, 0.5])
