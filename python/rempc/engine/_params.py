"""Parameters and operating limits of the diesel genset (docs/genset.md §3, Table I of the paper).

Every value carries its provenance: ``[P]`` a published value of Wahlström & Eriksson (W&E,
Proc. IMechE Part D 225(7), 2011; LiTH-ISY-R-2882), ``[E]`` an estimate chosen for this ~3 L
four-cylinder genset, with the reason next to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["GensetParams", "Limits", "RPM", "KRPM"]

#: One revolution per minute in rad/s.
RPM = 2.0 * math.pi / 60.0
#: One thousand revolutions per minute in rad/s.
KRPM = 1000.0 * RPM


@dataclass(frozen=True)
class GensetParams:
    """Physical parameters of the genset mean value engine model, SI units throughout.

    The only non-SI quantity in the model is the injection duration ``t_delta``, which the
    input vector carries in milliseconds (the paper's unit); it is converted to seconds before
    it meets ``c_inj`` and ``t_0``, which are SI.

    Attributes
    ----------
    c_pa, c_pe : float
        Specific heat at constant pressure of air and exhaust gas, J/(kg K). [P]
    R_a, R_e : float
        Gas constants of air and exhaust gas, J/(kg K). [P]
    gamma_a, gamma_e, gamma_c : float
        Specific heat ratios of air, exhaust gas and the cylinder charge. [P]
    q_HV : float
        Lower heating value of diesel, J/kg. [P]
    AFs : float
        Stoichiometric air-fuel ratio. [P]
    p_amb : float
        Ambient pressure, Pa. [E] standard sea-level atmosphere.
    T_amb : float
        Ambient (and compressor inlet) temperature, K. [E] 25 °C test cell.
    T_w : float
        Exhaust-manifold wall temperature used by the heat-loss law, K. [E] equal to ambient,
        so the manifold cools the gas towards the surroundings.
    p_es : float
        Pressure after the turbine, Pa. [E] ambient plus a small exhaust back pressure.
    T_im : float
        Intake manifold temperature, K. [E] constant: the genset has an intercooler and the
        EGR valve is closed, so the charge temperature barely moves.
    V_d : float
        Total displaced volume, m^3. [E] a ~3 L four-cylinder genset engine that can deliver
        57 kW between 1500 and 2500 rpm.
    n_cyl : int
        Number of cylinders. [E]
    r_c : float
        Compression ratio. [P]
    J_e : float
        Inertia of crank shaft, flywheel and generator rotor, kg m^2. [E] 2.0: a 3 L
        industrial diesel with its flywheel is about 1.2-1.5 kg m^2 and the rotor of a
        permanent-magnet generator of this rating about 0.3-0.6 kg m^2, so the set has an
        inertia constant ``H = J omega^2 / (2 S)`` of about 0.4 s at 1500 rpm and 60 kVA, a
        typical small genset's. (0.6 kg m^2, the first estimate, is a bare engine with
        H = 0.1 s; it made the fixed linear model's one-step speed error 2.5 times as wide,
        since that error is the torque map's departure from its tangent plane times
        ``dt / J_e``: docs/genset.md §6.)
    V_im, V_em : float
        Intake and exhaust manifold volumes, m^3. [E] scaled to the displacement; they give
        the 16-26 ms and 5-12 ms manifold time constants of docs/genset.md §3.
    c_vol : tuple of float
        Volumetric efficiency ``eta_vol = c_vol[0] sqrt(p_im) + c_vol[1] sqrt(N) + c_vol[2]``
        with p_im in Pa and N in rpm. [P]
    eta_igch : float
        Combustion chamber efficiency; ``eta_igch (1 - r_c^(1 - gamma_c)) = 0.433``. [P]
    c_ig : tuple of float
        Coefficients ``(k_n, k_nn, k_m, k_mm, k_mn)`` of the mild indicated-efficiency
        dependence ``eta_ig = eta_ig0 (1 + k_n n + k_nn n^2 + k_m m + k_mm m^2 + k_mn m n)``
        with ``m = m_inj / m_ig_ref - 1`` (fuel per cylinder and cycle) and
        ``n = N / N_ig_ref - 1`` (speed): a quadratic in fuel per cycle and speed in the style
        of Sivertsson & Eriksson's diesel-electric powertrain model (SIMS 2014). [E]
        Flat at low fuel per cycle and falling gently at high fuel per cycle (long
        injections burn late in the expansion stroke): ``eta_ig`` stays within 0.420-0.436
        over the steady operating envelope (20-57 kW) and falls to 0.403 at the longest
        injection (1.0 ms, 80 mg). At a fixed power a faster engine injects less per cycle, so
        against friction this moves the fuel-optimal steady speed off the 1500 rpm bound above about
        52 kW, to about 1620 rpm at 57 kW; with W&E's constant efficiency the lowest
        admissible speed would always be fuel-optimal. The dependence is as mild as that
        allows: its curvature in fuel per cycle is the largest part of the fixed linear
        model's engine-speed error (docs/genset.md §6), and it was chosen as the mildest
        of a measured family (the fuel terms scaled by 1.0, 0.7, 0.6, 0.5, 0.4, 0.3) whose
        fuel-optimal speed at 57 kW still lies 100 rpm or more above the bound: 0.4 gives
        1565 rpm, 0.3 1505 rpm, 0.5 (these values) 1622 rpm, the first estimate (twice
        these) 1832 rpm.
        The speed terms are zero: a positive speed gain at fixed fuel per cycle larger than
        the friction slope (about 0.13 Nm s/rad) makes the engine-speed mode unstable with
        frozen inputs (tried and rejected: it gives a -16 s "time constant" at 57 kW).
    ig_clip : tuple of float
        Clipping ``(m_lo, m_hi, n_lo, n_hi)`` of the normalised arguments of the efficiency
        quadratic. [E] The calibrated range (15-90 mg, 1000-3000 rpm); outside it the
        efficiency is held, so the gross work stays increasing in the fuel mass.
    m_ig_ref : float
        Reference fuel per cylinder and cycle of the efficiency quadratic, kg. [E] mid-range.
    N_ig_ref : float
        Reference speed of the efficiency quadratic, rpm. [E] mid-range.
    fmep : tuple of float
        Friction mean effective pressure ``fmep[0] + fmep[1] (N/1000) + fmep[2] (N/1000)^2``
        in bar. [E] a typical light-duty diesel friction curve (about 1.1 bar at 1500 rpm).
    c_inj : float
        Injector flow: fuel per cylinder and cycle per second of injection, kg/s. [E] 100 mg
        per ms, so that t_delta 0.35-1.0 ms spans 15-80 mg per cylinder and cycle, the range
        needed for 20-57 kW.
    t_0 : float
        Injector dead time, s. [E] 0.2 ms, typical solenoid opening delay.
    eta_sc : float
        Seiliger-cycle compensation factor of the exhaust temperature model. [P]
    hA : float
        Heat transfer coefficient times area of the exhaust manifold, W/K. [E] scaled to the
        manifold size; gives about 640-700 K before the turbine.
    c_wPsi, c_wPhi : tuple of float
        Speed polynomials of the compressor flow map (W&E speed scale). [P]
    Q_c : tuple of tuple of float
        Compressor efficiency ellipse. [P]
    eta_cmax, W_copt, pi_copt, c_pi : float
        Compressor peak efficiency, its flow (kg/s, W&E scale) and pressure-ratio location,
        and the pressure-ratio exponent of the efficiency map. [P]
    eta_c_min : float
        Floor on the compressor efficiency map. [E] W&E's quadratic becomes negative far from
        its design point (near pressure ratio 1); the floor keeps the compressor power finite
        and of the right sign for every state a transient can visit.
    eta_tmmax, BSR_opt : float
        Turbine peak efficiency and its blade speed ratio. [P]
    c_m : tuple of float
        Turbine efficiency speed dependence ``c_m = c_m[0] max(0, w - c_m[1])^c_m[2]`` with w
        the W&E-equivalent speed in rad/s. [P]
    K_t : float
        Turbine pressure-ratio exponent of the flow law. [P]
    turbo_scale : float
        Geometric scale of this turbocharger relative to W&E's (R = 0.04 m). [E] 0.58 gives a
        small turbo matching a 3 L engine: radii scale with s, inertia with s^5, flows with
        s^2 and speeds with 1/s. The W&E speed polynomials are evaluated at ``s omega_t`` and
        the efficiency ellipse at ``W_c / s^2``.
    R_c, R_t : float
        Compressor and turbine blade radii, m. [E] ``0.58 * 0.04``.
    J_t : float
        Turbocharger inertia, kg m^2. [E] W&E's inertia times s^5; gives the 0.4-0.7 s turbo
        time constant.
    A_vgt : float
        Maximum effective turbine area, m^2. [E] sized so that x_vgt 65-85 % covers the
        envelope.
    c_v : float
        Effective-area law ``A = A_vgt (1 - c_v x_vgt/100)``. [E] a linear closing law
        replacing W&E's elliptic fit; 100 % closed keeps 20 % of the area open.
    tau_vgt : float
        VGT actuator time constant, s. [E] the 100 ms of docs/genset.md §3 (W&E's actuator has a
        similar first-order lag).
    """

    # gas properties [P]
    c_pa: float = 1011.0
    c_pe: float = 1332.0
    R_a: float = 287.0
    R_e: float = 286.0
    gamma_a: float = 1.3964
    gamma_e: float = 1.2734
    gamma_c: float = 1.35
    q_HV: float = 42.9e6
    AFs: float = 14.57
    # ambient [E]
    p_amb: float = 1.013e5
    T_amb: float = 298.0
    T_w: float = 298.0
    p_es: float = 1.03e5
    T_im: float = 310.0
    # engine [E] (r_c [P])
    V_d: float = 3.0e-3
    n_cyl: int = 4
    r_c: float = 17.0
    J_e: float = 2.0
    V_im: float = 5.0e-3
    V_em: float = 1.5e-3
    # cylinder [P]
    c_vol: tuple[float, float, float] = (-2.0817e-4, -3.4465e-3, 1.1497)
    eta_igch: float = 0.6894
    # mild efficiency dependence [E]
    c_ig: tuple[float, float, float, float, float] = (0.0, 0.0, -0.03, -0.04, 0.0)
    ig_clip: tuple[float, float, float, float] = (-0.75, 1.25, -0.5, 0.5)
    m_ig_ref: float = 40.0e-6
    N_ig_ref: float = 2000.0
    # friction [E], bar with N in krpm
    fmep: tuple[float, float, float] = (0.60, 0.20, 0.10)
    # injector [E]
    c_inj: float = 0.1
    t_0: float = 0.20e-3
    # exhaust temperature
    eta_sc: float = 1.1015
    hA: float = 23.0
    # compressor [P]
    c_wPsi: tuple[float, float, float] = (1.08821e-8, -1.73198e-4, 1.02862)
    c_wPhi: tuple[float, float, float] = (-1.42978e-8, -1.54988e-3, 29.6462)
    Q_c: tuple[tuple[float, float], tuple[float, float]] = ((3.0919, -2.4823), (-2.4823, 2.1479))
    eta_cmax: float = 0.73636
    W_copt: float = 0.27534
    pi_copt: float = 1.04552
    c_pi: float = 0.27076
    eta_c_min: float = 0.20
    # turbine [P]
    eta_tmmax: float = 0.818
    BSR_opt: float = 0.97552
    c_m: tuple[float, float, float] = (1.35634, 2769.21, 0.0100001)
    K_t: float = 2.89019
    # turbo [E]
    turbo_scale: float = 0.58
    R_c: float = 0.0232
    R_t: float = 0.0232
    J_t: float = 1.31e-5
    # VGT [E]
    A_vgt: float = 6.0e-4
    c_v: float = 0.8
    tau_vgt: float = 0.10

    @property
    def eta_ig0(self) -> float:
        """W&E's constant indicated efficiency ``eta_igch (1 - r_c^(1 - gamma_c))``."""
        return self.eta_igch * (1.0 - self.r_c ** (1.0 - self.gamma_c))


