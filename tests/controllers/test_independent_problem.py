"""The paper's horizon problem written out independently of the controllers' code: its own
tightening (support of each (C L_j + D M_j) W by enumerating the points of the zonotope W),
its own steady target and its own objective (the residuals' data, not the controller's
cost model or ``objective``), solved by CasADi + IPOPT; the step's optimum (native, and
the casadi backend's) must equal it, for one controller of each terminal kind (steady
state, fixed x_N, none)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rempc.controllers import CtEmpc, CtEmpcD, CtTempc

ca = pytest.importorskip("casadi")

RTOL = 1e-6


def _economic(cost, z, p):
    """l(z, p) = Σ w (zᵀQz + qᵀz + c − p[param])², from the residuals' data."""
    total = 0
    for r in cost.terms:
        val = ca.mtimes([z.T, ca.DM(r.Q), z]) + ca.dot(ca.DM(r.q), z) + r.c
        if r.param is not None:
            val = val - p[r.param]
        total = total + r.weight * val**2
    return total


def _offsets(model, L, M, N, eps):
    H, h = np.asarray(model.Y.H), np.asarray(model.Y.h)
    G = np.asarray(model.W.generators).reshape(model.n, -1)
    pts = (
        np.asarray(model.W.center)
        + np.array(list(itertools.product([-1.0, 1.0], repeat=G.shape[1]))) @ G.T
    )
    out = [h]
    for j in range(N):
        if j < len(M):
            E = model.C @ L[j] + model.D @ M[j]
            out.append(out[-1] - (pts @ E.T @ H.T).max(axis=0))
        else:
            out.append(out[-1])
    return H, np.array(out), out[-1] - eps * np.abs(H).sum(axis=1)


def _solve(f, g, lbg, ubg, w, w0):
    nlp = {"x": ca.vertcat(*w), "f": f, "g": ca.vertcat(*g)}
    s = ca.nlpsol(
        "s",
        "ipopt",
        nlp,
        {
            "ipopt.print_level": 0,
            "print_time": 0,
            "ipopt.tol": 1e-12,
            "ipopt.constr_viol_tol": 1e-12,
            "ipopt.sb": "yes",
        },
    )
    sol = s(x0=w0, lbg=lbg, ubg=ubg)
    assert s.stats()["success"], s.stats()["return_status"]
    return float(sol["f"]), np.asarray(sol["x"]).ravel()


def _target(model, cost, H, hs, p):
    n, m = model.n, model.m
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    g = [
        x - ca.DM(model.A) @ x - ca.DM(model.B) @ u,
        ca.DM(H) @ (ca.DM(model.C) @ x + ca.DM(model.D) @ u),
    ]
    lbg = np.r_[np.zeros(n), -np.inf * np.ones(len(hs))]
    ubg = np.r_[np.zeros(n), hs]
    _, sol = _solve(_economic(cost, ca.vertcat(x, u), p), g, lbg, ubg, [x, u], np.zeros(n + m))
    return sol[:n], sol[n:]


def _horizon(kind, model, cost, H, off, hs, N, x0, p, xs, us, QV):
    n, m = model.n, model.m
    A, B, C, D = (ca.DM(a) for a in (model.A, model.B, model.C, model.D))
    U = [ca.SX.sym(f"u{j}", m) for j in range(N)]
    X = [ca.DM(x0)]
    for j in range(N):
        X.append(A @ X[-1] + B @ U[j])
    g, lbg, ubg = [], [], []
    for j in range(N):
        g.append(ca.DM(H) @ (C @ X[j] + D @ U[j]))
        lbg += [-np.inf] * len(off[j])
        ubg += list(off[j])
    w, f = list(U), 0
    if kind == "steady":
        xa, ua = X[N], U[N - 1]
        g += [xa - A @ xa - B @ ua, ca.DM(H) @ (C @ xa + D @ ua)]
        lbg += [0.0] * n + [-np.inf] * len(hs)
        ubg += [0.0] * n + list(hs)
        for j in range(N):
            f += _economic(cost, ca.vertcat(X[j] - xa + xs, U[j] - ua + us), p)
        t = ca.SX.sym("t", n + m)  # the 1-norm by slacks
        w.append(t)
        dev = QV * ca.vertcat(xa - xs, ua - us)
        g += [t - dev, t + dev]
        lbg += [0.0] * (2 * (n + m))
        ubg += [np.inf] * (2 * (n + m))
        f += ca.sum1(t)
    else:
        for j in range(N):
            f += _economic(cost, ca.vertcat(X[j], U[j]), p)
        if kind == "fixed":
            g.append(X[N] - ca.DM(xs))
            lbg += [0.0] * n
            ubg += [0.0] * n
    w0 = np.zeros(N * m + (n + m if kind == "steady" else 0))
    return _solve(f, g, lbg, ubg, w, w0), f, ca.vertcat(*w)


@pytest.mark.parametrize(
    ("cls", "kind"), [(CtTempc, "steady"), (CtEmpcD, "fixed"), (CtEmpc, "none")]
)
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("backend", ["native", "casadi"])
def test_step_solves_the_independent_problem(helpers, cls, kind, seed, backend):
    if backend == "native" and not helpers.native_available():
        pytest.skip("the native MpcSolver is not built")
    model, cost = helpers.random_instance(seed)
    N, eps, QV, p = 8, 1e-6, 5.0, np.array([0.4])
    ctrl = cls(model, cost, N=N, QV=QV, RV=QV, eps=eps, feedback="deadbeat", backend=backend)
    F = ctrl.feedback.source
    H, off, hs = _offsets(model, F.L, F.M, N, eps)
    xs, us = _target(model, cost, H, hs, p)
    rng = np.random.default_rng(seed)
    x0 = xs + rng.normal(scale=1.0, size=model.n)
    res = ctrl.step(x0, p)
    assert res.fallback == "none" and res.status == "solved", res
    np.testing.assert_allclose(res.target[0], xs, atol=1e-6)
    (_, w_ref), f, wsym = _horizon(kind, model, cost, H, off, hs, N, x0, p, xs, us, QV)
    objective = ca.Function("f", [wsym], [f])

    def value(U):
        """This file's objective of a plan, the 1-norm slacks at their exact values."""
        w = list(U.ravel())
        if kind == "steady":
            x = x0
            for u in U:
                x = model.A @ x + model.B @ u
            w += list(np.abs(QV * np.r_[x - xs, U[-1] - us]))
        return float(objective(np.array(w)))

    j_ref = value(w_ref[: N * model.m].reshape(N, model.m))
    j_native = value(res.u_pred)
    assert abs(j_native - j_ref) <= RTOL * max(abs(j_ref), 1e-8), (j_native, j_ref)
    # and the native plan satisfies this file's constraints
    X, U = res.x_pred, res.u_pred
    for j in range(N):
        y = model.C @ X[j] + model.D @ U[j]
        assert (H @ y - off[j]).max() <= 1e-7
