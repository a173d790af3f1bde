"""The mean value engine model equations (docs/genset.md §2), written once for two back ends.

:func:`model_equations` takes the state and input components and an ``ops`` namespace that
provides ``fmax``, ``fmin``, ``sqrt`` and ``exp``; with :mod:`numpy` it evaluates (vectorised
over any leading shape), with :mod:`casadi` it builds the symbolic graph that the integrator, the
Jacobians and the model reduction use. Every map is guarded (``fmax``) so that the right-hand
side is finite, with finite derivatives, for every finite state a simulation can visit.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np

from ._params import GensetParams

__all__ = ["model_equations", "NUMPY_OPS", "casadi_ops", "OUTPUT_NAMES", "P_FLOOR", "W_FLOOR"]

#: Pressure floor used inside the maps, Pa (the domain check rejects p <= 0 before this matters).
P_FLOOR = 1.0e3
#: Speed floor used inside the maps, rad/s.
W_FLOOR = 1.0
_EPS = 1.0e-12
_FOUR_PI = 4.0 * math.pi

NUMPY_OPS = SimpleNamespace(fmax=np.maximum, fmin=np.minimum, sqrt=np.sqrt, exp=np.exp)


def casadi_ops() -> SimpleNamespace:
    """Return the CasADi operations namespace (imports casadi on first use)."""
    import casadi as ca

    return SimpleNamespace(fmax=ca.fmax, fmin=ca.fmin, sqrt=ca.sqrt, exp=ca.exp)


#: Names of the algebraic outputs returned by :func:`model_equations`, in order.
OUTPUT_NAMES = (
    "tau_eng",
    "power",
    "mdot_f",
    "lam",
    "W_c",
    "W_ei",
    "W_f",
    "W_t",
    "T_em",
    "T_e",
    "eta_c",
    "eta_t",
    "eta_vol",
    "eta_ig",
    "P_c",
    "P_t",
    "Pi_c",
    "Pi_t",
    "BSR",
    "m_inj",
    "afr_margin",
)


def model_equations(
    x: Any, u: Any, p: GensetParams, ops: SimpleNamespace, lambda_min: float = 1.4
) -> tuple[list, dict]:
    """Evaluate the genset model.

    Parameters
    ----------
    x : sequence of 5
        ``[omega_e (rad/s), p_im (Pa), p_em (Pa), omega_t (rad/s), x_vgt (%)]``, each a float,
        a numpy array (all broadcastable) or a CasADi expression.
    u : sequence of 3
        ``[t_delta (ms), tau_load (Nm), u_vgt (%)]``.
    p : GensetParams
        Model parameters.
    ops : SimpleNamespace
        ``fmax``, ``fmin``, ``sqrt``, ``exp`` of the back end.
    lambda_min : float, optional
        Smoke limit used in the air-fuel-ratio margin ``W_ei - lambda_min AFs W_f``.

    Returns
    -------
    xdot : list of 5
        Time derivatives of the states.
    out : dict
        The algebraic signals named in :data:`OUTPUT_NAMES` (SI units, ``power`` in W,
        ``mdot_f`` in kg/s, ``m_inj`` in kg per cylinder and cycle, ``P_t`` is the turbine
        power already multiplied by the mechanical efficiency).
    """
    fmax, sqrt, exp = ops.fmax, ops.sqrt, ops.exp
    w_e, p_im, p_em, w_t, x_vgt = x[0], x[1], x[2], x[3], x[4]
    t_d, tau_load, u_vgt = u[0], u[1], u[2]

    # guarded copies used inside the maps
    p_im_g = fmax(p_im, P_FLOOR)
    p_em_g = fmax(p_em, P_FLOOR)
    w_e_g = fmax(w_e, W_FLOOR)
    w_t_g = fmax(w_t, W_FLOOR)
    n_rpm = w_e_g * (30.0 / math.pi)

    # --- cylinder: air, fuel, torque -------------------------------------------------------
    c1, c2, c3 = p.c_vol
    eta_vol = fmax(c1 * sqrt(p_im_g) + c2 * sqrt(n_rpm) + c3, 0.0)
    W_ei = eta_vol * p_im_g * w_e_g * p.V_d / (_FOUR_PI * p.R_a * p.T_im)
    m_inj = p.c_inj * fmax(1.0e-3 * t_d - p.t_0, 0.0)  # kg per cylinder per cycle
    W_f = m_inj * p.n_cyl * w_e_g / _FOUR_PI

    # mild efficiency dependence [E]: a quadratic in fuel per cycle and speed, its arguments
    # clipped to the calibrated range so that W_ig stays increasing in the fuel mass
    mh = ops.fmin(ops.fmax(m_inj / p.m_ig_ref - 1.0, p.ig_clip[0]), p.ig_clip[1])
    nh = ops.fmin(ops.fmax(n_rpm / p.N_ig_ref - 1.0, p.ig_clip[2]), p.ig_clip[3])
    k0, k1, k2, k3, k4 = p.c_ig
    eta_ig = p.eta_ig0 * (1.0 + k0 * nh + k1 * nh * nh + k2 * mh + k3 * mh * mh + k4 * mh * nh)
    W_ig = eta_ig * p.q_HV * m_inj * p.n_cyl
    W_p = p.V_d * (p_em_g - p_im_g)
    nk = n_rpm / 1000.0
    f0, f1, f2 = p.fmep
    W_fr = p.V_d * 1.0e5 * (f0 + f1 * nk + f2 * nk * nk)
    tau_eng = (W_ig - W_p - W_fr) / _FOUR_PI

    # --- exhaust temperature (constant-pressure Seiliger cycle) ----------------------------
    W_cyl = fmax(W_ei + W_f, 1.0e-6)
    q_in = W_f * p.q_HV / W_cyl
    ga = p.gamma_a
    T_e = (
        p.eta_sc
        * (p_em_g / p_im_g) ** (1.0 - 1.0 / ga)
        * p.r_c ** (1.0 - ga)
        * (q_in / p.c_pa + p.T_im * p.r_c ** (ga - 1.0))
    )
    T_em = p.T_w + (T_e - p.T_w) * exp(-p.hA / (W_cyl * p.c_pe))

    # --- compressor ------------------------------------------------------------------------
    s = p.turbo_scale
    ws = s * w_t_g  # W&E-equivalent speed
    Pi_c = p_im_g / p.p_amb
    Pi_c_pow = Pi_c ** (1.0 - 1.0 / ga)
    Psi_c = 2.0 * p.c_pa * p.T_amb * (Pi_c_pow - 1.0) / (p.R_c**2 * w_t_g * w_t_g)
    a0, a1, a2 = p.c_wPsi
    b0, b1, b2 = p.c_wPhi
    c_Psi1 = a0 * ws * ws + a1 * ws + a2
    c_Phi1 = fmax(b0 * ws * ws + b1 * ws + b2, 1.0e-3)
    Phi_c = sqrt(fmax(1.0 - c_Psi1 * Psi_c * Psi_c, _EPS) / c_Phi1)
    W_c = p.p_amb * math.pi * p.R_c**3 * w_t_g * Phi_c / (p.R_a * p.T_amb)
    chi1 = W_c / (s * s) - p.W_copt
    chi2 = fmax(Pi_c - 1.0, _EPS) ** p.c_pi - p.pi_copt
    (q11, q12), (_, q22) = p.Q_c
    eta_c = fmax(
        p.eta_cmax - (q11 * chi1 * chi1 + 2.0 * q12 * chi1 * chi2 + q22 * chi2 * chi2),
        p.eta_c_min,
    )
    P_c = W_c * p.c_pa * p.T_amb * (Pi_c_pow - 1.0) / eta_c

    # --- turbine ---------------------------------------------------------------------------
    Pi_t = p.p_es / p_em_g
    f_vgt = fmax(1.0 - p.c_v * x_vgt / 100.0, 0.05)
    W_t = p.A_vgt * f_vgt * p_em_g * sqrt(fmax(1.0 - Pi_t**p.K_t, _EPS)) / sqrt(p.R_e * T_em)
    dh = fmax(1.0 - Pi_t ** (1.0 - 1.0 / p.gamma_e), _EPS)
    BSR = p.R_t * w_t_g / sqrt(2.0 * p.c_pe * T_em * dh)
    cm1, cm2, cm3 = p.c_m
    c_m = cm1 * fmax(ws - cm2, 1.0e-300) ** cm3
    eta_t = fmax(p.eta_tmmax - c_m * (BSR - p.BSR_opt) ** 2, 0.0)
    P_t = eta_t * W_t * p.c_pe * T_em * dh

    # --- dynamics --------------------------------------------------------------------------
    xdot = [
        (tau_eng - tau_load) / p.J_e,
        p.R_a * p.T_im / p.V_im * (W_c - W_ei),
        p.R_e * T_em / p.V_em * (W_ei + W_f - W_t),
        (P_t - P_c) / (p.J_t * w_t_g),
        (u_vgt - x_vgt) / p.tau_vgt,
    ]
    out = {
        "tau_eng": tau_eng,
        "power": w_e * tau_eng,
        "mdot_f": W_f,
        "lam": W_ei / (p.AFs * fmax(W_f, 1.0e-9)),
        "W_c": W_c,
        "W_ei": W_ei,
        "W_f": W_f,
        "W_t": W_t,
        "T_em": T_em,
        "T_e": T_e,
        "eta_c": eta_c,
        "eta_t": eta_t,
        "eta_vol": eta_vol,
        "eta_ig": eta_ig,
        "P_c": P_c,
        "P_t": P_t,
        "Pi_c": Pi_c,
        "Pi_t": Pi_t,
        "BSR": BSR,
        "m_inj": m_inj,
        "afr_margin": W_ei - lambda_min * p.AFs * W_f,
    }
    return xdot, out
