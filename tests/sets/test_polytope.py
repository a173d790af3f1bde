"""Polytope operations, each cross-checked against an independent scipy computation."""

from __future__ import annotations

import numpy as np
import pytest

import rempc

CASES = [
    (seed, n, m)
    for seed, (n, m) in enumerate([(2, 8), (2, 12), (3, 14), (4, 16), (5, 20), (6, 24), (8, 28)])
]


@pytest.mark.parametrize(("seed", "n", "m"), CASES)
def test_support_matches_linprog(seed, n, m, random_polytope, ref, rng):
    H, h = random_polytope(seed, n, m)
    P = rempc.Polytope(H, h)
    dirs = rng.standard_normal((12, n))
    vals = P.support(dirs)
    assert vals.shape == (12,)
    expected = np.array([ref.support(H, h, a) for a in dirs])
    np.testing.assert_allclose(vals, expected, rtol=1e-10, atol=1e-12)
    v, x = P.support(dirs[0], return_maximizer=True)
    assert isinstance(v, float)
    assert v == pytest.approx(expected[0], rel=1e-12)
    assert np.all(H @ x <= h + 1e-12 * np.maximum(1, abs(h)))
    assert dirs[0] @ x == pytest.approx(v, rel=1e-12, abs=1e-14)
    vals2, X = P.support(dirs, return_maximizer=True)
    np.testing.assert_allclose(np.einsum("ij,ij->i", dirs, X), vals2, rtol=1e-12, atol=1e-13)


def test_support_is_exact_on_a_box():
    """Polished LP answers: exact to rounding, not the 1e-9 an interior point leaves."""
    lo, hi = np.array([-1.0, 0.5, -3.0]), np.array([2.0, 0.75, 1e-3])
    P = rempc.Polytope.box(lo, hi)
    A = np.random.default_rng(3).standard_normal((20, 3))
    exact = np.maximum(A * lo, A * hi).sum(axis=1)
    np.testing.assert_allclose(P.support(A), exact, rtol=1e-13, atol=1e-15)


def test_support_unbounded_and_empty():
    half = rempc.Polytope([[1.0, 0.0]], [1.0])
    assert half.support([1.0, 0.0]) == pytest.approx(1.0)
    assert half.support([-1.0, 0.0]) == np.inf
    assert not half.is_bounded()
    empty = rempc.Polytope([[1.0, 0.0], [-1.0, 0.0]], [0.0, -1.0])
    assert np.all(empty.support(np.eye(2)) == -np.inf)


@pytest.mark.parametrize(("seed", "n", "m"), CASES)
def test_chebyshev_center_matches_linprog(seed, n, m, random_polytope, ref):
    H, h = random_polytope(seed, n, m)
    P = rempc.Polytope(H, h)
    c, r = P.chebyshev_center()
    _, r_ref = ref.chebyshev(H, h)
    assert r == pytest.approx(r_ref, rel=1e-10)
    norms = np.linalg.norm(H, axis=1)
    assert np.all(H @ c + r * norms <= h + 1e-10 * np.maximum(1, abs(h)))


def test_chebyshev_center_of_a_box_is_exact():
    c, r = rempc.Polytope.box([0.0, -1.0, 2.0], [4.0, 1.0, 3.0]).chebyshev_center()
    assert abs(r - 0.5) <= 1e-15  # polished: exact to rounding
    assert abs(c[2] - 2.5) <= 1e-15


