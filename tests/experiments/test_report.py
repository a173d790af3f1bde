"""The verdict logic of REPORT.md on hand-made results: each verdict can go every way."""

from __future__ import annotations

import json

import pytest

from rempc.errors import InvalidArgumentError
from rempc.experiments.report import claims, record_verdicts, render, verdict_codes


def _results(**kw):
    r = {
        "quick": False,
        "seed": 0,
        "comparison_seeds": [1, 2, 3],
        "cost_ratio_by_seed": {"1": 0.7, "2": 0.75, "3": 0.8},
        "cost_ratio_vs_plant_tuned_tmpc": {"mean": 0.9, "min": 0.85, "max": 0.95},
        "tempc_by_seed": {s: {"first_violation_time_s": 2.5, "failure_time_s": 3.0} for s in "123"},
        "ct_empc_steady_error_kw": {"5": 8.0, "10": 6.0, "13": 5.0, "16": 1.0, "25": 0.5},
        "ct_empc_fallback_fraction": {},
        "ct_empc_d_by_seed": {
            s: {"after_request_changes": 2, "hard_infeasible_steps": 3} for s in "123"
        },
    }
    r.update(kw)
    return r


def _code(r, cid):
    return next(c for c in claims(r) if c["id"] == cid)["code"]


def test_the_paper_reproduced_agrees_everywhere():
    assert set(verdict_codes(_results()).values()) == {"agree"}


@pytest.mark.parametrize(
    ("ratios", "code"),
    [
        ({"1": 0.3, "2": 0.4}, "direction"),  # much cheaper than the paper's 0.72
        ({"1": 0.95, "2": 0.97}, "direction"),  # cheaper, by less
        ({"1": 0.7, "2": 1.2}, "partly"),  # mixed over seeds: not an agreement
        ({"1": 1.1, "2": 1.3}, "disagree"),
        ({}, "disagree"),
    ],
)
def test_cost_verdict_uses_every_seed(ratios, code):
    assert _code(_results(cost_ratio_by_seed=ratios), "cost") == code


def test_tempc_verdicts():
    early = {s: {"first_violation_time_s": 0.1, "failure_time_s": 0.1} for s in "12"}
    assert _code(_results(tempc_by_seed=early), "tempc") == "direction"
    some = {
        "1": {"first_violation_time_s": 3.0, "failure_time_s": 3.0},
        "2": {"first_violation_time_s": None, "failure_time_s": None},
    }
    assert _code(_results(tempc_by_seed=some), "tempc") == "partly"
    none = {"1": {"first_violation_time_s": None, "failure_time_s": None}}
    assert _code(_results(tempc_by_seed=none), "tempc") == "disagree"


def test_empc_horizon_verdicts_and_fallback_flag():
    flat = {"5": 2.0, "10": 1.9, "16": 1.95, "25": 1.9}
    assert _code(_results(ct_empc_steady_error_kw=flat), "empc_horizon") == "disagree"
    later = {"5": 8.0, "10": 7.0, "16": 6.0, "25": 1.0}
    assert _code(_results(ct_empc_steady_error_kw=later), "empc_horizon") == "direction"
    r = _results(ct_empc_fallback_fraction={"10": 0.6})
    ours = next(c for c in claims(r) if c["id"] == "empc_horizon")["ours"]
    assert "N=10: 6 kW (fallback-dominated)" in ours and "N=16: 1 kW," in ours


def test_empc_d_verdict_counts_references():
    some = {
        "1": {"after_request_changes": 0, "hard_infeasible_steps": 0},
        "2": {"after_request_changes": 4, "hard_infeasible_steps": 4},
    }
    assert _code(_results(ct_empc_d_by_seed=some), "empc_d") == "partly"
    none = {"1": {"after_request_changes": 0, "hard_infeasible_steps": 1}}
    assert _code(_results(ct_empc_d_by_seed=none), "empc_d") == "disagree"


def test_quick_report_names_the_verdicts_that_differ_from_the_full_run(tmp_path):
    full = tmp_path / "results.json"
    full.write_text(json.dumps(_results()))
    rec = tmp_path / "verdicts.json"
    record_verdicts(full, rec, commit="abc123")
    quick = _results(quick=True, cost_ratio_by_seed={"1": 0.3})
    text = render(quick, full_run_verdicts=rec)
    assert "differ from the recorded full run" in text
    assert "CT-TEMPC's cumulative economic cost" in text.split("against the recorded full")[1]
    same = render(_results(quick=True), full_run_verdicts=rec)
    assert "Every verdict agrees with the recorded full run" in same
    (tmp_path / "quick.json").write_text(json.dumps(quick))
    with pytest.raises(InvalidArgumentError):
        record_verdicts(tmp_path / "quick.json", tmp_path / "x.json")  # only full runs
