"""Theorem 1 on the genset's linear model (engine reduced model, smoke planes, slew): CT-TEMPC
stays feasible with y in Y under disturbances from W on a random power reference, while TEMPC
violates Y and reports infeasibility (the paper's Fig. 3 finding, on the linear model)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from rempc.controllers import CtTempc, Tempc


@pytest.fixture(scope="module")
def genset_pair():
    from rempc.bench.genset import genset

    return genset("engine", power_kw=40.0)


def closed_loop(ctrl, model, reference, seed):
    half = np.abs(np.asarray(model.W.generators)).sum(axis=1)
    H, h = np.asarray(model.Y.H), np.asarray(model.Y.h)
    _, xs, _ = ctrl.target_model(reference[:1])
    x = xs + model.x_offset
    rng = np.random.default_rng(seed)
    worst, outcomes = -np.inf, Counter()
    for P in reference:
        res = ctrl.step(x, [P])
        outcomes[(res.status, res.fallback)] += 1
        worst = max(worst, float(np.max((H @ model.output(x, res.u) - h)
                                        / np.maximum(1.0, np.abs(h)))))
        w = half * np.where(rng.random(model.n) < 0.5, rng.choice([-1.0, 1.0], model.n),
                            rng.uniform(-1.0, 1.0, model.n))
        x = model.next_state(x, res.u, w)
    return worst, outcomes


def _run(genset_pair, steps, seed):
    from rempc.experiments.reference import random_power_reference

    model, cost = genset_pair
    reference = random_power_reference(steps * model.dt, dt=model.dt, seed=seed)
    robust = closed_loop(CtTempc(model, cost, N=10, QV=10.0, RV=10.0), model, reference, seed)
    nominal = closed_loop(Tempc(model, cost, N=10, QV=10.0, RV=10.0), model, reference, seed)
    return robust, nominal


def test_genset_ct_tempc_feasible_tempc_not(genset_pair, native):
    (worst, outcomes), (worst_t, outcomes_t) = _run(genset_pair, 150, seed=3)
    # never infeasible: every step applies the solver's own certified plan (a plan at the SQP
    # iteration limit is applied only if certified feasible, which is all Theorem 1 needs)
    assert set(outcomes) <= {("solved", "none"), ("max_iterations", "none")}, outcomes
    assert worst <= 1e-7
    assert worst_t > 1e-3 and outcomes_t[("infeasible", "candidate")] > 0


@pytest.mark.slow
def test_genset_ct_tempc_feasible_long_run(genset_pair, native):
    (worst, outcomes), _ = _run(genset_pair, 1500, seed=4)
    # never infeasible: every step applies the solver's own certified plan (a plan at the SQP
    # iteration limit is applied only if certified feasible, which is all Theorem 1 needs)
    assert set(outcomes) <= {("solved", "none"), ("max_iterations", "none")}, outcomes
    assert worst <= 1e-7
