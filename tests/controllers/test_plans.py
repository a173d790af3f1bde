"""Every returned plan satisfies the tightened constraints, the dynamics and the terminal
condition; the tightening itself is checked by the definition of the Pontryagin difference."""

from __future__ import annotations

import numpy as np
import pytest

from rempc.controllers import CtEmpc, CtEmpcD, CtTempc, CtTempcH, CtTmpc, Tempc

TOL = 1e-6


def check_tightening(ctrl, pontryagin):
    """The controller's offsets are the tightening of Y, by the definition of the Pontryagin
    difference: ``Y_{j+1} = Y_j ⊖ (C L_j + D M_j) W``, ``Y^s = Y_N ⊖ B_eps``."""
    m = ctrl.model
    H = np.asarray(m.Y_model.H)
    np.testing.assert_array_equal(ctrl.normals, H)
    np.testing.assert_array_equal(ctrl.offsets[0], np.asarray(m.Y_model.h))
    rng = np.random.default_rng(0)
    if m.is_nominal or not ctrl._tighten:
        np.testing.assert_array_equal(ctrl.offsets, np.tile(m.Y_model.h, (ctrl.N + 1, 1)))
    else:
        W = pontryagin.zonotope_vertices(m.W.center, m.W.generators)
        V = [
            W @ (m.C @ ctrl.feedback.L[j] + m.D @ ctrl.feedback.M[j]).T
            if j < ctrl.feedback.N_np
            else np.zeros((1, H.shape[1]))
            for j in range(ctrl.N)
        ]
        for j in range(ctrl.N):
            pontryagin.check(H, ctrl.offsets[j], ctrl.offsets[j + 1], V[j], rng)
    l_out = H.shape[1]
    box = pontryagin.zonotope_vertices(np.zeros(l_out), ctrl.eps * np.eye(l_out))
    pontryagin.check(H, ctrl.offsets[ctrl.N], ctrl.steady_offsets, box, rng)


def check_plan(ctrl, res, x_hat):
    m = ctrl.model
    X = res.x_pred - m.x_offset
    U = res.u_pred - m.u_offset
    assert np.allclose(X[0], m.to_model_state(x_hat), atol=1e-9)
    scale = 1 + np.abs(X).max()
    assert np.abs(X[1:] - X[:-1] @ m.A.T - U @ m.B.T).max() <= TOL * scale
    Y = X[:-1] @ m.C.T + U @ m.D.T
    assert np.allclose(Y + m.y_offset, res.y_pred, atol=1e-9)
    H = ctrl.normals
    off, steady = ctrl.offsets, ctrl.steady_offsets
    viol = (Y @ H.T - off[: ctrl.N]) / np.maximum(1, np.abs(off[: ctrl.N]))
    assert viol.max() <= TOL
    xs, _ = (v - o for v, o in zip(res.target, (m.x_offset, m.u_offset), strict=True))
    if ctrl._terminal == "steady":
        xa, ua = X[-1], U[-1]
        assert np.abs(xa - m.A @ xa - m.B @ ua).max() <= TOL * scale
        assert (H @ (m.C @ xa + m.D @ ua) - steady).max() <= TOL * max(1, np.abs(steady).max())
    elif ctrl._terminal == "fixed":
        assert np.abs(X[-1] - xs).max() <= TOL * scale


@pytest.mark.parametrize("cls", [CtTempc, CtTempcH, Tempc, CtEmpc, CtEmpcD, CtTmpc])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_plan_is_certified(helpers, pontryagin, cls, seed):
    model, cost = helpers.random_instance(seed)
    ctrl = cls(model, cost, N=6, feedback="deadbeat" if seed == 0 else "optimal")
    check_tightening(ctrl, pontryagin)
    rng = np.random.default_rng(seed)
    target = ctrl.target_model([1.0])
    x = target[1] + model.x_offset
    for k in range(8):
        p = [1.0 if k < 4 else -0.5]
        res = ctrl.step(x, p)
        assert res.hard_status in ("solved", "infeasible")
        # the soft problem only where the hard one is infeasible (CT-EMPC-D after the change
        # of request); every hard plan is certified
        assert (res.fallback == "soft") <= res.hard_infeasible
        if res.fallback == "none":
            check_plan(ctrl, res, x)
        w = helpers.draw_w(rng, 0.01 * np.ones(model.n))
        x = model.next_state(x, res.u, w)


def test_fast_certificate_equals_reference_implementation(helpers):
    from rempc.controllers import plan_report

    model, cost = helpers.random_instance(4)
    for cls in (CtTempc, CtEmpcD, CtEmpc):
        ctrl = cls(model, cost, N=5)
        rng = np.random.default_rng(0)
        for _ in range(5):
            X, U = rng.normal(size=(6, model.n)), rng.normal(size=(5, model.m))
            xs = rng.normal(size=model.n)
            a = ctrl.certify(X, U, xs)
            b = plan_report(
                model.A,
                model.B,
                model.C,
                model.D,
                ctrl.normals,
                ctrl.offsets[:5],
                ctrl.steady_offsets,
                X,
                U,
                ctrl._terminal,
                xs,
            )
            assert a.keys() == b.keys()
            assert all(np.isclose(a[k], b[k], rtol=1e-12, atol=1e-15) for k in a)
