"""The README's genset controller on a long hold (49 kW, steps 350–400 of the seeded random
reference): every QP is the reduced active-set method's, a few per step. A regression test
on iteration counts, never on time.

The stretch used to cost 55–192 QP iterations a step: the certificate of the reduced answer
held dynamics rows whose terms all sit near zero (a state at its operating point) to 1e-9 of
their own ~1e-6, i.e. 1e-15 absolute, below the rounding of a correct answer, and clarabel
solved the rejected QPs.
"""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def hold_run():
    import rempc
    from rempc.controllers import CtTempc
    from rempc.engine import Genset, controller_model, paper_cost, reduce
    from rempc.experiments.reference import random_power_reference

    g = Genset()
    ss = g.steady_state(40.0)
    rm = reduce(g, ss)
    W = rempc.Zonotope.box([-0.3, -30.0, -0.01], [0.3, 30.0, 0.01])
    model = controller_model(rm, W)
    ctrl = CtTempc(model, paper_cost(rm, psi=100.0), N=10)
    reference = random_power_reference(120, dt=0.1, seed=0)[:401]
    c = np.asarray(W.center)
    G = np.asarray(W.generators).reshape(3, -1)
    rng = np.random.default_rng(0)
    x = model.augment_state(rm.project(ss.x), ss.u)
    log = []
    for P in reference:
        res = ctrl.step(x, [P])
        log.append((P, res.status, res.fallback, res.iterations, res.extra["qp_iterations"],
                    res.extra["clarabel_qps"]))
        w = np.concatenate([c + G @ rng.uniform(-1.0, 1.0, G.shape[1]),
                            np.zeros(model.n - 3)])
        x = model.next_state(x, res.u, w)
    return log


def test_the_49_kw_hold_stays_on_the_active_set_path(hold_run, native):
    hold = hold_run[350:400]
    assert all(abs(P - 49.07) < 0.01 for P, *_ in hold)          # the stretch of the issue
    assert all((s, f) == ("solved", "none") for _, s, f, *_ in hold)
    assert max(it for *_, it, _, _ in hold) <= 4                  # SQP iterations per step
    assert max(q for *_, q, _ in hold) <= 15                      # QP iterations per step
    assert sum(c for *_, c in hold) == 0                          # no QP handed to clarabel


def test_clarabel_only_on_the_cold_first_step(hold_run, native):
    """After the cold start (x̂ on a smoke-limit plane to 1e-8) no QP leaves the fast path."""
    assert sum(c for *_, c in hold_run[1:]) == 0
