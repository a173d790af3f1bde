"""Beyond the paper on the genset, on shortened runs: CT-TEMPC with the offset-free observer
against the paper's CT-TEMPC (W on the residual, the comparison, its figure and report)."""

from __future__ import annotations

import json
import math
from dataclasses import asdict

import numpy as np
import pytest

from rempc.experiments import offset_free
from rempc.experiments.paper import PaperSettings, _jsonable, genset_setup, run_one

# one identification round of two 8 s runs, 20 s comparisons on two references
SMOKE = PaperSettings(quick=True, seed=3, ident_rounds=1, ident_runs=2, ident_duration_s=8.0,
                      run_duration_s=20.0, n_seeds=2).resolved()
SEEDS = [4, 5]
#: A W of the paper's identification (the recorded full run's box, rad/s, rad/s, %).
PAPER_W = (np.array([-0.717, -345.5, -0.018]), np.array([0.0882, 136.5, 0.0159]))


@pytest.fixture(scope="module")
def comparison():
    sd = asdict(SMOKE)
    runs = {}
    for sd_ in SEEDS:
        name = "CT-TEMPC" if sd_ == SEEDS[0] else f"CT-TEMPC seed={sd_}"
        runs[name] = run_one("CT-TEMPC", sd, *PAPER_W, "random", sd_, name=name)
    res, logs = offset_free.compare_offset_free(SMOKE, runs, PAPER_W, SEEDS, workers=1)
    return runs, res, logs


def test_the_offset_free_controller_removes_the_steady_power_error(comparison):
    _, res, logs = comparison
    for sd_, row in res["by_seed"].items():
        assert row["offset_free"]["steady_error_kw"] < 0.5 * row["paper"]["steady_error_kw"], sd_
        assert row["offset_free"]["violation_steps"] == 0, sd_
        assert row["cost_ratio"] < 1.0, sd_
    # its W is the residual's: narrower in engine speed than the paper's
    assert res["engine_speed_width_rpm"]["ratio"] < 1.0
    log = logs["CT-TEMPC offset-free"]
    assert np.all(np.isfinite(log["w"]))
    assert set(res["aims"]) == {"steady_error_le_0.05_kw", "w_speed_width_le_half",
                                "lower_cumulative_cost_every_seed", "zero_violations"}


def test_results_are_json_and_the_report_states_every_aim(comparison):
    _, res, _ = comparison
    text = json.dumps(_jsonable(res))
    back = json.loads(text)
    assert set(back["by_seed"]) == {str(s) for s in SEEDS}
    lines = "\n".join(offset_free.report_lines({"offset_free": back}))
    assert "Beyond the paper" in lines
    for aim in ("≤ 0.05 kW", "half as wide", "lower cumulative cost", "0 plant violations"):
        assert aim in lines
    assert offset_free.report_lines({}) == []


def test_the_figure_draws_both_ws_and_both_controllers(comparison, tmp_path):
    runs, res, logs = comparison
    samples = np.vstack([runs[k]["w"] for k in runs])
    fig = offset_free.figure(None, res, logs, runs, samples)
    ax1, ax2, ax3 = fig.axes[:3]
    assert len(ax1.lines) == 4                      # two boxes, two bounds each
    labels = [ln.get_label() for ln in ax2.lines]
    assert "CT-TEMPC (the paper's)" in labels and "CT-TEMPC, offset-free observer" in labels
    assert len(ax3.patches) == 2 * len(SEEDS)
    offset_free.figure(tmp_path / "fig6.png", res, logs, runs, samples)
    assert (tmp_path / "fig6.png").read_bytes()[:4] == b"\x89PNG"


def test_the_observer_matches_the_controller_model():
    setup = genset_setup(SMOKE.op_kw, SMOKE.psi)
    ctrl = offset_free.make_offset_free_controller(setup, *PAPER_W, settings=SMOKE)
    assert ctrl.observer.n == setup.model.n and ctrl.observer.n_d == 3
    assert math.isclose(ctrl.b_tau, float(setup.model.B[0, 1]))
    with pytest.raises(Exception, match="b_tau"):
        offset_free.CorrectedRequest(ctrl.controller, 0.0)


def test_the_residual_mode_records_the_controllers_residual():
    """W's samples in residual mode are x̂_{k+1} − (A x̂_k + B u_k + B_d d̂_k)."""
    from rempc.experiments.closed_loop import simulate_closed_loop
    from rempc.experiments.paper import initial_state
    from rempc.experiments.reference import random_power_reference

    setup = genset_setup(SMOKE.op_kw, SMOKE.psi)
    ctrl = offset_free.make_offset_free_controller(setup, *PAPER_W, settings=SMOKE)
    p = random_power_reference(3.0, seed=4, start_kw=20.0)
    x0, u0 = initial_state(setup, float(p[0]))
    res = simulate_closed_loop(ctrl, setup.genset, setup.reduced, p, psi=SMOKE.psi, x0=x0,
                               u_prev0=u0, seed=1)
    m = ctrl.model
    X = res.info["x_hat"] - m.x_offset
    D = res.info["d_hat"]
    U = res.u - m.u_offset
    B_d = ctrl.observer.B_d
    resid = X[1:] - (X[:-1] @ m.A.T + U[:-1] @ m.B.T + D[:-1] @ B_d.T)
    np.testing.assert_allclose(res.w, resid[:, :m.n_physical], rtol=1e-9, atol=1e-9)
    assert res.w.shape == (len(p) - 1, 3)
    # and the estimation error is the plant's reduced state less the estimate
    assert np.all(np.isfinite(res.info["estimation_error"]))
