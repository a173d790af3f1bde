"""Shared seeded inputs and independent reference computations (scipy) for the set tests."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import linprog

from rempc.bench.data import random_polytope_data

# When a hypothesis test fails, its pytest plugin imports hypothesis.extra._patching (libcst),
# whose import emits a mypy_extensions DeprecationWarning; under filterwarnings=error that
# turns the failure report into an INTERNALERROR that hides the falsifying example. Import it
# once here, with warnings silenced, so that failures are reported normally.
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    try:
        import hypothesis.extra._patching  # noqa: F401
    except ImportError:  # libcst absent: the plugin then skips patch generation
        pass


class Reference:
    """Independent computations by scipy's HiGHS simplex, for cross-checks."""

    @staticmethod
    def support(H, h, a):
        res = linprog(-a, A_ub=H, b_ub=h, bounds=[(None, None)] * H.shape[1], method="highs")
        if res.status == 2:
            return -np.inf
        if res.status == 3:
            return np.inf
        assert res.status == 0, res.message
        return float(a @ res.x)

    @staticmethod
    def chebyshev(H, h):
        n = H.shape[1]
        norms = np.linalg.norm(H, axis=1)
        c = np.zeros(n + 1)
        c[-1] = -1.0
        res = linprog(c, A_ub=np.hstack([H, norms[:, None]]), b_ub=h,
                      bounds=[(None, None)] * n + [(0, None)], method="highs")
        assert res.status == 0, res.message
        return res.x[:n], float(res.x[-1])

    @staticmethod
    def irredundant(H, h):
        """Rows whose removal enlarges the set (LP per row, relaxed row kept at h_i + 1)."""
        keep = []
        m = len(h)
        for i in range(m):
            mask = np.ones(m, bool)
            mask[i] = False
            # Remove exact duplicates of earlier kept rows first (first occurrence kept).
            hh = h.copy()
            hh[i] += 1.0
            val = Reference.support(H, hh, H[i])
            if val > h[i] + 1e-7 * max(1.0, abs(h[i])):
                keep.append(i)
        return keep


@pytest.fixture
def ref():
    return Reference


@pytest.fixture
def rng():
    return np.random.default_rng(20141215)


@pytest.fixture
def random_polytope():
    """factory(seed, n, m) -> (H, h) of a bounded random polytope (box plus cuts)."""

    def make(seed, n, m, redundant_fraction=0.3):
        return random_polytope_data(np.random.default_rng(seed), n, m, redundant_fraction)

    return make
