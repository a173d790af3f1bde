"""Zonotopes: closed-form support, maps, sums and exact conversion to H-form."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import rempc


def _corners(c, G):
    signs = np.array(list(itertools.product([-1.0, 1.0], repeat=G.shape[1])))
    return c + signs @ G.T


@pytest.mark.parametrize(("n", "p"), [(2, 3), (3, 5), (6, 4), (8, 6)])
def test_support_matches_enumeration(n, p, rng):
    c, G = rng.standard_normal(n), rng.standard_normal((n, p))
    Z = rempc.Zonotope(c, G)
    A = rng.standard_normal((10, n))
    np.testing.assert_allclose(Z.support(A), (_corners(c, G) @ A.T).max(axis=0), rtol=1e-13)
    assert isinstance(Z.support(A[0]), float)
    assert Z.dim == n and Z.n_generators == p


def test_map_sum_and_operators(rng):
    Z1 = rempc.Zonotope(rng.standard_normal(3), rng.standard_normal((3, 2)))
    Z2 = rempc.Zonotope.box([-1.0, 0.0, 2.0], [1.0, 0.5, 2.0])
    M = rng.standard_normal((2, 3))
    A = rng.standard_normal((8, 3))
    np.testing.assert_allclose((Z1 + Z2).support(A), Z1.support(A) + Z2.support(A), rtol=1e-13)
    np.testing.assert_allclose(Z1.minkowski_sum(Z2).support(A), (Z1 + Z2).support(A))
    B = rng.standard_normal((5, 2))
    np.testing.assert_allclose((M @ Z1).support(B), Z1.support(B @ M), rtol=1e-13)
    np.testing.assert_allclose(Z1.map(M).center, M @ Z1.center, rtol=1e-14)
    with pytest.raises(rempc.DimensionError, match="M"):
        Z1.map(np.ones((2, 4)))
    with pytest.raises(rempc.DimensionError):
        Z1 + rempc.Zonotope.box([0.0], [1.0])


@pytest.mark.parametrize(("n", "p"), [(1, 3), (2, 4), (3, 5), (4, 5)])
def test_to_polytope_is_exact(n, p, rng):
    c, G = rng.standard_normal(n), rng.standard_normal((n, p))
    Z = rempc.Zonotope(c, G)
    P = Z.to_polytope()
    A = rng.standard_normal((20, n))
    np.testing.assert_allclose(P.support(A), Z.support(A), rtol=1e-10)
    assert P.contains(_corners(c, G)).all()


def test_to_polytope_refuses_high_dimension(rng):
    with pytest.raises(rempc.InvalidArgumentError):
        rempc.Zonotope(np.zeros(5), rng.standard_normal((5, 6))).to_polytope()


def test_bounding_box_and_degenerate():
    Z = rempc.Zonotope([1.0, -1.0], [[1.0, -2.0], [0.5, 0.0]])
    lo, hi = Z.bounding_box()
    np.testing.assert_array_equal(lo, [-2.0, -1.5])
    np.testing.assert_array_equal(hi, [4.0, -0.5])
    point = rempc.Zonotope([1.0, 2.0], np.zeros((2, 0)))
    assert point.support([1.0, 1.0]) == 3.0
    with pytest.raises(rempc.InvalidArgumentError):
        rempc.Zonotope.box([1.0], [0.0])
