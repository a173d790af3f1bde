"""Smoke-limit polytope and the output constraint set."""

import numpy as np
import pytest

from rempc.engine import KRPM, RPM, afr_polytope, constraints, reduce, smoke_limit_t_delta
from rempc.errors import InvalidArgumentError

LAMBDA_TOL = 0.01  # stated tolerance on lambda for admitted grid points


def test_every_admitted_grid_point_keeps_lambda(genset, afr):
    """Independent check with the full model's lambda on the quasi-steady manifold."""
    lim = genset.limits
    we = np.linspace(*lim.omega_e, 17)
    wt = np.linspace(*lim.omega_t, 15)
    td = np.linspace(*lim.t_delta, 21)
    WE, WT, TD = np.meshgrid(we, wt, td, indexing="ij")
    z = np.stack([WE, WT, 70 + 0 * WE, TD, 100 + 0 * WE, 70 + 0 * WE], axis=-1)
    adm = afr.contains(z)
    phi = smoke_limit_t_delta(genset, WE[..., 0], WT[..., 0])[..., None] + 0 * TD
    valid = np.isfinite(phi)
    lam = 1.4 * (phi - 0.2) / (TD - 0.2)
    assert np.all(lam[adm & valid] >= 1.4 - LAMBDA_TOL)
    kept = (adm & valid & (lam >= 1.4)).sum() / (valid & (lam >= 1.4)).sum()
    assert kept > 0.6, kept
    assert afr.kept_fraction > 0.6
    assert afr.min_lambda >= 1.4 - afr.tol


def test_admitted_points_have_lambda_in_the_full_model(genset, afr, reduced):
    rng = np.random.default_rng(0)
    lim = genset.limits
    n_ok = 0
    for _ in range(40):
        x = np.array([rng.uniform(*lim.omega_e), rng.uniform(60, 130) * KRPM, 70.0])
        u = np.array([rng.uniform(*lim.t_delta), 150.0, 70.0])
        if not afr.contains(np.r_[x, u]):
            continue
        lam = reduced.nonlinear_outputs(x, u).lam
        assert lam >= 1.4 - LAMBDA_TOL
        n_ok += 1
    assert n_ok > 10


def test_polytope_arrays_and_deviation_form(afr, reduced):
    assert afr.H.shape == (afr.h.shape[0], 6)
    assert np.allclose(afr.H[:, [2, 4, 5]], 0.0) and np.allclose(afr.H[:, 3], 1.0)
    H, h_dev = afr.deviation(reduced.z_op)
    dz = np.array([3.0, 200.0, 1.0, -0.01, 4.0, 1.0])
    assert np.all((H @ (reduced.z_op + dz) <= afr.h) == (H @ dz <= h_dev))
    with pytest.raises(InvalidArgumentError):
        afr.deviation(np.zeros(5))
    with pytest.raises(InvalidArgumentError):
        afr_polytope(reduced.genset, n_planes=0)
    with pytest.raises(InvalidArgumentError):
        afr_polytope(reduced.genset, points=np.zeros((2, 3)))
    p2 = afr_polytope(reduced.genset, points=[[1700 * RPM, 90 * KRPM], [2000 * RPM, 110 * KRPM]])
    assert p2.H.shape == (2, 6)


@pytest.mark.parametrize("power", [20.0, 40.0])
def test_optimal_steady_states_satisfy_the_output_set(genset, optimal, reduced, afr, power):
    oc = constraints(reduced, afr)
    ss = optimal[power]
    dx, du = reduced.to_deviation(ss.x[[0, 3, 4]], ss.u)
    assert oc.satisfied(dx, du, du, tol=1e-7)


def test_high_power_has_an_admissible_steady_state_at_almost_optimal_fuel(
    genset, optimal, reduced, afr
):
    """At 57 kW the fuel-optimal plant point sits on λ = 1.4, which an inner polytope can cut
    off; a steady state inside the output set must still deliver the power for at most 0.5 %
    more fuel."""
    oc = constraints(reduced, afr)
    best = optimal[57.0]
    admissible = []
    for rpm in (1600.0, 1700.0, 1800.0, 1900.0, 2000.0):
        ss = genset.steady_state(57.0, speed_rpm=rpm)
        dx, du = reduced.to_deviation(ss.x[[0, 3, 4]], ss.u)
        if oc.satisfied(dx, du, du, tol=1e-7):
            admissible.append(ss.mdot_f)
    assert admissible and min(admissible) <= 1.005 * best.mdot_f


def test_output_constraints_layout(reduced, afr):
    oc = constraints(reduced, afr)
    n_afr = afr.H.shape[0]
    assert oc.output_names == (
        "omega_e",
        "omega_t",
        "t_delta",
        "tau_load",
        "u_vgt",
        *(f"afr_{k}" for k in range(n_afr)),
        "du_vgt",
    )
    l = len(oc.output_names)
    assert oc.C.shape == oc.D.shape == oc.C_prev.shape == (l, 3)
    assert oc.H.shape == (len(oc.row_names), l) == (len(oc.h), l)
    assert oc.needs_u_prev.tolist() == [False] * (l - 1) + [True]
    assert oc.row_uses_u_prev.sum() == 2
    # absolute and deviation offsets agree
    assert np.allclose(oc.h, oc.h_abs - oc.H @ oc.y_op)
    # the slew row: +-5 % per step
    i = oc.output_names.index("du_vgt")
    assert np.allclose(oc.D[i], [0, 0, 1]) and np.allclose(oc.C_prev[i], [0, 0, -1])
    du = np.array([0.0, 0.0, 6.0])
    assert not oc.satisfied(np.zeros(3), du, np.zeros(3))
    assert oc.satisfied(np.zeros(3), du, np.array([0.0, 0.0, 2.0]))
    Ct, Dt = oc.augmented()
    assert Ct.shape == (l, 6) and Dt.shape == (l, 3)
    ns = oc.without_slew()
    assert "du_vgt" not in ns.output_names and ns.H.shape == (len(oc.row_names) - 2, l - 1)
    # bound rows in rad/s
    r = oc.row_names.index("omega_e <= 261.8 rad/s (2500 rpm)")
    assert oc.h_abs[r] == pytest.approx(2500 * RPM)


def test_linear_model_parts_with_constraints(reduced, afr):
    oc = constraints(reduced, afr)
    p = reduced.linear_model_parts(oc)
    assert p["C"].shape[0] == p["H"].shape[1] and p["H"].shape[0] == p["h"].shape[0]
    assert "du_vgt" not in p["output_names"]
    pa = reduced.linear_model_parts(oc, augmented=True)
    assert pa["A"].shape == (6, 6) and pa["B"].shape == (6, 3) and pa["C"].shape[1] == 6
    assert np.allclose(pa["A"][3:, :], 0.0) and np.allclose(pa["B"][3:], np.eye(3))


def test_constraints_bad_arguments(reduced, genset):
    with pytest.raises(InvalidArgumentError):
        constraints("model")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError):
        constraints(reduced, afr="poly")  # type: ignore[arg-type]
    rm = reduce(genset, reduced.genset.steady_state(40.0), dt=0.05)
    with pytest.raises(InvalidArgumentError, match="slew"):
        constraints(rm)
    assert constraints(rm, slew=False).needs_u_prev.sum() == 0
