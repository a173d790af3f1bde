"""The reduced model: equilibria, AD derivatives, one-step prediction error, coordinates."""

import numpy as np
import pytest

from rempc.engine import Genset, reduce
from rempc.errors import DimensionError, DomainError, InvalidArgumentError


@pytest.mark.parametrize("power", [20.0, 40.0, 57.0])
def test_reduced_equilibria_equal_full_equilibria(genset, optimal, power):
    ss = optimal[power]
    rm = reduce(genset, ss)
    assert np.allclose(rm.x_full_op, ss.x, rtol=1e-9)
    assert np.allclose(rm.rhs(rm.x_op, rm.u_op), 0.0, atol=1e-7)
    p_im, p_em = rm.manifold(rm.x_op, rm.u_op)
    assert p_im == pytest.approx(ss.x[1], rel=1e-9) and p_em == pytest.approx(ss.x[2], rel=1e-9)
    assert rm.step(rm.x_op, rm.u_op) == pytest.approx(rm.x_op, rel=1e-9)
    i = rm.output_names.index("power")
    assert rm.y_op[i] == pytest.approx(power * 1e3, rel=1e-9)


def test_ad_jacobians_match_finite_differences(reduced):
    rm = reduced
    z0 = rm.z_op
    J = np.zeros((3, 6))
    for i in range(6):
        h = 1e-5 * max(1.0, abs(z0[i]))
        dz = np.zeros(6)
        dz[i] = h
        J[:, i] = (
            rm.rhs(z0[:3] + dz[:3], z0[3:] + dz[3:]) - rm.rhs(z0[:3] - dz[:3], z0[3:] - dz[3:])
        ) / (2 * h)
    J_ad = np.c_[rm.Ac, rm.Bc]
    scale = np.abs(J_ad).max(axis=1, keepdims=True)
    assert np.max(np.abs(J - J_ad) / scale) < 1e-6
    # output rows too (tau_eng, mdot_f, afr_margin)
    for name in ("tau_eng", "mdot_f", "afr_margin"):
        c, d, y0 = rm.output(name)
        row = np.r_[c, d]
        fd = np.zeros(6)
        for i in range(6):
            h = 1e-5 * max(1.0, abs(z0[i]))
            dz = np.zeros(6)
            dz[i] = h
            yp = getattr(rm.nonlinear_outputs(z0[:3] + dz[:3], z0[3:] + dz[3:]), name)
            ym = getattr(rm.nonlinear_outputs(z0[:3] - dz[:3], z0[3:] - dz[3:]), name)
            fd[i] = (yp - ym) / (2 * h)
        assert np.max(np.abs(fd - row)) < 1e-6 * np.max(np.abs(row))
        assert y0 == pytest.approx(getattr(rm.nonlinear_outputs(z0[:3], z0[3:]), name), rel=1e-9)


def test_discrete_matrices_have_the_expected_structure(reduced):
    A, B = reduced.A, reduced.B
    assert A.shape == (3, 3) and B.shape == (3, 3)
    assert A[2, 2] == pytest.approx(np.exp(-1.0), rel=1e-9)
    assert B[2, 2] == pytest.approx(1 - np.exp(-1.0), rel=1e-9)
    assert np.allclose(A[2, :2], 0.0) and np.allclose(B[2, :2], 0.0, atol=1e-12)
    # magnitudes of docs/genset.md §5 (the engine-speed row scales with 1 / J_e: the
    # quoted pair was for a bare engine of 0.6 kg m²)
    j = reduced.genset.params.J_e / 0.6
    assert 0.9 < A[0, 0] < 1.0 and 0.6 < A[1, 1] < 0.95
    assert 30 / j < B[0, 0] < 200 / j and -0.5 / j < B[0, 1] < -0.05 / j
    assert np.all(np.abs(np.linalg.eigvals(A)) < 1.0)
    tc = reduced.time_constants()
    assert tc[0] == pytest.approx(0.1, rel=1e-6) and 0.3 < tc[1] < 0.8 and 2.0 * j < tc[2] < 8.0 * j