@pytest.mark.parametrize(("seed", "n", "m"), CASES)
def test_pontryagin_difference_is_support_shift(seed, n, m, random_polytope, ref, rng):
    H, h = random_polytope(seed, n, m)
    P = rempc.Polytope(H, h)
    Hn = P.H
    lo, hi = -0.05 * rng.random(n), 0.05 * rng.random(n)
    W = rempc.Zonotope.box(lo, hi)
    D = P.pontryagin_difference(W)
    exact = P.h - np.maximum(Hn * lo, Hn * hi).sum(axis=1)
    np.testing.assert_allclose(D.h, exact, rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(D.H, Hn)
    Dp = P.pontryagin_difference(rempc.Polytope.box(lo, hi))
    np.testing.assert_allclose(Dp.h, exact, rtol=1e-12, atol=1e-14)
    # (P ⊖ W) ⊕ W ⊆ P: sampled points of D plus vertices of W stay in P.
    c, _ = D.chebyshev_center()
    corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(n, -1).T
    assert np.all(P.contains(c + corners))
    assert (D - W).n_facets == D.n_facets  # alias


def test_pontryagin_difference_without_origin():
    """[0, 2] ⊖ {1} = [-1, 1]: the true difference, not P ∩ (P ⊖ W) as MPT3 returns."""
    P = rempc.Polytope.box([0.0], [2.0])
    for Q in (rempc.Polytope.box([1.0], [1.0]), rempc.Zonotope([1.0], np.zeros((1, 0)))):
        lo, hi = P.pontryagin_difference(Q).bounding_box()
        assert (lo[0], hi[0]) == (-1.0, 1.0)


def test_pontryagin_difference_can_be_empty():
    P = rempc.Polytope.box([0.0, 0.0], [1.0, 1.0])
    D = P - rempc.Zonotope.box([-1.0, -1.0], [1.0, 1.0])
    assert D.is_empty()
    y = D.emptiness_certificate()
    assert np.all(y >= 0)
    assert np.abs(y @ D.H).max() <= 1e-12 * np.abs(y).max()
    assert y @ D.h < 0
    with pytest.raises(rempc.EmptySetError) as info:
        D.chebyshev_center()
    assert info.value.certificate is not None


def test_intersect_preimage_image_translate(rng):
    P = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
    Q = rempc.Polytope.box([0.0, -2.0], [3.0, 0.5])
    I = P.intersect(Q)
    assert I.n_facets == 8
    lo, hi = I.bounding_box()
    np.testing.assert_allclose(lo, [0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(hi, [1.0, 0.5], atol=1e-15)
    assert (P & Q).n_facets == 8
    M = rng.standard_normal((2, 2)) + 2 * np.eye(2)
    t = rng.standard_normal(2)
    X = rng.uniform(-3, 3, (200, 2))
    pre = P.preimage(M, t)
    np.testing.assert_array_equal(pre.contains(X), P.contains(X @ M.T + t))
    img = M @ P
    np.testing.assert_array_equal(img.contains(X @ M.T), P.contains(X))
    np.testing.assert_array_equal(P.image(M).contains(X @ M.T), P.contains(X))
    # preimage by a non-square map lands in another dimension
    assert P.preimage(np.ones((2, 3))).dim == 3
    tr = P.translate(t)
    np.testing.assert_allclose(tr.bounding_box()[0], t - 1, rtol=1e-14)
    # a singular map has a flat image (by projection): the segment {(s, s) : |s| <= 2}
    flat = P.image(np.ones((2, 2)))
    assert flat.contains([[2.0, 2.0], [-2.0, -2.0], [0.0, 0.0]]).all()
    assert not flat.contains([[1.0, 0.9]]).any()
    with pytest.raises(rempc.DimensionError, match="M"):
        P.image(np.ones((3, 3)))


@pytest.mark.parametrize(("seed", "n", "m"), CASES)
def test_minimal_matches_lp_redundancy(seed, n, m, random_polytope, ref):
    H, h = random_polytope(seed, n, m)
    P = rempc.Polytope(H, h)
    idx = P.minimal_indices()
    assert idx == ref.irredundant(P.H, P.h)
    Pm = P.minimal()
    np.testing.assert_array_equal(Pm.H, P.H[idx])
    # same set: supports agree in random directions
    dirs = np.random.default_rng(seed).standard_normal((10, n))
    np.testing.assert_allclose(Pm.support(dirs), P.support(dirs), rtol=1e-12)


@pytest.mark.cdd
@pytest.mark.parametrize(("seed", "n", "m"), CASES)
def test_minimal_matches_cdd(seed, n, m, random_polytope):
    cdd = pytest.importorskip("cdd")
    H, h = random_polytope(seed, n, m)
    P = rempc.Polytope(H, h)
    mat = cdd.matrix_from_array(
        np.hstack([P.h[:, None], -P.H]).tolist(), rep_type=cdd.RepType.INEQUALITY
    )
    cdd.matrix_canonicalize(mat)
    ours = P.minimal()
    cdd_rows = np.array(mat.array, dtype=float)
    assert len(cdd_rows) == ours.n_facets
    theirs = -cdd_rows[:, 1:] / np.linalg.norm(cdd_rows[:, 1:], axis=1, keepdims=True)

    def key(A):
        return A[np.lexsort(np.round(A, 8).T[::-1])]

    np.testing.assert_allclose(key(theirs), key(ours.H), atol=1e-9)


def test_minimal_keeps_rows_at_large_offsets_and_is_order_independent():
    """Redundancy removal must not delete real rows at large offsets (polytope issue 74)."""
    H = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 1.0], [1.0, 1.0]])
    for s in (1.0, 1e6, 1e8):
        h = s * np.array([1.0, 1.0, 1.0, 1.0, 1.5, 1.5])
        assert rempc.Polytope(H, h).minimal_indices() == [0, 1, 2, 3, 4]
        perm = [5, 3, 1, 4, 0, 2]
        Pp = rempc.Polytope(H[perm], h[perm]).minimal()
        assert Pp.n_facets == 5


