"""The benchmark harness runs end to end (``python -m rempc.bench sets --quick``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import rempc


@pytest.mark.benchmark
def test_bench_sets_quick_runs(tmp_path):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(rempc.__file__).parents[1]) + os.pathsep + env.get(
        "PYTHONPATH", "")
    out = tmp_path / "bench.md"
    proc = subprocess.run([sys.executable, "-m", "rempc.bench", "sets", "--quick",
                           "--markdown", str(out)], capture_output=True, text=True, env=env,
                          timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = out.read_text(encoding="utf-8")
    for op in ("support", "minimal H-rep", "Chebyshev", "vertices", "tighten"):
        assert op in text
    assert "Traceback" not in proc.stdout + proc.stderr
    # rempc's own rows always agree with the references they are compared to
    assert "| rempc (LP per row, W polytope) |" in text


@pytest.mark.benchmark
def test_tighten_speed(benchmark):
    """pytest-benchmark of the headline call: 20-facet Y, N = 16 (aim < 5 µs)."""
    import numpy as np

    from rempc.bench.data import random_polytope_data

    H, h = random_polytope_data(np.random.default_rng(0), 3, 20)
    Y = rempc.Polytope(H, h)
    rng = np.random.default_rng(1)
    A, B = 0.5 * rng.standard_normal((3, 3)), rng.standard_normal((3, 1))
    F = rempc.nilpotent_feedback(A, B)
    W = rempc.Zonotope.box(-0.05 * np.ones(3), 0.05 * np.ones(3))
    C, D = np.eye(3), np.zeros((3, 1))
    T = benchmark(rempc.tighten, Y, W, C, D, F, 16)
    assert T.offsets.shape == (17, 20)
