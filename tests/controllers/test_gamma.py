"""γ_0 of Theorem 2 and the offset-weight warning."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import rempc
from rempc.controllers import CtTempc, OffsetWeightWarning, gamma0, offset_gamma


def test_gamma0_formula(helpers):
    model, _ = helpers.theorem1_case()
    F = rempc.nilpotent_feedback(model.A, model.B, "deadbeat")
    expected = 3.0 * (
        sum(np.abs(L).sum(axis=0).max() for L in F.L)
        + sum(np.abs(M).sum(axis=0).max() for M in F.M)
    )
    assert np.isclose(gamma0(F, 3.0), expected)
    assert np.isclose(gamma0((F.L, F.M), 3.0), expected)
    with pytest.raises(rempc.InvalidArgumentError):
        gamma0(F, -1.0)


def test_offset_gamma_is_a_certified_lower_bound():
    rng = np.random.default_rng(0)
    V = rng.normal(size=(3, 3))
    g = offset_gamma(V)
    for _ in range(200):
        d = rng.normal(size=3)
        assert np.abs(V @ d).sum() >= g * np.abs(d).sum() - 1e-12
    assert offset_gamma(np.array([[1.0, 0.0]])) == 0.0  # rank deficient


def test_warning_below_gamma0(helpers):
    model, cost = helpers.theorem1_case()
    with pytest.warns(OffsetWeightWarning, match="gamma_0"):
        CtTempc(
            model, cost, N=6, QV=1.0, RV=1.0, feedback="deadbeat", lipschitz=6.0, backend="casadi"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ctrl = CtTempc(
            model, cost, N=6, QV=1e3, RV=1e3, feedback="deadbeat", lipschitz=6.0, backend="casadi"
        )
    assert ctrl.gamma0 is not None and 1e3 > ctrl.gamma0
    assert issubclass(OffsetWeightWarning, rempc.RempcWarning)


def test_lipschitz_bound_dominates_sampled_slopes(helpers):
    from rempc.controllers import lipschitz_bound

    rng = np.random.default_rng(3)
    res = [
        rempc.QuadraticResidual.product(
            rng.normal(size=3), 0.4, rng.normal(size=3), -1.0, param=0, weight=0.7
        ),
        rempc.QuadraticResidual.affine(rng.normal(size=3), 0.2, weight=0.3),
    ]
    cost = rempc.ResidualCost(res, n_params=1)
    lo, hi = -np.ones(3), np.array([2.0, 1.0, 0.5])
    M = lipschitz_bound(cost, lo, hi, [-1.0], [1.0])
    worst = 0.0
    for _ in range(2000):
        z1, z2 = rng.uniform(lo, hi), rng.uniform(lo, hi)
        p = rng.uniform(-1.0, 1.0, size=1)
        worst = max(worst, abs(cost.value(z1, p) - cost.value(z2, p)) / np.abs(z1 - z2).sum())
    assert worst <= M
    assert M < 50 * worst  # and not vacuous