def test_duplicate_and_zero_rows():
    H = np.array([[1.0, 0.0], [2.0, 0.0], [0.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    h = np.array([1.0, 2.0, 3.0, 0.0, 1.0, 0.0])
    P = rempc.Polytope(H, h)
    assert P.n_facets == 5  # zero row with 0 <= h dropped
    np.testing.assert_allclose(np.linalg.norm(P.H, axis=1), 1.0, rtol=1e-15)
    assert P.minimal().n_facets == 4
    Z = rempc.Polytope(H, np.array([1.0, 2.0, -1e-3, 0.0, 1.0, 0.0]))
    assert Z.is_empty()


@pytest.mark.parametrize("scale", [1e-8, 1.0, 1e8])
def test_scale_invariance(scale):
    """A box of half-width 1e-8 or 1e8 behaves exactly like the unit box."""
    n = 3
    B = rempc.Polytope.box(-scale * np.ones(n), scale * np.ones(n))
    assert not B.is_empty()
    assert B.is_bounded()
    _c, r = B.chebyshev_center()
    assert r == pytest.approx(scale, rel=1e-12)
    assert B.minimal().n_facets == 2 * n
    assert B.vertices(backend="qhull").shape == (8, n)
    np.testing.assert_allclose(
        B.vertices(backend="qhull"),
        scale * np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T,
        rtol=1e-12,
    )
    W = rempc.Zonotope.box(-0.5 * scale * np.ones(n), 0.5 * scale * np.ones(n))
    np.testing.assert_allclose((B - W).h, 0.5 * scale, rtol=1e-14)
    assert B.contains(0.999 * scale * np.ones(n))
    assert not B.contains(1.01 * scale * np.ones(n))
    assert not (
        B - rempc.Zonotope.box(-1.01 * scale * np.ones(n), 1.01 * scale * np.ones(n))
    ).contains(np.zeros(n))


def test_contains_batched_with_tolerance():
    B = rempc.Polytope.box([0.0, 0.0], [1.0, 1.0])
    pts = np.array([[0.5, 0.5], [1.0 + 1e-12, 0.5], [1.0 + 1e-6, 0.5]])
    np.testing.assert_array_equal(B.contains(pts), [True, True, False])
    np.testing.assert_array_equal(B.contains(pts, tol=1e-5), [True, True, True])
    np.testing.assert_array_equal(B.contains(pts, tol=0.0), [True, False, False])
    assert B.contains_set(rempc.Polytope.box([0.2, 0.2], [0.8, 1.0]))
    assert not B.contains_set(rempc.Zonotope.box([0.2, 0.2], [0.8, 1.1]))


@pytest.mark.parametrize(("seed", "n", "m"), CASES[:5])
def test_bounding_box_matches_linprog(seed, n, m, random_polytope, ref):
    H, h = random_polytope(seed, n, m)
    lo, hi = rempc.Polytope(H, h).bounding_box()
    E = np.eye(n)
    np.testing.assert_allclose(hi, [ref.support(H, h, e) for e in E], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(lo, [-ref.support(H, h, -e) for e in E], rtol=1e-10, atol=1e-12)


def test_bounding_box_errors():
    with pytest.raises(rempc.UnboundedError):
        rempc.Polytope([[1.0, 0.0]], [1.0]).bounding_box()
    with pytest.raises(rempc.EmptySetError):
        rempc.Polytope([[1.0], [-1.0]], [0.0, -1.0]).bounding_box()


def test_pickle_roundtrip():
    import pickle

    P = rempc.Polytope.box([0.0, 1.0], [2.0, 3.0])
    Q = pickle.loads(pickle.dumps(P))
    np.testing.assert_array_equal(Q.H, P.H)
    np.testing.assert_array_equal(Q.h, P.h)
    Z = rempc.Zonotope.box([0.0], [1.0])
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(Z)).generators, Z.generators)


def test_frozen():
    P = rempc.Polytope.box([0.0], [1.0])
    with pytest.raises(AttributeError):
        P.h = np.zeros(2)
    h = P.h
    h[0] = 99.0
    assert P.h[0] != 99.0
