"""What one closed-loop step costs, with nothing else in the process: the three controllers
of ``python -m rempc.bench mpc`` (CT-TEMPC at N = 10 and 16, CT-TMPC at N = 10, the same
weights) on the benchmark's genset model, 1200 steps of the seed-0 power reference, w drawn
from W. Per controller: ``ctrl.step`` timed from Python (median, p99, max, and the median of
the steps where the request changes), the native solve's own ``solve_time_s`` (median, mean,
p99) and the mean number of SQP iterations.

The harness interleaves the alternatives between rempc's steps, which evict its data; this
loop is the one to compare two builds of rempc with. Machine speed drifts on shared VMs:
run the builds alternately, several times, within minutes.

Run: ``python scripts/bench_step_loop.py [--steps 1200]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> int:
    from rempc.bench.mpc import genset_problem
    from rempc.controllers import CtTempc, CtTmpc
    from rempc.experiments.reference import random_power_reference

    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1200)
    args = ap.parse_args()
    model, cost = genset_problem()
    G = np.asarray(model.W.generators, float).reshape(model.n, -1)
    c = np.asarray(model.W.center, float)
    for name, cls, N in (
        ("CtTempc", CtTempc, 10),
        ("CtTempc", CtTempc, 16),
        ("CtTmpc", CtTmpc, 10),
    ):
        kw: dict = dict(N=N, QV=10.0, RV=10.0, feedback="optimal")
        if cls is CtTmpc:
            # the harness's tracking weights: each variable relative to its operating point
            kw.update(
                Q=np.diag(1.0 / np.maximum(np.abs(model.x_offset), 1.0) ** 2),
                R=np.diag(1.0 / np.maximum(np.abs(model.u_offset), 1.0) ** 2),
            )
        ctrl = cls(model, cost, **kw)
        ref = random_power_reference(120.0, dt=model.dt, seed=0)[: args.steps]
        _, xs, _ = ctrl.target_model(ref[:1])
        x = xs + model.x_offset
        rng = np.random.default_rng(0)
        step, native, iters, change = [], [], [], []
        prev = None
        for k, P in enumerate(ref):
            t0 = time.perf_counter()
            res = ctrl.step(x, [P])
            dt = time.perf_counter() - t0
            if k > 0:  # the first step builds the target table
                step.append(dt)
                native.append(res.solve_time_s)
                iters.append(res.iterations)
                change.append(P != prev)
            prev = P
            x = model.next_state(x, res.u, c + G @ rng.uniform(-1.0, 1.0, G.shape[1]))
        t = 1e3 * np.asarray(step)
        s = 1e3 * np.asarray(native)
        chg = np.asarray(change)
        med = np.median(t)
        print(
            f"{name} N={N}: ctrl.step median {med:.3f} ms, p99 {np.percentile(t, 99):.3f},"
            f" max {t.max():.3f}, reference changes ({chg.sum()}) {np.median(t[chg]):.3f}"
            f" ({np.median(t[chg]) / med:.2f}x) | native median {np.median(s):.3f}, mean"
            f" {s.mean():.3f}, p99 {np.percentile(s, 99):.3f} | SQP iterations"
            f" {np.mean(iters):.2f} | load average {os.getloadavg()[0]:.1f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
