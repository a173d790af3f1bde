"""Monte Carlo identification of W: percentiles, convergence, coverage, executors, Dask."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import rempc
from rempc.experiments.identification import (
    coverage_miss,
    identify_disturbance_set,
    percentile_box,
    run_campaign,
)

TRUE_HALF = np.array([2.0, 300.0, 0.01])


def synthetic_errors(w_lo, w_hi, seed):
    """A stand-in campaign whose errors do not depend on W: uniform in the true box."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-TRUE_HALF, TRUE_HALF, size=(4000, 3))


def shrinking_errors(w_lo, w_hi, seed):
    """Errors that grow with the W the controller ran with (a more cautious controller moves
    more gently): the iteration must find the fixed point."""
    rng = np.random.default_rng(seed)
    scale = 0.5 * TRUE_HALF + 0.5 * (np.asarray(w_hi) - np.asarray(w_lo)) / 2.0
    return rng.uniform(-scale, scale, size=(4000, 3))


def test_percentile_box_and_coverage():
    rng = np.random.default_rng(1)
    w = rng.uniform(-1.0, 1.0, size=(200_000, 2))
    lo, hi = percentile_box(w)
    np.testing.assert_allclose(hi, 0.998, atol=2e-3)
    np.testing.assert_allclose(lo, -0.998, atol=2e-3)
    miss = coverage_miss(w, lo, hi)
    assert 0.002 < miss < 0.006       # two components, 0.2 % outside each
    lo1, hi1 = percentile_box(np.abs(w))   # a box must contain 0 (Assumption 1)
    assert np.all(lo1 == 0.0) and np.all(hi1 > 0.9)


def test_iteration_converges_to_the_fixed_point():
    res = identify_disturbance_set(shrinking_errors, -10 * TRUE_HALF, 10 * TRUE_HALF,
                                   runs_per_round=2, max_rounds=30, rtol=0.02, seed=4)
    assert res.converged
    assert len(res.rounds) > 3
    np.testing.assert_allclose(res.w_hi, TRUE_HALF, rtol=0.06)
    np.testing.assert_allclose(res.w_lo, -TRUE_HALF, rtol=0.06)
    assert res.coverage_miss < 0.01
    # every round reports coverage against the W it ran with and the one it produced
    assert res.rounds[0].coverage_miss == 0.0 and res.rounds[-1].max_rel_change <= 0.02


def test_round_limit_is_respected():
    res = identify_disturbance_set(shrinking_errors, -10 * TRUE_HALF, 10 * TRUE_HALF,
                                   runs_per_round=1, max_rounds=2)
    assert len(res.rounds) == 2 and not res.converged


def test_executors_give_the_same_answer():
    serial = identify_disturbance_set(synthetic_errors, -TRUE_HALF, TRUE_HALF, runs_per_round=3,
                                      max_rounds=1)
    with ThreadPoolExecutor(2) as ex:
        threaded = identify_disturbance_set(synthetic_errors, -TRUE_HALF, TRUE_HALF,
                                            runs_per_round=3, max_rounds=1, executor=ex)
    procs = identify_disturbance_set(synthetic_errors, -TRUE_HALF, TRUE_HALF, runs_per_round=3,
                                     max_rounds=1, workers=2)
    for other in (threaded, procs):
        np.testing.assert_array_equal(serial.w_lo, other.w_lo)
        np.testing.assert_array_equal(serial.w_hi, other.w_hi)


def test_dask_local_cluster():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=":0") as cluster:
        res = identify_disturbance_set(synthetic_errors, -TRUE_HALF, TRUE_HALF,
                                       runs_per_round=3, max_rounds=1,
                                       scheduler=cluster.scheduler_address)
    serial = identify_disturbance_set(synthetic_errors, -TRUE_HALF, TRUE_HALF,
                                      runs_per_round=3, max_rounds=1)
    np.testing.assert_array_equal(serial.w_hi, res.w_hi)


def test_dask_cluster_of_separate_processes():
    """The scheduler path with real worker processes (every task pickled across)."""
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        res = identify_disturbance_set(synthetic_errors, -TRUE_HALF, TRUE_HALF,
                                       runs_per_round=3, max_rounds=1,
                                       scheduler=cluster.scheduler_address)
        with distributed.Client(cluster.scheduler_address) as client:
            pids = set(client.run(os.getpid).values())
    serial = identify_disturbance_set(synthetic_errors, -TRUE_HALF, TRUE_HALF,
                                      runs_per_round=3, max_rounds=1)
    assert len(pids) == 2 and os.getpid() not in pids
    np.testing.assert_array_equal(serial.w_lo, res.w_lo)
    np.testing.assert_array_equal(serial.w_hi, res.w_hi)


def test_run_campaign_keeps_order():
    assert run_campaign(pow, [(2, k) for k in range(6)], workers=2) == [2**k for k in range(6)]


