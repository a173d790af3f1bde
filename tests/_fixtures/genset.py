"""Genset controller models for the tests.

:func:`genset` is the engine package's reduced, linearised model (docs/genset.md §5), as the
benchmark ``python -m rempc.bench mpc`` runs it; :func:`spec_genset_model` the stand-in: the
discrete pair A_d, B_d quoted in docs/genset.md §5 (ω in rad/s, t_δ in ms, x_vgt in %),
linearised at 40 kW / 2000 rpm, with τ_eng and ṁ_f rows derived from the same equations
(docs/genset.md §2) and a box W of the size of the paper's Fig. 1. The suite's conftest hands
them to tests as the ``genset`` fixture.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["genset", "genset_cost", "spec_genset_model", "w_box"]

RPM = 2.0 * math.pi / 60.0
DT = 0.1
J_E = 0.6  # engine inertia, kg m^2 (docs/genset.md §3)

#: Operating point of the stand-in: 40 kW at 2000 rpm (docs/genset.md §3 table).
X_OP = np.array([2000.0 * RPM, 98e3 * RPM, 70.0])     # ω_e, ω_t (rad/s), x_vgt (%)
U_OP = np.array([0.58, 191.0, 70.0])                   # t_δ (ms), τ_load (Nm), u_vgt (%)

A_D = np.array([[0.949, 3.5e-4, -0.054], [15.9, 0.789, 19.6], [0.0, 0.0, 0.368]])
B_D = np.array([[94.0, -0.162, -0.033], [2797.0, -1.39, 12.2], [0.0, 0.0, 0.632]])


def spec_genset_model(*, disturbance: bool = True, slew: bool = True, scale_w: float = 1.0) -> Any:
    """The stand-in genset model (see the module docstring).

    Outputs ``y = [omega_e, omega_t, t_delta, tau_load, u_vgt, tau_eng, mdot_f]`` (+ ``d_u_vgt``
    with ``slew``), Table I bounds, W = ±(2 rpm, 3000 rpm, 0.1 %) · ``scale_w``.
    """
    import rempc

    # τ_eng linearised from the ω_e row: ω⁺ − ω ≈ (dt/J)(τ_eng − τ_load)
    g = J_E / DT
    tau_x = g * (A_D[0] - np.array([1.0, 0.0, 0.0]))
    tau_u = g * B_D[0] + np.array([0.0, 1.0, 0.0])
    tau_0 = U_OP[1]                                  # steady state: τ_eng = τ_load
    # ṁ_f = 1e-4 (t_δ − t_0) ω_e / π  kg/s (docs/genset.md §2 with c_inj = 100 mg/ms, n_cyl = 4)
    mf0 = 1e-4 * (U_OP[0] - 0.2) * X_OP[0] / math.pi
    mf_x = np.array([1e-4 * (U_OP[0] - 0.2) / math.pi, 0.0, 0.0])
    mf_u = np.array([1e-4 * X_OP[0] / math.pi, 0.0, 0.0])
    C = np.vstack([np.eye(3)[:2], np.zeros((3, 3)), tau_x, mf_x])
    D = np.vstack([np.zeros((2, 3)), np.eye(3), tau_u, mf_u])
    y_off = np.concatenate([X_OP[:2], U_OP, [tau_0, mf0]])
    lo = np.array([1500 * RPM, 50e3 * RPM, 0.35, 0.0, 65.0, -200.0, 0.0])
    hi = np.array([2500 * RPM, 140e3 * RPM, 1.0, 400.0, 85.0, 800.0, 0.01])
    Y = rempc.Polytope.box(lo, hi)
    W = w_box(scale_w) if disturbance else None
    model = rempc.LinearModel(
        A_D, B_D, C, D, Y, W, DT, x_names=["omega_e", "omega_t", "x_vgt"],
        u_names=["t_delta", "tau_load", "u_vgt"],
        y_names=["omega_e", "omega_t", "t_delta", "tau_load", "u_vgt", "tau_eng", "mdot_f"],
        x_offset=X_OP, u_offset=U_OP, y_offset=y_off)
    if slew:
        model = model.augment_slew(["u_vgt"], [5.0])
    return model


def genset(power_kw: float = 40.0, *, psi: float = 100.0) -> tuple[Any, Any]:
    """``(model, cost)`` from the engine package: :func:`rempc.engine.controller_model` of
    the reduced model at ``power_kw`` (Table I, smoke-limit planes, VGT slew) with the Fig. 1
    box W, and :func:`rempc.engine.paper_cost` on the reduced model."""
    from rempc.engine import Genset, controller_model, paper_cost, reduce

    rm = reduce(Genset(), power_kw)
    return controller_model(rm, w_box()), paper_cost(rm, psi=psi)


def w_box(scale_w: float = 1.0) -> Any:
    """W = ±(2 rpm, 3000 rpm, 0.1 %) · ``scale_w`` on ``[ω_e, ω_t, x_vgt]``."""
    import rempc

    half = scale_w * np.array([2.0 * RPM, 3000.0 * RPM, 0.1])
    return rempc.Zonotope.box(-half, half)


def genset_cost(model: Any, psi: float = 100.0) -> Any:
    """The paper's cost on a model with ω_e, τ_eng, ṁ_f rows (the stand-in, or an engine
    ``ReducedModel``): :func:`rempc.engine.paper_cost`."""
    from rempc.engine import paper_cost

    return paper_cost(model, psi=psi)
