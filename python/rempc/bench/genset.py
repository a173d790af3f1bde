"""The genset controller model used by the controller tests and ``python -m rempc.bench mpc``.

When the engine package provides the reduced, linearised genset model (docs/genset.md §5) it is
used; until then :func:`spec_genset_model` builds the stand-in of the specification: the
discrete pair A_d, B_d quoted in docs/genset.md §5 (ω in rad/s, t_δ in ms, x_vgt in %), linearised
at 40 kW / 2000 rpm, with τ_eng and ṁ_f rows derived from the same equations (docs/genset.md §2)
and a box W of the size of the paper's Fig. 1.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["engine_genset_model", "genset", "genset_cost", "genset_model", "spec_genset_model"]

RPM = 2.0 * math.pi / 60.0
DT = 0.1
J_E = 0.6  # engine inertia, kg m^2 (docs/genset.md §3)

#: Operating point of the stand-in: 40 kW at 2000 rpm (docs/genset.md §3 table).
X_OP = np.array([2000.0 * RPM, 98e3 * RPM, 70.0])     # ω_e, ω_t (rad/s), x_vgt (%)
U_OP = np.array([0.58, 191.0, 70.0])                   # t_δ (ms), τ_load (Nm), u_vgt (%)

A_D = np.array([[0.949, 3.5e-4, -0.054], [15.9, 0.789, 19.6], [0.0, 0.0, 0.368]])
B_D = np.array([[94.0, -0.162, -0.033], [2797.0, -1.39, 12.2], [0.0, 0.0, 0.632]])


def spec_genset_model(*, disturbance: bool = True, slew: bool = True, scale_w: float = 1.0) -> Any:
    """The specification's stand-in genset model (see the module docstring).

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
    W = None
    if disturbance:
        wb = scale_w * np.array([2.0 * RPM, 3000.0 * RPM, 0.1])
        W = rempc.Zonotope.box(-wb, wb)
    model = rempc.LinearModel(
        A_D, B_D, C, D, Y, W, DT, x_names=["omega_e", "omega_t", "x_vgt"],
        u_names=["t_delta", "tau_load", "u_vgt"],
        y_names=["omega_e", "omega_t", "t_delta", "tau_load", "u_vgt", "tau_eng", "mdot_f"],
        x_offset=X_OP, u_offset=U_OP, y_offset=y_off)
    if slew:
        model = model.augment_slew(["u_vgt"], [5.0])
    return model


def engine_genset_model(power_kw: float = 40.0, *, disturbance: bool = True, slew: bool = True,
                        scale_w: float = 1.0) -> tuple[Any, Any]:
    """The controller model from the engine package: ``(LinearModel, ReducedModel)``.

    :func:`rempc.engine.reduce` at the fuel-optimal steady state for ``power_kw``, with the
    engine package's output constraints (:func:`rempc.engine.constraints`: Table I and the
    smoke-limit planes) and, with ``slew``, the VGT slew by :meth:`LinearModel.augment_slew`.
    The cost is built on the reduced model (``paper_cost(reduced)``), whose affine rows of
    ω_e, τ_eng and ṁ_f are exact linearisations.
    """
    import rempc
    from rempc.engine import Genset, controller_model, reduce

    rm = reduce(Genset(), power_kw)
    W = None
    if disturbance:
        wb = scale_w * np.array([2.0 * RPM, 3000.0 * RPM, 0.1])
        W = rempc.Zonotope.box(-wb, wb)
    return controller_model(rm, W, slew=slew), rm


def genset(source: str = "auto", *, psi: float = 100.0, **kwargs: Any) -> tuple[Any, Any]:
    """``(model, cost)`` of the genset: ``source="engine"`` (the engine package's reduced
    model and constraints), ``"spec"`` (the stand-in of :func:`spec_genset_model`) or
    ``"auto"`` (engine if importable)."""
    from rempc.engine.cost import paper_cost

    if source in ("auto", "engine"):
        try:
            model, rm = engine_genset_model(**kwargs)
            return model, paper_cost(rm, psi=psi)
        except ImportError:
            if source == "engine":
                raise
    model = spec_genset_model(**{k: v for k, v in kwargs.items() if k != "power_kw"})
    return model, paper_cost(model, psi=psi)


def genset_model(source: str = "auto", **kwargs: Any) -> Any:
    """The genset controller model alone (see :func:`genset`)."""
    return genset(source, **kwargs)[0]


def genset_cost(model: Any, psi: float = 100.0) -> Any:
    """The paper's cost on a model with ω_e, τ_eng, ṁ_f rows (the spec stand-in, or an engine
    ``ReducedModel``): :func:`rempc.engine.paper_cost`."""
    from rempc.engine.cost import paper_cost

    return paper_cost(model, psi=psi)
