"""Projection, images, Minkowski sums and convex hulls against scipy's qhull (an independent
vertex-based computation) in 2-D and 3-D, at scales 1e-6 … 1e6, and 3-D plotting."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import rempc
from rempc.bench.data import random_polytope_data

SCALES = [1e-6, 1.0, 1e6]


def _poly(n, m, seed, scale=1.0):
    H, h = random_polytope_data(np.random.default_rng(seed), n, m)
    return rempc.Polytope(H, h * scale)


def _same_hull(V, W, scale):
    """Two point clouds have the same convex hull: same hull volume and the extreme points
    of each inside the other's hull (qhull's facets, tolerance relative to the scale)."""
    hv, hw = ConvexHull(V), ConvexHull(W)
    assert hv.volume == pytest.approx(hw.volume, rel=1e-7)
    for hull, pts in ((hv, W), (hw, V)):
        viol = pts @ hull.equations[:, :-1].T + hull.equations[:, -1]
        assert viol.max() <= 1e-8 * scale


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("n", [2, 3])
def test_minkowski_sum_matches_qhull_of_pairwise_vertex_sums(n, scale):
    P, Q = _poly(n, 2 * n + 4, 1, scale), _poly(n, 2 * n + 3, 2, scale)
    S = P.minkowski_sum(Q)
    VP, VQ = P.vertices(backend="qhull"), Q.vertices(backend="qhull")
    sums = (VP[:, None, :] + VQ[None, :, :]).reshape(-1, n)
    _same_hull(S.vertices(backend="qhull"), sums, scale)
    Z = rempc.Zonotope(np.zeros(n), scale * np.random.default_rng(3).normal(size=(n, n + 1)))
    SZ = P + Z
    VZ = Z.to_polytope().vertices(backend="qhull")
    _same_hull(
        SZ.vertices(backend="qhull"), (VP[:, None, :] + VZ[None, :, :]).reshape(-1, n), scale
    )


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("method", ["auto", "fourier-motzkin", "support-walk", "vertex"])
def test_projection_matches_qhull_of_projected_vertices(method, scale):
    P = _poly(4, 16, 5, scale)
    V = P.vertices(backend="qhull")
    Q = P.project([3, 1], method=method)
    _same_hull(Q.vertices(backend="qhull"), V[:, [3, 1]], scale)
    if method != "support-walk":
        Q3 = P.project([0, 1, 2], method=method)
        _same_hull(Q3.vertices(backend="qhull"), V[:, :3], scale)


@pytest.mark.parametrize("scale", SCALES)
def test_image_of_singular_and_non_square_maps(scale):
    P = _poly(3, 12, 8, scale)
    V = P.vertices(backend="qhull")
    M = np.array([[1.0, 2.0, 0.0], [0.5, -1.0, 1.0]])
    _same_hull((P.image(M)).vertices(backend="qhull"), V @ M.T, scale)
    S = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [1.0, 1.0, 2.0]])  # rank 2
    img = S @ P
    W = V @ S.T
    assert img.contains(W).all()
    normal = np.array([1.0, 1.0, -1.0]) / np.sqrt(3.0)  # ⊥ the range of S
    off = W[0] + scale * 1e-3 * normal
    assert not img.contains(off)


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("n", [2, 3])
def test_convex_hull_of_points_and_polytopes_matches_qhull(n, scale):
    rng = np.random.default_rng(n)
    X = scale * rng.normal(size=(12, n))
    H = rempc.Polytope.convex_hull([X])
    _same_hull(H.vertices(backend="qhull"), X, scale)
    A = _poly(n, 2 * n + 2, 11, scale)
    B = _poly(n, 2 * n + 2, 12, scale).translate(np.full(n, 1.5 * scale))
    C = rempc.Polytope.convex_hull([A, B])
    both = np.vstack([A.vertices(backend="qhull"), B.vertices(backend="qhull")])
    _same_hull(C.vertices(backend="qhull"), both, scale)


def test_bad_arguments_are_typed_errors():
    P = rempc.Polytope.box([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    with pytest.raises(rempc.InvalidArgumentError):
        P.project([0, 0])
    with pytest.raises(rempc.InvalidArgumentError):
        P.project([0, 1], method="nope")
    with pytest.raises(rempc.DimensionError):
        P.minkowski_sum(rempc.Polytope.box([0.0], [1.0]))
    with pytest.raises(rempc.DimensionError):
        P.image(np.ones((2, 2)))
    with pytest.raises(rempc.UnboundedError):
        rempc.Polytope.convex_hull([P, rempc.Polytope([[1.0, 0.0, 0.0]], [1.0])])
    with pytest.raises(rempc.InvalidArgumentError):
        rempc.Polytope.convex_hull([])
    # wrong Python types: ArgumentTypeError (also a TypeError), never a bare TypeError
    for call in (
        lambda: P.project("01"),
        lambda: P.project(2),
        lambda: P.project([0, 1.5]),
        lambda: P.project([0, 1], method=1),
        lambda: P.project("01", method="vertex"),
        lambda: P.project(2, method="vertex"),
        lambda: P.project([0, 1.5], method="vertex"),
        lambda: rempc.Polytope.convex_hull(3),
        lambda: P.plot(None, dims="01"),
    ):
        with pytest.raises(rempc.ArgumentTypeError):
            call()
    with pytest.raises(rempc.InvalidArgumentError, match=r"dims\[0\]"):
        P.project([-1])
    for dims in ([-1], [0, 3], [0, 0], []):
        with pytest.raises(rempc.InvalidArgumentError):
            P.project(dims, method="vertex")
    with pytest.raises(rempc.UnboundedError):
        rempc.Polytope([[1.0, 0.0, 0.0]], [1.0]).project([0, 1], method="vertex")


def test_plot_3d_and_2d():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P = _poly(4, 14, 21)
    fig = plt.figure()
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    coll = P.plot(ax3, dims=(0, 2, 3), facecolor="C0")
    assert type(coll).__name__ == "Poly3DCollection"
    lo, hi = P.project([0, 2, 3]).bounding_box()
    assert ax3.get_xlim()[0] <= lo[0] and ax3.get_xlim()[1] >= hi[0]
    ax2 = fig.add_subplot(1, 2, 2)
    patch = P.plot(ax2, dims=(1, 3))
    assert len(patch.get_xy()) >= 4
    rempc.Zonotope.box([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]).plot(ax3, dims=(0, 1, 2))
    with pytest.raises(rempc.InvalidArgumentError):
        P.plot(ax2, dims=(0, 1, 2))
    with pytest.raises(rempc.InvalidArgumentError):
        P.plot(ax3, dims=(0, 0, 1))
    plt.close(fig)


def _facet_rich(n, m, seed):
    """``{x : a_i x <= 1}`` of ``m`` random unit normals (scripts/projection_methods.py)."""
    A = np.random.default_rng(seed).normal(size=(m, n))
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    return A, np.ones(m)


def test_auto_projection_of_a_facet_rich_source_takes_the_certified_vertex_route():
    from scipy.spatial import HalfspaceIntersection

    H, h = _facet_rich(4, 200, 4200)
    P = rempc.Polytope(H, h)
    keep = [0, 1, 2]
    # the elimination refuses by its row bound (the core's test asserts the error kind)
    with pytest.raises(rempc.EliminationTooLargeError, match="would form"):
        P.project(keep, method="fourier-motzkin")
    R = P.project(keep)  # "auto": the vertex route where Fourier–Motzkin refuses
    assert R.dim == 3
    assert rempc.certify.projection(P, keep, R).holds()
    # independently: scipy's halfspace intersection (0 is interior), projected vertices
    V = HalfspaceIntersection(np.hstack([H, -h[:, None]]), np.zeros(4)).intersections[:, keep]
    D = np.random.default_rng(7).normal(size=(200, 3))
    ref = (D @ V.T).max(axis=1)
    got = np.asarray(R.support(D))
    np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max())
    # method="vertex" asked for explicitly gives the same set
    np.testing.assert_allclose(
        np.asarray(P.project(keep, method="vertex").support(D)), got, rtol=1e-10, atol=1e-12
    )


def test_elimination_with_histories_projects_a_once_refused_facet_rich_source():
    """6-D, 60 facets onto 3-D: refused by the row bound before the elimination carried the
    histories of its rows (Chernikov's rules); now Fourier–Motzkin answers, irredundant."""
    from scipy.spatial import HalfspaceIntersection

    H, h = _facet_rich(6, 60, 6060)
    P = rempc.Polytope(H, h)
    keep = [0, 1, 2]
    R = P.project(keep, method="fourier-motzkin")
    assert rempc.certify.projection(P, keep, R).holds()
    assert R.minimal().n_facets == R.n_facets
    V = HalfspaceIntersection(np.hstack([H, -h[:, None]]), np.zeros(6)).intersections[:, keep]
    D = np.random.default_rng(7).normal(size=(200, 3))
    ref = (D @ V.T).max(axis=1)
    np.testing.assert_allclose(
        np.asarray(R.support(D)), ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max()
    )
    assert P.project(keep, method="vertex").n_facets == R.n_facets


def test_vertex_route_of_empty_and_flat_sources():
    E = rempc.Polytope([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], [-1.0, 0.0])
    R = E.project([0, 1], method="vertex")
    assert R.dim == 2 and R.is_empty()
    F = rempc.Polytope(np.vstack([np.eye(3), -np.eye(3)]), [1.0, 1.0, 0.0, 1.0, 1.0, 0.0])
    for keep in ([0, 2], [0, 1, 2]):
        R = F.project(keep, method="vertex")
        assert rempc.certify.projection(F, keep, R).holds()
        D = np.random.default_rng(10).normal(size=(50, len(keep)))
        np.testing.assert_allclose(
            np.asarray(R.support(D)), np.asarray(F.project(keep).support(D)), atol=1e-12
        )


def test_image_of_a_facet_rich_source_takes_the_certified_vertex_route():
    from scipy.spatial import HalfspaceIntersection

    H, h = _facet_rich(4, 200, 4200)
    P = rempc.Polytope(H, h)
    M = np.random.default_rng(8).normal(size=(3, 4))
    R = M @ P  # the projection inside refuses by its row bound; the vertex route answers
    assert rempc.certify.image(P, M, R).holds()
    V = HalfspaceIntersection(np.hstack([H, -h[:, None]]), np.zeros(4)).intersections @ M.T
    D = np.random.default_rng(9).normal(size=(200, 3))
    ref = (D @ V.T).max(axis=1)
    np.testing.assert_allclose(
        np.asarray(P.image(M).support(D)), ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max()
    )


def test_minkowski_sum_of_a_facet_rich_source_takes_the_certified_vertex_route():
    """4-D, 40 facets ⊕ a zonotope of 6 generators (and ⊕ that zonotope as an H-polytope):
    the lifted elimination refuses by its row bound, the vertex route answers, certified and
    equal to qhull's hull of the pairwise vertex sums; ``Z + P`` is the same set."""
    from scipy.spatial import HalfspaceIntersection

    H, h = _facet_rich(4, 40, 4040)
    P = rempc.Polytope(H, h)
    Z = rempc.Zonotope(np.zeros(4), 0.1 * np.random.default_rng(11).normal(size=(4, 6)))
    VP = HalfspaceIntersection(np.hstack([H, -h[:, None]]), np.zeros(4)).intersections
    VZ = Z.to_polytope().vertices(backend="qhull")
    D = np.random.default_rng(12).normal(size=(200, 4))
    ref = (D @ VP.T).max(axis=1) + (D @ VZ.T).max(axis=1)
    for Q in (Z, Z.to_polytope()):
        R = P.minkowski_sum(Q)
        assert rempc.certify.minkowski_sum(P, Q, R).holds()
        assert R.minimal().n_facets == R.n_facets
        np.testing.assert_allclose(np.asarray(R.support(D)), ref, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(np.asarray((Z + P).support(D)), ref, rtol=1e-8, atol=1e-9)


def test_minkowski_sum_beyond_both_routes_keeps_the_refusal():
    """6-D, 60 facets ⊕ a box: the sum has tens of thousands of facets, the elimination
    refuses by its row bound, and the vertex route is not tried above 4-D (qhull takes
    minutes on the 188,000 vertex sums and fails), so the typed refusal stands."""
    H, h = _facet_rich(6, 60, 6060)
    P = rempc.Polytope(H, h)
    Q = rempc.Polytope.box(-0.1 * np.ones(6), 0.1 * np.ones(6))
    with pytest.raises(rempc.EliminationTooLargeError, match="would form"):
        P + Q
