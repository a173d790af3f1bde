"""Offline CT-TMPC tuning: the Cholesky parametrisations, convergence on a small case, the
record (history, convergence flag, old files)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import rempc
from rempc.controllers import CtTmpc
from rempc.tuning import (
    PARAMETRISATIONS,
    CholeskyWeights,
    TuningResult,
    closed_loop_cost,
    tune_tracking_weights,
)


# ---------------------------------------------------------------- parametrisation
@pytest.mark.parametrize("kind", PARAMETRISATIONS)
def test_parameters_round_trip_and_give_positive_definite_weights(kind):
    rng = np.random.default_rng(0)
    cw = CholeskyWeights(n=5, m=2, n_physical=3, x_range=[2.0, 30.0, 0.5], u_range=[1.0, 7.0],
                         kind=kind)
    assert cw.size == {"physical": 6 + 3, "full": 15 + 3, "scales": 3 + 2}[kind]
    assert len(cw.names()) == len(cw.bounds()) == cw.size
    for _ in range(5):
        theta = rng.normal(size=cw.size)
        Q, R = cw.weights(theta)
        assert np.allclose(Q, Q.T) and np.allclose(R, R.T)
        assert np.linalg.eigvalsh(Q).min() > 0 and np.linalg.eigvalsh(R).min() > 0
        assert np.allclose(cw.params(Q, R), theta, atol=1e-8)
        if kind != "full":   # the previous-input block carries only the floor
            assert np.allclose(Q[3:, :], 1e-9 * np.eye(5)[3:, :])


def test_zero_parameters_are_the_bryson_diagonal():
    cw = CholeskyWeights(n=4, m=1, n_physical=3, x_range=[2.0, 10.0, 0.5], u_range=[4.0])
    Q, R = cw.weights(np.zeros(cw.size))
    assert np.allclose(np.diag(Q)[:3], [1 / 4, 1 / 100, 4.0]) and np.allclose(R, [[1 / 16]])
    assert np.allclose(Q - np.diag(np.diag(Q)), 0.0)


def test_parametrisation_rejects_bad_input():
    with pytest.raises(rempc.InvalidArgumentError, match="kind"):
        CholeskyWeights(2, 1, kind="lower")
    with pytest.raises(rempc.DimensionError, match="x_range"):
        CholeskyWeights(2, 1, x_range=[1.0])
    with pytest.raises(rempc.InvalidArgumentError, match="u_range"):
        CholeskyWeights(2, 1, u_range=[-1.0])
    cw = CholeskyWeights(2, 1)
    with pytest.raises(rempc.DimensionError, match="theta"):
        cw.weights(np.zeros(cw.size + 1))
    with pytest.raises(rempc.InvalidArgumentError, match="positive definite"):
        cw.params(-np.eye(2), np.eye(1))


# ---------------------------------------------------------------- convergence
def _small_case():
    """Two states, one input, economic cost (x1 − p)² + 3 u²: fast tracking of x1 costs
    input, slow tracking costs error, so the best weights are a trade-off."""
    A = np.array([[0.9, 0.2], [0.0, 0.8]])
    B = np.array([[0.0], [0.5]])
    C = np.vstack([np.eye(2), np.zeros((1, 2))])
    D = np.array([[0.0], [0.0], [1.0]])
    Y = rempc.Polytope.box(-np.ones(3), np.ones(3))
    model = rempc.LinearModel(A, B, C, D, Y, dt=0.1)
    cost = rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0, 0.0, 0.0], 0.0, param=0),
                               rempc.QuadraticResidual.affine([0.0, 0.0, 1.0], 0.0, weight=3.0)],
                              n_params=1)
    return model, cost, np.repeat([0.5, -0.5, 0.8], 8)


def test_tuning_converges_on_a_small_case_and_records_its_history(tmp_path):
    model, cost, reference = _small_case()
    path = tmp_path / "tuned.json"
    results = {}
    for method in ("Powell", "Nelder-Mead"):
        results[method] = res = tune_tracking_weights(
            model, cost, reference, N=6, QV=20.0, RV=20.0, parametrisation="scales",
            method=method, xtol=1e-2, ftol=1e-3, max_evaluations=2000, path=path)
        assert res.converged is True, res.message
        assert res.n_evaluations < 2000 and res.plant == "linear model"
        assert res.cost < 0.5 * res.initial_cost          # the Bryson start is far off here
        hist = res.history["cost"]
        assert len(hist) == res.n_evaluations and hist[0] == res.initial_cost
        assert min(hist) == res.cost
        best = res.history["best_cost"]
        assert res.n_iterations - 1 <= len(best) <= res.n_iterations   # NM: last one unreported
        assert np.all(np.diff(best) <= 0)
        assert TuningResult.load(path) == res
    # two different searches find the same optimal cost
    assert np.isclose(results["Powell"].cost, results["Nelder-Mead"].cost, rtol=1e-3)
    res = results["Powell"]
    # the recorded weights reproduce the recorded cost
    Q, R = res.weights()
    ctrl = CtTmpc(model, cost, N=6, QV=20.0, RV=20.0, Q=Q, R=R)
    total, _ = closed_loop_cost(ctrl, reference)
    assert np.isclose(total, res.cost, rtol=1e-9)
    # a local minimum: no single parameter moved by ten tolerances does better
    cw = CholeskyWeights(model.n, model.m, kind="scales")
    theta = np.asarray(res.parametrisation["theta"])
    for i in range(cw.size):
        for h in (-0.1, 0.1):
            ctrl.set_tracking_weights(*cw.weights(theta + h * np.eye(cw.size)[i]))
            assert closed_loop_cost(ctrl, reference)[0] >= res.cost * (1 - 1e-3)


def test_a_staged_search_starts_each_stage_from_the_last_and_reports_each():
    model, cost, reference = _small_case()
    one = tune_tracking_weights(model, cost, reference, N=6, QV=20.0, RV=20.0,
                                parametrisation="scales", xtol=1e-2, ftol=1e-3)
    two = tune_tracking_weights(model, cost, reference, N=6, QV=20.0, RV=20.0,
                                parametrisation=("scales", "physical"), xtol=1e-2, ftol=1e-3)
    st = two.history["stages"]
    assert [s["kind"] for s in st] == ["scales", "physical"] and two.converged is True
    assert sum(s["evaluations"] for s in st) + 1 == two.n_evaluations
    assert st[0]["cost"] == one.cost and st[1]["initial_cost"] == one.cost
    assert two.cost <= one.cost and two.parametrisation["stages"] == ["scales", "physical"]
    # the second stage started from the first one's weights
    first_of_second = two.history["cost"][one.n_evaluations]
    assert np.isclose(first_of_second, one.cost, rtol=1e-12)
    with pytest.raises(rempc.InvalidArgumentError, match="parametrisation"):
        tune_tracking_weights(model, cost, reference, parametrisation=("scales", "diag"))


def test_an_evaluation_cap_is_reported_as_not_converged():
    model, cost, reference = _small_case()
    res = tune_tracking_weights(model, cost, reference, N=6, QV=20.0, RV=20.0,
                                parametrisation="physical", max_evaluations=6)
    assert res.converged is False and "evaluations" in res.message
    assert res.cost <= res.initial_cost


def test_another_plant_is_used_and_recorded():
    model, cost, reference = _small_case()
    calls = []

    def plant(ctrl, ref):
        calls.append(1)
        return closed_loop_cost(ctrl, ref)[0] if len(calls) % 2 else float("nan")

    plant.name = "odd plant"  # type: ignore[attr-defined]
    res = tune_tracking_weights(model, cost, reference, N=6, QV=20.0, RV=20.0,
                                parametrisation="scales", plant=plant, max_evaluations=10)
    assert res.plant == "odd plant" and len(calls) == res.n_evaluations
    assert max(res.history["cost"]) == 1e12      # a failed closed loop is a finite penalty


def test_tuning_rejects_bad_options():
    model, cost, reference = _small_case()
    with pytest.raises(rempc.InvalidArgumentError, match="method"):
        tune_tracking_weights(model, cost, reference, method="BFGS")
    with pytest.raises(rempc.InvalidArgumentError, match="ftol"):
        tune_tracking_weights(model, cost, reference, ftol=0.0)


# ---------------------------------------------------------------- the record
def test_record_round_trips_and_old_records_load(tmp_path):
    res = TuningResult(Q=[[1.0]], R=[[2.0]], cost=1.0, initial_cost=2.0, method="Powell",
                       n_evaluations=3, elapsed_s=0.1, settings={"N": 5}, converged=True,
                       message="ok", n_iterations=1, tolerance={"ftol": 1e-4},
                       plant="linear model", history={"cost": [2.0, 1.5, 1.0],
                                                      "best_cost": [1.0]})
    path = tmp_path / "not" / "there" / "weights.json"
    res.save(path)
    assert TuningResult.load(path) == res
    # a record from before the convergence fields
    old = {"Q": [[1.0]], "R": [[2.0]], "cost": 1.0, "initial_cost": 2.0,
           "method": "Nelder-Mead", "n_evaluations": 3, "elapsed_s": 0.1, "settings": {}}
    (tmp_path / "old.json").write_text(json.dumps(old))
    loaded = TuningResult.load(tmp_path / "old.json")
    assert loaded.converged is None and loaded.history == {}
    (tmp_path / "bad.json").write_text(json.dumps({**old, "Qx": 1}))
    with pytest.raises(rempc.InvalidArgumentError, match="Qx"):
        TuningResult.load(tmp_path / "bad.json")
