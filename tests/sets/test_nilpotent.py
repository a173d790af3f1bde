"""Nilpotent feedback: the recursion, nilpotency and LP optimality (checked against scipy)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

import rempc


def _check_recursion(A, B, F):
    L, M = F.L, F.M
    n, m = A.shape[0], B.shape[1]
    assert L.shape == (F.N_np + 1, n, n)
    assert M.shape == (F.N_np, m, n)
    np.testing.assert_array_equal(L[0], np.eye(n))
    for j in range(F.N_np):
        np.testing.assert_allclose(L[j + 1], A @ L[j] + B @ M[j], atol=1e-9)
    assert np.abs(L[-1]).max() <= 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_deadbeat_is_nilpotent_constant_gain(seed):
    rng = np.random.default_rng(seed)
    n, m = 3, 1 + seed % 3
    A, B = rng.standard_normal((n, n)), rng.standard_normal((n, m))
    F = rempc.nilpotent_feedback(A, B, "deadbeat")
    assert 1 <= F.N_np <= n
    _check_recursion(A, B, F)
    K = F.M[0]
    for j in range(F.N_np):
        np.testing.assert_allclose(F.M[j], K @ F.L[j], atol=1e-8)
    G = rempc.nilpotent_feedback(A, B, N_np=n + 2)
    assert G.N_np == n + 2
    _check_recursion(A, B, G)


def test_engine_like_pair_square_b_is_one_step():
    A = np.array([[0.949, 3.5e-4, -0.054], [15.9, 0.789, 19.6], [0.0, 0.0, 0.368]])
    B = np.array([[94.0, -0.162, -0.033], [2797.0, -1.39, 12.2], [0.0, 0.0, 0.632]])
    F = rempc.nilpotent_feedback(A, B)
    assert F.N_np == 1
    np.testing.assert_allclose(F.M[0], -np.linalg.solve(B, A), rtol=1e-9, atol=1e-12)


def test_uncontrollable_and_impossible_lengths():
    A, B = np.diag([1.0, 2.0]), np.array([[1.0], [0.0]])
    with pytest.raises(rempc.InvalidArgumentError):
        rempc.nilpotent_feedback(A, B)
    Ad, Bd = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
    with pytest.raises(rempc.InvalidArgumentError, match="N_np"):
        rempc.nilpotent_feedback(Ad, Bd, N_np=1)
    Y = rempc.Polytope.box(-np.ones(2), np.ones(2))
    W = rempc.Zonotope.box(-0.1 * np.ones(2), 0.1 * np.ones(2))
    with pytest.raises(rempc.RempcError):
        rempc.nilpotent_feedback(Ad, Bd, "optimal", C=np.eye(2), Y=Y, W=W, N_np=1)
    with pytest.raises(rempc.InvalidArgumentError, match="method"):
        rempc.nilpotent_feedback(Ad, Bd, "lqr")
    with pytest.raises(rempc.InvalidArgumentError, match="Y"):
        rempc.nilpotent_feedback(Ad, Bd, "optimal", C=np.eye(2), W=W)


def _total_tightening(F, C, D, Y, W, w):
    H, G = Y.H, W.generators
    return sum(w @ np.abs(H @ (C @ F.L[j] + D @ F.M[j]) @ G).sum(axis=1) for j in range(F.N_np))


def _scipy_optimal(A, B, C, D, Y, W, N, w):
    """The same LP written independently: variables vec(L_1..L_{N-1}), vec(M_0..M_{N-1}), s."""
    n, m = B.shape
    H, G = Y.H, W.generators
    nf, p = H.shape[0], G.shape[1]
    nL, nM = (N - 1) * n * n, N * m * n
    ns = N * nf * p
    nv = nL + nM + ns

    def L_of(j):  # affine map: vec -> L_j (n x n), as (coef tensor, constant)
        T = np.zeros((n, n, nv))
        c0 = np.zeros((n, n))
        if j == 0:
            c0 = np.eye(n)
        elif j < N:
            base = (j - 1) * n * n
            for a in range(n):
                for b in range(n):
                    T[a, b, base + a * n + b] = 1.0
        return T, c0

    def M_of(j):
        T = np.zeros((m, n, nv))
        base = nL + j * m * n
        for a in range(m):
            for b in range(n):
                T[a, b, base + a * n + b] = 1.0
        return T

    Aeq, beq = [], []
    for j in range(N):
        TL, cL = L_of(j)
        TLn, cLn = L_of(j + 1)
        TM = M_of(j)
        # L_{j+1} - A L_j - B M_j = 0
        coef = TLn - np.einsum("ik,kjv->ijv", A, TL) - np.einsum("ik,kjv->ijv", B, TM)
        const = cLn - A @ cL
        Aeq.append(coef.reshape(n * n, nv))
        beq.append(-const.reshape(n * n))
    Aub, bub = [], []
    cost = np.zeros(nv)
    for j in range(N):
        TL, cL = L_of(j)
        TM = M_of(j)
        # E_j = C L_j + D M_j ; entries of H E_j G are affine in the variables
        TE = np.einsum("ik,kjv->ijv", C, TL) + np.einsum("ik,kjv->ijv", D, TM)
        cE = C @ cL
        coefHEG = np.einsum("fi,ijv,jg->fgv", H, TE, G)
        constHEG = H @ cE @ G
        for f in range(nf):
            for g in range(p):
                s = nL + nM + (j * nf + f) * p + g
                cost[s] = w[f]
                for sign in (1.0, -1.0):
                    row = sign * coefHEG[f, g].copy()
                    row[s] -= 1.0
                    Aub.append(row)
                    bub.append(-sign * constHEG[f, g])
    res = linprog(cost, A_ub=np.array(Aub), b_ub=np.array(bub), A_eq=np.vstack(Aeq),
                  b_eq=np.concatenate(beq), bounds=[(None, None)] * nv, method="highs")
    assert res.status == 0, res.message
    return res.fun


@pytest.mark.parametrize("N_np", [2, 3])
def test_optimal_attains_the_lp_optimum(N_np):
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    C = np.vstack([np.eye(2), np.zeros((1, 2))])
    D = np.array([[0.0], [0.0], [1.0]])
    Y = rempc.Polytope.box([-1.0, -2.0, -3.0], [1.0, 2.0, 3.0])
    W = rempc.Zonotope.box([-0.01, -0.02], [0.01, 0.02])
    w = np.ones(Y.n_facets)
    F = rempc.nilpotent_feedback(A, B, "optimal", C=C, D=D, Y=Y, W=W, N_np=N_np, weights=w)
    _check_recursion(A, B, F)
    ours = _total_tightening(F, C, D, Y, W, w)
    best = _scipy_optimal(A, B, C, D, Y, W, N_np, w)
    assert ours == pytest.approx(best, rel=1e-7, abs=1e-10)
    dead = rempc.nilpotent_feedback(A, B, N_np=N_np)
    assert ours <= _total_tightening(dead, C, D, Y, W, w) + 1e-12


def test_feedback_constructor_checks_recursion():
    A, B = np.array([[2.0]]), np.array([[1.0]])
    F = rempc.NilpotentFeedback(A, B, np.array([[[1.0]], [[0.0]]]), np.array([[[-2.0]]]))
    assert F.N_np == 1
    with pytest.raises(rempc.InvalidArgumentError):
        rempc.NilpotentFeedback(A, B, np.array([[[1.0]], [[0.0]]]), np.array([[[-1.0]]]))
    with pytest.raises(rempc.DimensionError, match="L"):
        rempc.NilpotentFeedback(A, B, np.ones((2, 1)), np.array([[[-2.0]]]))