@dataclass(frozen=True)
class Limits:
    """Operating limits of the genset: Table I of the paper plus the smoke limit and envelope.

    Vector units (rad/s, ms, Nm, %); the ``*_rpm``/``*_kw`` helpers convert.

    Attributes
    ----------
    omega_e : tuple of float
        Engine speed bounds, rad/s (1500-2500 rpm).
    omega_t : tuple of float
        Turbocharger speed bounds, rad/s (50-140 krpm).
    t_delta : tuple of float
        Injection duration bounds, ms.
    tau_load : tuple of float
        Generator load torque bounds, Nm.
    u_vgt : tuple of float
        VGT demand bounds, %.
    du_vgt : float
        Largest VGT demand change per control step, % (the step is ``dt_control``).
    dt_control : float
        Controller time step the slew limit refers to, s.
    lambda_min : float
        Smallest admissible air-fuel ratio lambda (smoke limit).
    power : tuple of float
        Requested power range, W.
    """

    omega_e: tuple[float, float] = (1500.0 * RPM, 2500.0 * RPM)
    omega_t: tuple[float, float] = (50.0 * KRPM, 140.0 * KRPM)
    t_delta: tuple[float, float] = (0.35, 1.0)
    tau_load: tuple[float, float] = (0.0, 400.0)
    u_vgt: tuple[float, float] = (65.0, 85.0)
    du_vgt: float = 5.0
    dt_control: float = 0.1
    lambda_min: float = 1.4
    power: tuple[float, float] = (20.0e3, 57.0e3)

    @property
    def u_lower(self) -> tuple[float, float, float]:
        """Lower input bounds ``[t_delta, tau_load, u_vgt]``."""
        return (self.t_delta[0], self.tau_load[0], self.u_vgt[0])

    @property
    def u_upper(self) -> tuple[float, float, float]:
        """Upper input bounds ``[t_delta, tau_load, u_vgt]``."""
        return (self.t_delta[1], self.tau_load[1], self.u_vgt[1])


_DEFAULT_LIMITS = Limits()


def default_limits() -> Limits:
    """Return the default :class:`Limits` (Table I of the paper)."""
    return _DEFAULT_LIMITS
