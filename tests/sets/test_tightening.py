"""Whole-horizon tightening, checked by the definition of the Pontryagin difference (eq. 4–5)."""

from __future__ import annotations

import numpy as np
import pytest

import rempc


def _check_by_inclusion(pontryagin, T, Y, W, C, D, F, N, eps, rng):
    """Each ``Y_{j+1}`` is ``Y_j ⊖ (C L_j + D M_j) W`` and ``Y^s = Y_N ⊖ B_eps``, checked by
    the definition of the difference (points plus vertices), not by its formula."""
    V = pontryagin.zonotope_vertices(W.center, W.generators)
    l_out = C.shape[0]
    for j in range(N):
        E = C @ F.L[j] + D @ F.M[j] if j < F.N_np else np.zeros((l_out, C.shape[1]))
        pontryagin.check(Y.H, T.offsets[j], T.offsets[j + 1], V @ E.T, rng)
    if eps > 0:
        box = pontryagin.zonotope_vertices(np.zeros(l_out), eps * np.eye(l_out))
        pontryagin.check(Y.H, T.offsets[N], T.steady, box, rng)


def _system(rng, n=3, m=2, l_out=5):
    A = rng.standard_normal((n, n)) * 0.6
    B = rng.standard_normal((n, m))
    C = np.vstack([np.eye(n), np.zeros((l_out - n, n))])
    D = np.vstack([np.zeros((n, m)), np.eye(m)])[:l_out]
    return A, B, C, D


@pytest.mark.parametrize("method", ["deadbeat", "optimal"])
def test_offsets_match_reference_and_are_nested(method, rng, pontryagin):
    A, B, C, D = _system(rng)
    Y = rempc.Polytope.box(-10 * np.ones(5), 10 * np.ones(5))
    Y = Y.intersect(rempc.Polytope(rng.standard_normal((6, 5)), 8 * np.ones(6)))
    W = rempc.Zonotope(0.01 * rng.standard_normal(3), 0.05 * rng.standard_normal((3, 4)))
    kw = {} if method == "deadbeat" else {"C": C, "D": D, "Y": Y, "W": W, "N_np": 2}
    F = rempc.nilpotent_feedback(A, B, method, **kw)
    N, eps = 10, 1e-3
    T = rempc.tighten(Y, W, C, D, F, N, eps=eps)
    assert T.offsets.shape == (N + 1, Y.n_facets)
    assert T.N == N
    _check_by_inclusion(pontryagin, T, Y, W, C, D, F, N, eps, rng)
    np.testing.assert_array_equal(T.offsets[0], Y.h)
    # nested when 0 ∈ W
    Wc = rempc.Zonotope(np.zeros(3), W.generators)
    Tc = rempc.tighten(Y, Wc, C, D, F, N)
    assert np.all(np.diff(Tc.offsets, axis=0) <= 0)
    S = T.stage(4)
    np.testing.assert_allclose(S.h, T.offsets[4], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(S.H, Y.H, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(T.steady_set().h, T.steady, rtol=1e-15, atol=1e-15)
    assert T.Y is Y or np.array_equal(T.Y.h, Y.h)


def test_optimal_longer_than_minimal_length(rng, pontryagin):
    A, B, C, D = _system(rng)
    Y = rempc.Polytope.box(-10 * np.ones(5), 10 * np.ones(5))
    Y = Y.intersect(rempc.Polytope(rng.standard_normal((6, 5)), 8 * np.ones(6)))
    W = rempc.Zonotope(0.01 * rng.standard_normal(3), 0.05 * rng.standard_normal((3, 4)))
    F = rempc.nilpotent_feedback(A, B, "optimal", C=C, D=D, Y=Y, W=W, N_np=3)
    assert F.N_np == 3
    T = rempc.tighten(Y, W, C, D, F, 8)
    _check_by_inclusion(pontryagin, T, Y, W, C, D, F, 8, 0.0, rng)


def test_polytope_disturbance_matches_zonotope(rng):
    A, B, C, D = _system(rng)
    Y = rempc.Polytope.box(-5 * np.ones(5), 5 * np.ones(5))
    F = rempc.nilpotent_feedback(A, B)
    lo, hi = -0.1 * np.ones(3), np.array([0.1, 0.2, 0.05])
    Tz = rempc.tighten(Y, rempc.Zonotope.box(lo, hi), C, D, F, 6)
    Tp = rempc.tighten(Y, rempc.Polytope.box(lo, hi), C, D, F, 6)
    np.testing.assert_allclose(Tp.offsets, Tz.offsets, rtol=1e-12, atol=1e-12)


def test_empty_stage_names_stage_facet_and_certificate(rng, pontryagin):
    A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
    C, D = np.vstack([np.eye(2), np.zeros((1, 2))]), np.array([[0.0], [0.0], [1.0]])
    Y = rempc.Polytope.box([-1.0, -1.0, -0.1], [1.0, 1.0, 0.1])
    W = rempc.Zonotope.box([-0.5, -0.5], [0.5, 0.5])
    F = rempc.nilpotent_feedback(A, B)
    with pytest.raises(rempc.EmptySetError) as info:
        rempc.tighten(Y, W, C, D, F, N=5)
    e = info.value
    assert e.stage is not None and 1 <= e.stage <= 5
    assert e.facet is not None and 0 <= e.facet < Y.n_facets
    assert str(e.stage) in str(e)
    # the empty stage's offsets, independently: the last non-empty stage shrunk by the
    # support of E W, the maximum over the enumerated points of W
    prev = Y.h if e.stage == 1 else rempc.tighten(Y, W, C, D, F, N=e.stage - 1).offsets[-1]
    j = e.stage - 1
    E = C @ F.L[j] + D @ F.M[j] if j < F.N_np else np.zeros_like(C)
    V = pontryagin.zonotope_vertices(W.center, W.generators)
    stage_h = prev - (V @ E.T @ Y.H.T).max(axis=0)
    y = np.asarray(e.certificate)
    assert np.all(y >= 0)
    assert np.abs(y @ Y.H).max() <= 1e-12 * np.abs(y).max()
    assert y @ stage_h < 0


def test_zero_disturbance_is_identity(rng):
    A, B, C, D = _system(rng)
    Y = rempc.Polytope.box(-np.ones(5), np.ones(5))
    F = rempc.nilpotent_feedback(A, B)
    T = rempc.tighten(Y, rempc.Zonotope(np.zeros(3), np.zeros((3, 0))), C, D, F, 4)
    np.testing.assert_array_equal(T.offsets, np.tile(Y.h, (5, 1)))


def test_argument_errors(rng):
    A, B, C, D = _system(rng)
    Y = rempc.Polytope.box(-np.ones(5), np.ones(5))
    W = rempc.Zonotope.box(-0.1 * np.ones(3), 0.1 * np.ones(3))
    F = rempc.nilpotent_feedback(A, B)
    with pytest.raises(rempc.DimensionError, match="C"):
        rempc.tighten(Y, W, C[:, :2], D, F, 4)
    with pytest.raises(TypeError, match="feedback"):
        rempc.tighten(Y, W, C, D, "deadbeat", 4)
    with pytest.raises(TypeError, match="W"):
        rempc.tighten(Y, np.ones(3), C, D, F, 4)
    with pytest.raises(rempc.RempcError):
        rempc.tighten(Y, W, C, D, F, 4, eps=np.nan)
