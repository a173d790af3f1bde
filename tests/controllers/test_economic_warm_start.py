"""The pure economic controller's warm start after a reference change: a regression test on
iteration counts, never on time.

CT-EMPC has no tracking term in its stages, and the genset's product residual makes the stage
Hessians indefinite. The SQP's first QP of a step, from the shifted plan, is taken whole (no
line search). With its negative curvature clipped to zero the model was flat there: from
the reference change at step 250 of the seeded loop that step ran to the constraints and
every later step of the hold spent 32–38 SQP iterations creeping back (over 120 QP
iterations a step). The first model of a warm start now keeps the size of that curvature
(`|λ|`), and the steps of that hold take 6–10 iterations (one 20) to the same optima.
"""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def empc_run():
    from rempc.bench.mpc import genset_problem
    from rempc.controllers import CtEmpc
    from rempc.experiments.reference import random_power_reference

    model, cost = genset_problem()
    ctrl = CtEmpc(model, cost, N=10)
    reference = random_power_reference(120.0, dt=model.dt, seed=0)[:300]
    G = np.asarray(model.W.generators, float).reshape(model.n, -1)
    c = np.asarray(model.W.center, float)
    _, xs, _ = ctrl.target_model(reference[:1])
    x = xs + model.x_offset
    rng = np.random.default_rng(0)
    log = []
    for P in reference:
        res = ctrl.step(x, [P])
        log.append((P, str(res.status), res.fallback, res.iterations, res.extra.qp_iterations))
        x = model.next_state(x, res.u, c + G @ rng.uniform(-1.0, 1.0, G.shape[1]))
    return log


def test_ct_empc_after_a_reference_change_converges_in_a_few_iterations(empc_run, native):
    assert empc_run[250][0] != empc_run[249][0]  # step 250 is a reference change
    assert all(P == empc_run[250][0] for P, *_ in empc_run[250:300])  # then a hold
    assert all((s, f) == ("solved", "none") for _, s, f, *_ in empc_run)
    after = empc_run[251:300]
    sqp = [it for *_, it, _ in after]
    qp = [q for *_, q in after]
    assert np.mean(sqp) <= 12 and max(sqp) <= 25  # was 34 and 38 (now 8.5 and 20)
    assert np.mean(qp) <= 30  # was over 120
