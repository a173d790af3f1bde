"""The paper reproduction end to end, on shortened runs: outputs, qualitative claims, seeds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rempc.experiments.paper import (
    CONTROLLER_KINDS,
    PLANT_TUNING_FILE,
    PaperSettings,
    reproduce,
)

# Shortened further than --quick so that the suite stays fast: one identification round of two
# 6 s runs, 15 s comparison runs on two references, the Fig. 2 step at 10 s seen for 2 s.
SMOKE = PaperSettings(quick=True, seed=3, ident_rounds=1, ident_runs=2, ident_duration_s=6.0,
                      run_duration_s=15.0, fig2_duration_s=12.0, n_seeds=2,
                      fig2_horizons=(5, 10))

KEYS = {"cost_ratio_ct_tempc_vs_ct_tmpc", "tempc_failure_time_s", "ct_empc_steady_error_kw",
        "ct_empc_d_infeasible_n10", "w_bounds", "w_coverage", "violations", "solve_time_ms",
        "seed", "quick", "cost_ratio_by_seed", "cost_ratio_vs_plant_tuned_tmpc",
        "hard_infeasible_steps", "w_outside_steps", "tempc_first_violation_time_s",
        "tempc_by_seed", "ct_empc_d_by_seed", "by_controller", "w_samples"}
TIMING = {"solve_time_ms", "elapsed_s"}

@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    a = tmp_path_factory.mktemp("a")
    b = tmp_path_factory.mktemp("b")
    ra = reproduce(a, settings=SMOKE, workers=2, progress=False)   # process pool
    rb = reproduce(b, settings=SMOKE, workers=1, progress=False)   # serial, same seed
    return a, ra, b, rb


def test_writes_figures_results_and_report(runs):
    out, res, _, _ = runs
    for name in ("fig1.png", "fig2.png", "fig3.png", "fig4.png", "fig5.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    results = json.loads((out / "results.json").read_text())
    assert KEYS <= set(results)
    seeds = results["comparison_seeds"]
    assert len(seeds) == 2 and 3 not in seeds
    assert set(results["cost_ratio_by_seed"]) == {str(s) for s in seeds}
    assert set(results["cost_ratio_vs_plant_tuned_tmpc"]["by_seed"]) == (
        {str(s) for s in seeds} if PLANT_TUNING_FILE.exists() else set())
    assert set(results["ct_empc_steady_error_kw"]) == {"5", "10"}
    assert len(results["w_bounds"]["lo"]) == len(results["w_bounds"]["hi"]) == 3
    assert 0.0 <= results["w_coverage"]["miss_fraction"] <= 1.0
    assert results["seed"] == 3 and results["quick"] is True
    plant_tuned = PLANT_TUNING_FILE.exists()   # the plant-tuned baseline runs only if recorded
    assert results["cost_ratio_vs_plant_tuned_tmpc"]["recorded"] is plant_tuned
    assert ("CT-TMPC-plant" in results["violations"]) is plant_tuned
    names = [k for k in CONTROLLER_KINDS if k != "CT-EMPC"]
    names += ["CT-TMPC-plant"] if plant_tuned else []
    names += [f"CT-EMPC N={n}" for n in (5, 10)]
    names += [f"{k} seed={seeds[1]}" for k in ("CT-TEMPC", "CT-TMPC", "TEMPC", "CT-EMPC-D")]
    for name in names:
        for key in ("violations", "solve_time_ms", "hard_infeasible_steps", "w_outside_steps"):
            assert name in results[key], (key, name)
    # the per-controller totals are the sums of the runs' logged steps
    for kind, tot in results["by_controller"].items():
        logs = [lg for lg in res.runs.values() if lg["kind"] == kind]
        assert tot["runs"] == len(logs)
        assert tot["hard_infeasible_steps"] == sum(int(np.sum(lg["hard_infeasible"]))
                                                   for lg in logs)
        assert tot["w_outside_steps"] == sum(int(np.sum(~np.asarray(lg["w_in_W"])))
                                             for lg in logs)
    report = (out / "REPORT.md").read_text()
    assert "| claim | paper | ours | verdict |" in report
    from rempc.experiments.report import claims

    for c in claims(results):                   # the table is the verdict logic's output
        assert f"| {c['claim']} | {c['paper']} | {c['ours']} | {c['verdict']} |" in report


def test_every_run_starts_where_a_running_plant_would_be(runs):
    from rempc.experiments.paper import genset_setup

    _, res, _, _ = runs
    g = genset_setup().genset
    for log in res.runs.values():
        ss = g.steady_state(float(log["p_ref"][0]))
        np.testing.assert_allclose(log["omega_e_rpm"][0], ss.speed_rpm, rtol=1e-9)
        np.testing.assert_allclose(log["u_prev0"], ss.u, rtol=1e-9)


def test_qualitative_claims_hold(runs):
    _, res, _, _ = runs
    r = res.results
    assert r["violations"]["CT-TEMPC"]["count"] == 0, "CT-TEMPC keeps the plant inside Y"
    assert r["violations"]["TEMPC"]["count"] > 0, "TEMPC, without tightening, leaves Y"
    # the cost comparison is the paper's claim, not a property of 15 s smoke runs: here only
    # its bookkeeping (the headline is the Fig. 4 reference's ratio of the logged costs)
    first = str(r["comparison_seeds"][0])
    assert r["cost_ratio_ct_tempc_vs_ct_tmpc"] == r["cost_ratio_by_seed"][first]
    assert r["cost_ratio_by_seed"][first] == pytest.approx(
        r["cumulative_cost"]["CT-TEMPC"] / r["cumulative_cost"]["CT-TMPC"])
    assert all(0.0 < v < np.inf for v in r["cost_ratio_by_seed"].values())
    # the soft problem only where the hard one was infeasible, for every controller
    for log in res.runs.values():
        soft = np.asarray(log["fallback"]) == "soft"
        assert not np.any(soft & ~np.asarray(log["hard_infeasible"], bool)), log["summary"]
    # TEMPC's loss of feasibility is its first hard-infeasible step after the start
    tl = res.runs["TEMPC"]
    k = np.flatnonzero(np.asarray(tl["hard_infeasible"])[1:])
    expected = None if k.size == 0 else float(tl["t"][k[0] + 1])
    assert r["tempc_failure_time_s"] == expected
    lo, hi = np.asarray(r["w_bounds"]["lo"]), np.asarray(r["w_bounds"]["hi"])
    assert np.all(lo <= 0.0) and np.all(hi >= 0.0) and np.all(hi - lo > 0.0)


def test_same_seed_same_results_whatever_the_executor(runs):
    a, _, b, _ = runs
    ja = json.loads((a / "results.json").read_text())
    jb = json.loads((b / "results.json").read_text())
    for key in TIMING:
        ja.pop(key)
        jb.pop(key)
    assert ja == jb


def test_a_dask_cluster_of_separate_processes_gives_the_same_results(runs, tmp_path):
    """``reproduce(scheduler=...)`` on a real scheduler: every run pickled to worker processes
    (the path a user with a cluster takes), the same results.json as the serial run."""
    distributed = pytest.importorskip("dask.distributed")
    _, _, b, _ = runs
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        reproduce(tmp_path, settings=SMOKE, scheduler=cluster.scheduler_address,
                  progress=False)
    jb = json.loads((b / "results.json").read_text())
    jc = json.loads((tmp_path / "results.json").read_text())
    for key in TIMING:
        jb.pop(key)
        jc.pop(key)
    assert jc == jb
