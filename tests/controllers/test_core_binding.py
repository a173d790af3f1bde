"""Round trips through the native cost and MPC bindings (rempc._core)."""

from __future__ import annotations

import numpy as np
import pytest

import rempc
from rempc import _core


def test_product_residual_round_trip() -> None:
    a1 = np.array([1.0, 0.0, 2.0])
    a2 = np.array([0.0, 3.0, -1.0])
    r = _core.QuadraticResidual.product(a1, 0.5, a2, -1.0, param=0, weight=2.0)
    z = np.array([0.3, -0.2, 0.7])
    p = np.array([0.25])
    direct = (a1 @ z + 0.5) * (a2 @ z - 1.0) - 0.25
    assert r.value(z, p) == pytest.approx(direct, rel=1e-14)
    assert r.Q.shape == (3, 3)
    np.testing.assert_allclose(r.Q, r.Q.T)
    assert r.q.shape == (3,)
    assert (r.param, r.weight, r.dim) == (0, 2.0, 3)
    cost = _core.ResidualCost([r, _core.QuadraticResidual.affine(a1, 1.0)], 1)
    assert len(cost) == 2 and cost.dim == 3 and cost.n_params == 1
    res = cost.residuals(z, p)
    assert res.shape == (2,)
    assert cost.value(z, p) == pytest.approx(2.0 * res[0] ** 2 + res[1] ** 2, rel=1e-14)
    jac = cost.jacobian(z, p)
    assert jac.shape == (2, 3)
    np.testing.assert_allclose(jac[1], a1)
    S = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    s0 = np.array([0.1, 0.2, 0.3])
    zeta = np.array([0.4, -0.5])
    composed = cost.compose_affine(S, s0)
    assert composed.dim == 2
    assert composed.value(zeta, p) == pytest.approx(cost.value(S @ zeta + s0, p), rel=1e-12)
    # lists are accepted as arrays
    assert _core.QuadraticResidual([[1.0]], [0.0], 2.0).value([3.0], []) == pytest.approx(11.0)


def test_cost_bad_input_raises_dimension_error() -> None:
    with pytest.raises(rempc.DimensionError):
        _core.QuadraticResidual(np.eye(2), np.zeros(3), 0.0)
    with pytest.raises(rempc.DimensionError):
        _core.QuadraticResidual(np.zeros(2), np.zeros(2), 0.0)  # 1-D Q
    r = _core.QuadraticResidual.affine(np.ones(2), 0.0, param=0)
    with pytest.raises(rempc.DimensionError):
        r.value(np.zeros(3), np.zeros(1))
    with pytest.raises(rempc.InvalidArgumentError):
        _core.ResidualCost([r], 0)  # param index out of range
    with pytest.raises(rempc.InvalidArgumentError):
        _core.QuadraticResidual.affine(np.ones(2), 0.0, weight=-1.0)
    cost = _core.ResidualCost([r], 1)
    with pytest.raises(rempc.DimensionError):
        cost.jacobian(np.array([np.nan, 0.0]), np.zeros(1))