def test_bad_arguments():
    with pytest.raises(rempc.InvalidArgumentError, match="w0_lo"):
        identify_disturbance_set(synthetic_errors, TRUE_HALF, 2 * TRUE_HALF)
    with pytest.raises(rempc.InvalidArgumentError, match="w:"):
        percentile_box(np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="lower, upper"):
        percentile_box(np.zeros((5, 2)), 50.0, 10.0)


def tagged_errors(w_lo, w_hi, seed):
    """A campaign that tags its samples: the first quarter of each run is transient."""
    w = synthetic_errors(w_lo, w_hi, seed)
    tr = np.zeros(len(w), bool)
    tr[: len(w) // 4] = True
    return {"w": w, "transient": tr}


def test_tagged_samples_are_kept_and_every_run_ticks():
    ticks = []
    res = identify_disturbance_set(tagged_errors, -3 * TRUE_HALF, 3 * TRUE_HALF,
                                   runs_per_round=3, max_rounds=2, seed=4,
                                   on_run_done=lambda: ticks.append(1))
    assert res.transient is not None and res.transient.shape == (len(res.samples),)
    assert res.transient.mean() == pytest.approx(0.25)
    assert len(ticks) == 3 * len(res.rounds)
    plain = identify_disturbance_set(synthetic_errors, -3 * TRUE_HALF, 3 * TRUE_HALF,
                                     runs_per_round=2, max_rounds=1)
    assert plain.transient is None


def test_a_mistagged_campaign_is_an_error():
    def bad(w_lo, w_hi, seed):
        return {"w": synthetic_errors(w_lo, w_hi, seed), "transient": np.zeros(3, bool)}

    with pytest.raises(rempc.InvalidArgumentError):
        identify_disturbance_set(bad, -TRUE_HALF, TRUE_HALF, runs_per_round=1, max_rounds=1)


@pytest.mark.parametrize("workers", [1, 2])
def test_run_campaign_ticks_once_per_task_and_keeps_order(workers):
    ticks = []
    out = run_campaign(pow, [(2, k) for k in range(6)], workers=workers,
                       on_done=lambda: ticks.append(1))
    assert out == [2 ** k for k in range(6)] and len(ticks) == 6
    with ThreadPoolExecutor(2) as ex:
        ticks.clear()
        assert run_campaign(pow, [(3, k) for k in range(4)], executor=ex,
                            on_done=lambda: ticks.append(1)) == [1, 3, 9, 27]
    assert len(ticks) == 4


def normal_errors(w_lo, w_hi, seed):
    """Errors that do not depend on W, with tails: their 0.1/99.9 percentiles of 4000 samples
    move by several per cent from round to round by chance alone."""
    return np.random.default_rng(seed).normal(0.0, TRUE_HALF / 3.09, size=(4000, 3))


def test_sampling_noise_alone_never_meets_rtol_but_meets_the_confidence_test():
    start = (-TRUE_HALF, TRUE_HALF)          # the true 0.1/99.9 percentiles: the fixed point
    plain = identify_disturbance_set(normal_errors, *start, runs_per_round=1, max_rounds=6,
                                     rtol=0.02, seed=3)
    assert not plain.converged and plain.converged_by is None
    assert min(r.max_rel_change for r in plain.rounds) > 0.02
    assert all(r.within_ci is None for r in plain.rounds)
    ci = identify_disturbance_set(normal_errors, *start, runs_per_round=1, max_rounds=6,
                                  rtol=0.02, confidence=0.95, seed=3)
    assert ci.converged and ci.converged_by == "confidence"
    last = ci.rounds[-1]
    assert last.within_ci and last.max_rel_change > 0.02
    assert np.all((last.ci_lo[0] <= -TRUE_HALF) & (-TRUE_HALF <= last.ci_lo[1]))
    # a box far from the fixed point is outside the intervals: no early stop
    far = identify_disturbance_set(normal_errors, -10 * TRUE_HALF, 10 * TRUE_HALF,
                                   runs_per_round=1, max_rounds=1, confidence=0.95, seed=3)
    assert far.rounds[0].within_ci is False and not far.converged


def test_percentile_intervals_cover_the_true_percentiles():
    from rempc.experiments.identification import percentile_intervals

    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(40):
        a, b, c, d = percentile_intervals(rng.uniform(-1.0, 1.0, size=(5000, 1)))
        hits += bool(a[0] <= -0.998 <= b[0]) and bool(c[0] <= 0.998 <= d[0])
    assert hits >= 32                 # each at 95 %: both ≈ 90 % of the time
    with pytest.raises(rempc.InvalidArgumentError, match="confidence"):
        percentile_intervals(np.zeros((10, 1)), confidence=1.0)
    with pytest.raises(rempc.InvalidArgumentError, match="confidence"):
        identify_disturbance_set(normal_errors, -TRUE_HALF, TRUE_HALF, confidence=0.0)
