"""Vertex and facet enumeration (qhull default, cdd when installed), degenerate cases included."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import rempc


def _sorted(V):
    V = np.asarray(V)
    return V[np.lexsort(np.round(V, 9).T[::-1])]


def _vertices_brute_force(H, h):
    """Every n-subset of rows whose intersection point is feasible (independent, exponential)."""
    n = H.shape[1]
    pts = []
    for rows in itertools.combinations(range(len(h)), n):
        A = H[list(rows)]
        if abs(np.linalg.det(A)) < 1e-9:
            continue
        x = np.linalg.solve(A, h[list(rows)])
        if np.all(H @ x <= h + 1e-9):
            pts.append(x)
    pts = np.array(pts)
    _, idx = np.unique(np.round(pts, 8), axis=0, return_index=True)
    return _sorted(pts[idx])


@pytest.mark.parametrize(("seed", "n", "m"), [(0, 2, 9), (1, 3, 12), (2, 3, 16), (3, 4, 13)])
@pytest.mark.parametrize("backend", ["qhull", pytest.param("cdd", marks=pytest.mark.cdd)])
def test_vertices_match_brute_force(seed, n, m, backend, random_polytope):
    if backend == "cdd":
        pytest.importorskip("cdd")
    H, h = random_polytope(seed, n, m)
    P = rempc.Polytope(H, h)
    V = P.vertices(backend=backend)
    ref = _vertices_brute_force(P.H, P.h)
    assert V.shape == ref.shape
    np.testing.assert_allclose(_sorted(V), ref, atol=1e-9)


@pytest.mark.parametrize(("seed", "n", "m"), [(4, 2, 10), (5, 3, 14), (6, 5, 18)])
@pytest.mark.parametrize("backend", ["qhull", pytest.param("cdd", marks=pytest.mark.cdd)])
def test_from_vertices_roundtrip(seed, n, m, backend, random_polytope, rng):
    if backend == "cdd":
        pytest.importorskip("cdd")
    H, h = random_polytope(seed, n, m)
    P = rempc.Polytope(H, h)
    V = P.vertices(backend="qhull")
    Q = rempc.Polytope.from_vertices(V, backend=backend)
    dirs = rng.standard_normal((16, n))
    np.testing.assert_allclose(Q.support(dirs), P.support(dirs), rtol=1e-9, atol=1e-12)
    assert Q.minimal().n_facets == P.minimal().n_facets


def test_one_dimensional_closed_form():
    P = rempc.Polytope([[2.0], [-1.0], [1.0]], [4.0, 1.0, 5.0])
    np.testing.assert_array_equal(P.vertices(), [[-1.0], [2.0]])
    Q = rempc.Polytope.from_vertices([[3.0], [-2.0], [0.5]])
    assert Q.bounding_box() == (np.array([-2.0]), np.array([3.0])) or np.allclose(
        np.concatenate(Q.bounding_box()), [-2.0, 3.0]
    )
    pt = rempc.Polytope.box([1.5], [1.5])
    np.testing.assert_array_equal(pt.vertices(), [[1.5]])


def test_flat_polytopes():
    # A segment in R^3 (two equalities written as pairs of inequalities).
    H = np.array([[0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0]], float)
    h = np.array([0.5, -0.5, 0.0, 0.0, 2.0, 1.0])
    V = rempc.Polytope(H, h).vertices(backend="qhull")
    np.testing.assert_allclose(V, [[-1.0, 0.5, 0.0], [2.0, 0.5, 0.0]], atol=1e-12)
    # A triangle in a tilted plane of R^3.
    T = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]) + np.array([1.0, 2.0, 4.0])
    P = rempc.Polytope.from_vertices(T, backend="qhull")
    assert P.contains(T).all()
    assert not P.contains([[1.2, 2.2, 4.1]])  # off the plane
    np.testing.assert_allclose(_sorted(P.vertices(backend="qhull")), _sorted(T), atol=1e-9)
    # A single point.
    S = rempc.Polytope.from_vertices([[1.0, 2.0]])
    np.testing.assert_allclose(S.vertices(), [[1.0, 2.0]])


def test_vertices_errors():
    with pytest.raises(rempc.UnboundedError):
        rempc.Polytope([[1.0, 0.0], [0.0, 1.0]], [1.0, 1.0]).vertices()
    with pytest.raises(rempc.EmptySetError):
        rempc.Polytope([[1.0, 0.0], [-1.0, 0.0]], [0.0, -1.0]).vertices()
    with pytest.raises(rempc.InvalidArgumentError, match="backend"):
        rempc.Polytope.box([0.0, 0.0], [1.0, 1.0]).vertices(backend="lrs")
    with pytest.raises(rempc.DimensionError, match="V"):
        rempc.Polytope.from_vertices(np.zeros((0, 2)))
    with pytest.raises(rempc.DimensionError, match="V"):
        rempc.Polytope.from_vertices([[np.nan, 0.0]])


def test_plot_draws_projection():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    try:
        P = rempc.Polytope.box([0.0, 0.0, 0.0], [1.0, 2.0, 3.0])
        patch = P.plot(ax, dims=(0, 2), facecolor="C1")
        xy = patch.get_xy()
        assert xy[:, 0].max() == pytest.approx(1.0)
        assert xy[:, 1].max() == pytest.approx(3.0)
        zp = rempc.Zonotope.box([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]).plot(ax, dims=(1, 2))
        assert len(zp.get_xy()) >= 4
        with pytest.raises(rempc.InvalidArgumentError):
            P.plot(ax, dims=(0, 0))
    finally:
        plt.close(fig)


@pytest.mark.parametrize("scale", [1e-9, 1.0, 1e9])
def test_vertices_scale_invariant_in_1d_and_2d(scale):
    np.testing.assert_allclose(rempc.Polytope.box([0.0], [scale]).vertices(), [[0.0], [scale]])
    V = rempc.Polytope.box([0.0, 0.0], [scale, 2 * scale]).vertices(backend="qhull")
    np.testing.assert_allclose(
        V, scale * np.array([[0, 0], [0, 2], [1, 0], [1, 2]]), rtol=1e-12, atol=1e-15 * scale
    )
    # a flat box (a segment in 2-D) at every scale
    S = rempc.Polytope.box([0.0, scale], [scale, scale]).vertices(backend="qhull")
    np.testing.assert_allclose(S, [[0.0, scale], [scale, scale]], rtol=1e-12, atol=1e-15 * scale)
