"""The paper reproduction end to end, on shortened runs: outputs, qualitative claims, seeds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rempc.experiments.paper import CONTROLLER_KINDS, PaperSettings, reproduce

# Shortened further than --quick so that the suite stays fast: one identification round of two
# 6 s runs, 15 s comparison runs, the Fig. 2 step at 10 s seen for 2 s.
SMOKE = PaperSettings(quick=True, seed=3, ident_rounds=1, ident_runs=2, ident_duration_s=6.0,
                      run_duration_s=15.0, fig2_duration_s=12.0)

KEYS = {"cost_ratio_ct_tempc_vs_ct_tmpc", "tempc_failure_time_s", "ct_empc_steady_error_kw",
        "ct_empc_d_infeasible_n10", "w_bounds", "w_coverage", "violations", "solve_time_ms",
        "seed", "quick"}
TIMING = {"solve_time_ms", "elapsed_s"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    a = tmp_path_factory.mktemp("a")
    b = tmp_path_factory.mktemp("b")
    ra = reproduce(a, settings=SMOKE, workers=2, progress=False)   # process pool
    rb = reproduce(b, settings=SMOKE, workers=1, progress=False)   # serial, same seed
    return a, ra, b, rb


def test_writes_figures_results_and_report(runs):
    out, _, _, _ = runs
    for name in ("fig1.png", "fig2.png", "fig3.png", "fig4.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    results = json.loads((out / "results.json").read_text())
    assert KEYS <= set(results)
    assert set(results["ct_empc_steady_error_kw"]) == {"10", "13", "16"}
    assert len(results["w_bounds"]["lo"]) == len(results["w_bounds"]["hi"]) == 3
    assert 0.0 <= results["w_coverage"]["miss_fraction"] <= 1.0
    assert results["seed"] == 3 and results["quick"] is True
    names = [k for k in CONTROLLER_KINDS if k != "CT-EMPC"]
    names += [f"CT-EMPC N={n}" for n in (10, 13, 16)]
    for name in names:
        assert name in results["violations"] and name in results["solve_time_ms"]
    report = (out / "REPORT.md").read_text()
    assert "28 %" in report and "CT-EMPC-D" in report
    assert "| claim | paper | ours | verdict |" in report


def test_qualitative_claims_hold(runs):
    _, res, _, _ = runs
    r = res.results
    assert r["violations"]["CT-TEMPC"]["count"] == 0, "CT-TEMPC keeps the plant inside Y"
    assert r["violations"]["TEMPC"]["count"] > 0, "TEMPC, without tightening, leaves Y"
    assert r["cost_ratio_ct_tempc_vs_ct_tmpc"] < 1.0, "CT-TEMPC is cheaper than CT-TMPC"
    # the economic cost is accumulated on the plant: recompute it from the logs
    log = res.runs["CT-TEMPC"]
    np.testing.assert_allclose(np.sum(log["stage_cost"]), r["cumulative_cost"]["CT-TEMPC"])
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