def test_one_step_prediction_error_is_small_but_nonzero(genset, reduced):
    rm = reduced
    rng = np.random.default_rng(3)
    lim = genset.limits
    x = rm.x_full_op.copy()
    u_prev = rm.u_op.copy()
    errs, moves = [], []
    for _ in range(60):
        du = rng.uniform([-0.03, -15.0, -4.0], [0.03, 15.0, 4.0])
        u = np.clip(u_prev + du, lim.u_lower, lim.u_upper)
        u = 0.8 * u + 0.2 * rm.u_op  # stay near the operating point
        x1 = genset.step(x, u, rm.dt)
        xr, xr1 = rm.project(x), rm.project(x1)
        errs.append(xr1 - rm.predict(xr, u))
        moves.append(xr1 - xr)
        x, u_prev = x1, u
    W = np.abs(np.array(errs))
    M = np.abs(np.array(moves))
    assert np.all(W.max(axis=0)[:2] > 0.0)  # model error exists (this is what W covers)
    assert W.max(axis=0)[0] < 0.5 * M.max(axis=0)[0]
    assert W.max(axis=0)[1] < 0.5 * M.max(axis=0)[1]
    assert W.max(axis=0)[2] < 1e-9  # the VGT actuator is linear


def test_coordinates_round_trip_and_affine_rows(reduced):
    rm = reduced
    x = rm.x_op + np.array([5.0, 300.0, 1.0])
    u = rm.u_op + np.array([0.01, -5.0, 0.5])
    dx, du = rm.to_deviation(x, u)
    xa, ua = rm.to_absolute(dx, du)
    assert np.allclose(xa, x) and np.allclose(ua, u)
    z = np.r_[x, u]
    for name in ("omega_e", "tau_eng", "mdot_f"):
        row_a, off_a = rm.affine(name, "absolute")
        row_d, off_d = rm.affine(name, "deviation")
        assert row_a @ z + off_a == pytest.approx(row_d @ np.r_[dx, du] + off_d)
    row, off = rm.affine("omega_e")
    assert np.allclose(row, [1, 0, 0, 0, 0, 0]) and off == pytest.approx(0.0, abs=1e-12)
    # power ~ omega_e * tau_eng: product of two affine outputs matches the nonlinear power
    rw, ow = rm.affine("omega_e")
    rt, ot = rm.affine("tau_eng")
    p_lin = (rw @ z + ow) * (rt @ z + ot)
    assert p_lin == pytest.approx(rm.nonlinear_outputs(x, u).power, rel=5e-3)


def test_linear_model_parts(reduced):
    parts = reduced.linear_model_parts()
    assert set(parts) >= {"A", "B", "C", "D", "dt", "x_op", "u_op", "y_op", "output_names"}
    assert parts["C"].shape == (len(parts["output_names"]), 3)
    with pytest.raises(InvalidArgumentError):
        reduced.linear_model_parts(augmented=True)


def test_reduce_bad_arguments(genset, reduced):
    with pytest.raises(InvalidArgumentError):
        reduce("genset", 40.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError):
        reduce(genset, "40 kW")
    with pytest.raises(DimensionError):
        reduce(genset, (np.zeros(4), np.zeros(3)))
    with pytest.raises(InvalidArgumentError, match="dt"):
        reduce(genset, reduced.genset.steady_state(40.0), dt=-0.1)
    with pytest.raises(DimensionError):
        reduced.rhs(np.zeros(2), reduced.u_op)
    with pytest.raises(DimensionError):
        reduced.step(reduced.x_op, [np.nan, 0, 70])
    with pytest.raises(DomainError):
        reduced.rhs(np.array([-1.0, 8000.0, 70.0]), reduced.u_op)
    with pytest.raises(InvalidArgumentError):
        reduced.output("torque")


def test_reduce_default_operating_point_is_mid_power():
    g = Genset()
    rm = reduce(g)
    assert rm.y_op[rm.output_names.index("power")] == pytest.approx(38.5e3, rel=1e-9)
