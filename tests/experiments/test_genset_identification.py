"""The identified W of the genset plant (docs/genset.md §6): the model error of the paper's
size, on the new plant, from a short closed-loop campaign."""

from __future__ import annotations

import itertools
from dataclasses import asdict

import numpy as np
import pytest

from rempc.engine import RPM, Genset
from rempc.experiments.identification import identify_disturbance_set
from rempc.experiments.paper import PaperSettings, _IdentTask


@pytest.fixture(scope="module")
def ident():
    s = PaperSettings(quick=True, seed=11, ident_duration_s=30.0).resolved()
    w0 = np.asarray(s.w0_hi)
    return identify_disturbance_set(
        _IdentTask(asdict(s)), -w0, w0, runs_per_round=2, max_rounds=2, seed=500, workers=2
    )


def test_engine_speed_error_is_within_the_budget(ident):
    w_rpm = ident.samples[:, 0] / RPM
    lo, hi = np.percentile(w_rpm, [0.1, 99.9])
    assert -8.0 <= lo and hi <= 8.0, (lo, hi)  # W inside ±8 rpm per step
    assert abs(np.median(w_rpm)) <= 3.0  # its bias within ±3 rpm
    assert ident.w_lo[0] / RPM >= -8.0 and ident.w_hi[0] / RPM <= 8.0
    # the transient samples are tagged and the steady ones dominate
    assert ident.transient is not None and 0.0 < ident.transient.mean() < 0.6


def test_turbo_and_vgt_errors_are_of_the_papers_size(ident):
    lo, hi = ident.w_lo / np.array([RPM, RPM, 1.0]), ident.w_hi / np.array([RPM, RPM, 1.0])
    assert -4500.0 <= lo[1] and hi[1] <= 4500.0  # paper: about ±4e3 rpm
    assert -0.1 <= lo[2] and hi[2] <= 0.1  # paper: about ±0.1 %


def test_fuel_optimal_speed_still_rises_with_power():
    g = Genset()
    speeds = [g.steady_state(p).speed_rpm for p in (20.0, 40.0, 50.0, 57.0)]
    assert all(a <= b + 1e-6 for a, b in itertools.pairwise(speeds))
    assert speeds[-1] >= speeds[0] + 100.0
