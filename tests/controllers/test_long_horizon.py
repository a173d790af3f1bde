"""The stage form (the structured active-set QP of long horizons) finishes its QPs itself.

On the benchmark's horizon-scaling loop (``python -m rempc.bench mpc --scaling``: CT-TEMPC on
the benchmark genset, the seed-0 reference and disturbance draws) at N = 60, the QPs after the
reference change at step 200 need 565 dual iterations from their warm start (1224 cold); a
fixed limit of 500 handed every one of the next 50 steps to clarabel, at 0.5–0.8 s a step. A
regression test on where the QPs are solved, never on time.
"""

from __future__ import annotations


def test_long_horizon_qps_stay_on_the_active_set_path(native):
    from rempc.bench.mpc import genset_problem, scaling
    from rempc.experiments.reference import random_power_reference

    model, cost = genset_problem()
    reference = random_power_reference(260 * model.dt, dt=model.dt, seed=0)
    (row,) = scaling(model, cost, reference, 0, (60,))
    assert row["clarabel_steps"] == 0, row
