"""The figures as a reader sees them: units on every axis, every trace visible and finite,
TEMPC greyed after it fails, error axes that do not magnify noise, Fig. 1's split."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from rempc.engine import RPM
from rempc.experiments import figures

matplotlib = pytest.importorskip("matplotlib")


def _log(name, t_end=10.0, err=0.1, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, 0.1)
    p = np.where(t < 5.0, 20.0, 40.0)
    return {
        "summary": {"name": name},
        "t": t,
        "p_ref": p,
        "power_kw": p + err * rng.normal(size=t.size),
        "omega_e_rpm": 1510.0 + 5.0 * rng.normal(size=t.size),
    }


def _lines(ax):
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1]


def _check_axes(fig):
    for ax in fig.axes:
        if not ax.get_visible() or not ax.has_data():
            continue
        assert "(" in ax.get_ylabel() and ")" in ax.get_ylabel(), ax.get_ylabel()
        for ln in ax.get_lines():
            assert np.all(np.isfinite(np.asarray(ln.get_ydata(), float)))


def test_fig3_greys_tempc_after_it_fails_and_keeps_every_trace_visible():
    logs = [_log("CT-TEMPC-H"), _log("CT-TEMPC", seed=1), _log("TEMPC", seed=2)]
    fig = figures.fig3(None, logs, failure_time=3.0, violation_time=2.0)
    try:
        _check_axes(fig)
        top = fig.axes[0]
        labels = [ln.get_label() for ln in _lines(top)]
        assert {"CT-TEMPC-H", "CT-TEMPC", "TEMPC"} <= set(labels)
        h = next(ln for ln in _lines(top) if ln.get_label() == "CT-TEMPC-H")
        c = next(ln for ln in _lines(top) if ln.get_label() == "CT-TEMPC")
        # the trace underneath is wider and dashed, so the one on top cannot hide it
        assert h.get_linewidth() > c.get_linewidth() and h.get_linestyle() != "-"
        tempc = next(ln for ln in _lines(top) if ln.get_label() == "TEMPC")
        assert max(tempc.get_xdata()) == pytest.approx(3.0)  # stops at the failure
        grey = [ln for ln in _lines(top) if "after it failed" in ln.get_label()]
        assert grey and min(grey[0].get_xdata()) == pytest.approx(3.0)
        # error axis: at least ±2 kW although the errors are 0.1 kW
        lo, hi = fig.axes[1].get_ylim()
        assert lo <= -2.0 and hi >= 2.0
        legend = " ".join(t.get_text() for t in fig.axes[2].get_legend().get_texts())
        assert "first violation (2.0 s)" in legend and "loses feasibility (3.0 s)" in legend
        assert any("1500 rpm" in t.get_text() for t in fig.axes[2].texts)
    finally:
        matplotlib.pyplot.close(fig)


def test_fig1_splits_steady_and_transient_and_marks_noise():
    rng = np.random.default_rng(0)
    w = rng.normal(size=(400, 3)) * np.array([RPM, 100 * RPM, 0.01])
    tr = np.zeros(400, bool)
    tr[:50] = True
    ident = SimpleNamespace(
        samples=w, transient=tr, w_lo=w.min(0), w_hi=w.max(0), coverage_miss=0.0
    )
    fig = figures.fig1(None, ident, noise_std=np.array([0.5 * RPM, 50 * RPM, 0.005]))
    try:
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert any("steady" in s for s in labels) and any("transient" in s for s in labels)
        assert any("noise alone" in s for s in labels) and "W bounds" in labels
        for ax in fig.axes:
            assert "per step" in ax.get_xlabel()
            # the stacked histogram: the steady and transient bars add up to every sample
            heights = sum(
                p.get_height()
                for p in ax.patches
                if p.get_height() > 0 and p.get_width() < 1e3 and p.get_alpha() is None
            )
            assert heights == pytest.approx(400)
    finally:
        matplotlib.pyplot.close(fig)


def test_fig2_flags_fallback_dominated_horizons_and_draws_the_nominal_errors():
    logs = [_log(f"CT-EMPC N={n}") for n in (5, 10)]
    fig = figures.fig2(
        None,
        logs,
        (5, 10),
        {"5": 1.0, "10": 0.5},
        {"5": 0.5, "10": 0.0},
        nominal_errors={"5": 0.01, "10": 0.01},
    )
    try:
        _check_axes(fig)
        labels = [ln.get_label() for ln in fig.axes[1].get_lines()]
        assert "> 20 % fallback steps" in labels and "linear model as the plant" in labels
        assert fig.axes[1].get_ylim()[1] >= 2.0
    finally:
        matplotlib.pyplot.close(fig)


def test_fig5_draws_the_reachable_slice_and_the_visited_states():
    pic = {
        "slice_rpm_krpm": np.array([[1500.0, 60.0], [1600.0, 60.0], [1600.0, 90.0]]),
        "visited_rpm_krpm": np.array([[1700.0, 50.0], [1650.0, 55.0], [1550.0, 65.0]]),
        "visited_infeasible": np.array([True, True, False]),
        "visited_start": 0,
        "change_step": 0,
        "target_rpm_krpm": np.array([1580.0, 70.0]),
        "from_kw": 20.0,
        "to_kw": 40.0,
        "change_time_s": 5.0,
        "infeasible_after": 2,
    }
    fig = figures.fig5(None, pic)
    try:
        _check_axes(fig)
        labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert "visited, infeasible" in labels and "new target x*_s" in labels
        assert "20.0 → 40.0 kW" in fig.axes[0].get_title()
    finally:
        matplotlib.pyplot.close(fig)
