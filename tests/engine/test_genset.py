"""The full-order genset: steady states, balances, time constants, integration, errors."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rempc.engine import KRPM, RPM, Genset, GensetParams
from rempc.errors import DimensionError, DomainError, InfeasibleError, InvalidArgumentError

# sanity ranges of docs/genset.md §3 (fixed speed and VGT), loose
SANITY = [
    # P, N, vgt, t_delta, tau, p_im bar, p_em bar, n_t krpm, lambda, mdot_f g/s
    (20, 1500, 65, 0.46, 127, 1.09, 1.18, 55, 2.3, 1.3),
    (40, 2000, 65, 0.58, 191, 1.46, 1.51, 98, 2.0, 2.5),
    (57, 2500, 65, 0.64, 218, 1.98, 2.16, 136, 2.3, 3.7),
]


@pytest.mark.parametrize("power", [20.0, 40.0, 57.0])
def test_optimal_steady_state_inside_every_bound(genset, optimal, power):
    ss = optimal[power]
    lim = genset.limits
    assert ss.x.shape == (5,) and ss.u.shape == (3,)
    assert ss.admissible, ss.violations
    assert ss.power_kw == pytest.approx(power, rel=1e-9)
    assert lim.omega_e[0] - 1e-9 <= ss.x[0] <= lim.omega_e[1] + 1e-9
    assert lim.omega_t[0] <= ss.x[3] <= lim.omega_t[1]
    for j in range(3):
        assert lim.u_lower[j] - 1e-9 <= ss.u[j] <= lim.u_upper[j] + 1e-9
    assert ss.lam >= lim.lambda_min - 1e-6
    assert ss.u[2] == ss.x[4]
    # docs/genset.md §3 magnitudes
    assert 1.0e5 < ss.x[1] < 2.1e5 and 1.1e5 < ss.x[2] < 2.3e5
    assert 0.8e-3 < ss.mdot_f < 4.2e-3
    assert 190.0 < ss.bsfc < 260.0
    assert 0.40 < ss.outputs.eta_ig < 0.45


@pytest.mark.parametrize("row", SANITY)
def test_fixed_speed_steady_states_match_the_sanity_table(genset, row):
    P, N, v, td, tau, pim, pem, nt, lam, mf = row
    ss = genset.steady_state(P, speed_rpm=N, vgt=v)
    assert ss.u[0] == pytest.approx(td, rel=0.08)
    assert ss.u[1] == pytest.approx(tau, rel=0.02)
    assert ss.x[1] / 1e5 == pytest.approx(pim, rel=0.05)
    assert ss.x[2] / 1e5 == pytest.approx(pem, rel=0.05)
    assert ss.turbo_krpm == pytest.approx(nt, rel=0.06)
    assert ss.lam == pytest.approx(lam, rel=0.08)
    assert ss.mdot_f * 1e3 == pytest.approx(mf, rel=0.08)


def test_fuel_optimal_speed_rises_with_power(optimal):
    n20, n40, n57 = (optimal[p].speed_rpm for p in (20.0, 40.0, 57.0))
    assert n20 == pytest.approx(1500.0, abs=30.0)
    assert n20 <= n40 <= n57
    # the mild efficiency dependence moves the optimum off the bound above ~52 kW
    # (docs/genset.md §2, §6): about 1620 rpm at 57 kW
    assert n40 == pytest.approx(1500.0, abs=1.0)
    assert 1600.0 <= n57 <= 2050.0


@pytest.mark.parametrize("power", [20.0, 40.0, 57.0])
def test_mass_and_energy_balances_at_steady_state(genset, optimal, power):
    ss = optimal[power]
    y = ss.outputs
    assert y.W_c == pytest.approx(y.W_ei, rel=1e-8)
    assert y.W_ei + y.W_f == pytest.approx(y.W_t, rel=1e-8)
    assert y.P_t == pytest.approx(y.P_c, rel=1e-7)  # P_t is eta_m P_t
    assert y.tau_eng == pytest.approx(ss.u[1], rel=1e-9)
    assert np.all(np.abs(genset.rhs(ss.x, ss.u)) < np.array([1e-8, 1e-3, 1e-3, 1e-5, 1e-9]))


@pytest.mark.parametrize("power", [20.0, 57.0])
def test_time_constants_are_ordered_as_engine_md_says(genset, optimal, power):
    ss = optimal[power]
    tc = genset.time_constants(ss.x, ss.u)
    taus = [t for t, _ in tc]
    states = [s for _, s in tc]
    assert all(t > 0 for t in taus), "every mode is stable with frozen inputs"
    assert states == ["p_em", "p_im", "x_vgt", "omega_t", "omega_e"]
    assert 4e-3 <= taus[0] <= 13e-3
    assert 15e-3 <= taus[1] <= 27e-3
    assert taus[2] == pytest.approx(0.1, rel=1e-6)
    assert 0.35 <= taus[3] <= 0.75
    # engine speed: 2-7.5 s for a bare engine (J_e 0.6 kg m²), scaled by J_e / 0.6 for the
    # genset's crank, flywheel and rotor (J_e 2.0, docs/genset.md §3)
    j = genset.params.J_e / 0.6
    assert 2.0 * j <= taus[4] <= 7.5 * j


def test_step_matches_radau_at_tight_tolerance(genset, optimal):
    ss = optimal[20.0]
    u = ss.u + np.array([0.3, -20.0, 10.0])  # a big fuel step: lambda drops, turbo spins up
    x = ss.x.copy()
    jac = lambda t, xx: genset.jacobian(xx, u)[0]  # noqa: E731
    scale = np.array([100.0, 1e5, 1e5, 1e4, 10.0])
    for _ in range(5):
        ref = solve_ivp(
            lambda t, xx: genset.rhs(xx, u),
            (0.0, 0.1),
            x,
            method="Radau",
            jac=jac,
            rtol=1e-11,
            atol=1e-9 * scale,
        )
        x_ref = ref.y[:, -1]
        x_rk = genset.step(x, u, 0.1)
        assert np.max(np.abs(x_rk - x_ref) / scale) < 5e-6  # ~1e-6 of the turbo speed
        x = x_ref


def test_step_is_zero_order_hold_and_shapes(genset, optimal):
    ss = optimal[40.0]
    x1 = genset.step(ss.x, ss.u, 0.1)
    assert x1.shape == (5,)
    assert np.allclose(x1, ss.x, rtol=1e-8, atol=1e-6)
    X = genset.simulate(ss.x, np.tile(ss.u, (3, 1)))
    assert X.shape == (4, 5)


def test_outputs_named_fields(genset, optimal):
    ss = optimal[57.0]
    y = genset.outputs(ss.x, ss.u)
    names = ("tau_eng", "power", "mdot_f", "lam", "W_c", "W_ei", "W_t", "T_em", "eta_c", "eta_t")
    for name in names:
        assert np.isfinite(getattr(y, name))
    assert y.power == pytest.approx(ss.x[0] * y.tau_eng)
    batch = genset.outputs(np.tile(ss.x, (4, 1)), ss.u)
    assert batch.lam.shape == (4,)


def test_bad_shapes_and_values_give_clear_errors(genset, optimal):
    ss = optimal[20.0]
    with pytest.raises(DimensionError, match=r"x: expected shape \(5,\)"):
        genset.step(ss.x[:4], ss.u)
    with pytest.raises(DimensionError, match=r"u: expected shape \(3,\)"):
        genset.step(ss.x, np.r_[ss.u, 0.0])
    with pytest.raises(DimensionError, match="finite"):
        genset.step(np.r_[np.nan, ss.x[1:]], ss.u)
    with pytest.raises(DimensionError):
        genset.rhs(ss.x, np.r_[ss.u[:2], np.inf])
    with pytest.raises(InvalidArgumentError, match="dt"):
        genset.step(ss.x, ss.u, 0.0)
    with pytest.raises(TypeError):
        Genset(params="not params")


def test_states_outside_the_physical_domain_raise(genset, optimal):
    ss = optimal[20.0]
    bad = ss.x.copy()
    bad[1] = -1.0e4
    with pytest.raises(DomainError, match="p_im"):
        genset.rhs(bad, ss.u)
    with pytest.raises(DomainError, match="p_im"):
        genset.step(bad, ss.u)
    # no fuel against full load: the engine stalls within the interval
    with pytest.raises(DomainError, match="omega_e"):
        genset.step(ss.x, np.array([0.0, 400.0, 65.0]), 1.0)
    with pytest.raises(DomainError, match="u_vgt"):
        genset.step(ss.x, np.array([0.5, 100.0, 120.0]))


def test_requests_outside_the_envelope_raise(genset):
    with pytest.raises(DomainError, match="power_kw"):
        genset.steady_state(70.0)
    with pytest.raises(DomainError, match="power_kw"):
        genset.steady_state(10.0)
    with pytest.raises(DomainError, match="speed_rpm"):
        genset.steady_state(40.0, speed_rpm=3000.0)
    with pytest.raises(DomainError, match="vgt"):
        genset.steady_state(40.0, vgt=50.0)
    with pytest.raises(InvalidArgumentError):
        genset.steady_state(float("nan"))


def test_infeasible_fixed_point_raises_or_reports(genset):
    # 57 kW at 1500 rpm with the VGT open cannot keep lambda >= 1.4
    with pytest.raises(InfeasibleError, match="lambda"):
        genset.steady_state(57.0, speed_rpm=1500.0, vgt=65.0)
    ss = genset.steady_state(57.0, speed_rpm=1500.0, vgt=65.0, check=False)
    assert not ss.admissible and any("lambda" in v for v in ss.violations)


def test_params_are_frozen_and_documented():
    p = GensetParams()
    with pytest.raises(AttributeError):
        p.V_d = 1.0  # type: ignore[misc]
    assert p.eta_ig0 == pytest.approx(0.433, abs=1e-3)
    doc = GensetParams.__doc__
    assert doc.count("[E]") >= 15
    assert RPM == pytest.approx(np.pi / 30) and KRPM == pytest.approx(1000 * np.pi / 30)
