"""The genset's economic stage cost (the paper's eq. 23) as residuals of the reduced model.

.. math::

    l(x, u, P_{ref}) = \\left(\\frac{\\omega_e \\tau_{eng}}{1000} - P_{ref}\\right)^2
                     + (\\Psi \\dot m_f)^2

(power in kW with ω_e in rad/s and τ_eng in Nm). With the reduced model's *affine* rows for
ω_e, τ_eng and ṁ_f (each ``aᵀz + b`` over the absolute ``z = [x; u]``), the first residual is
the product ``(a_ωᵀz + b_ω)(a_τᵀz + b_τ)/1000 − P_ref`` and the second the affine
``Ψ (a_fᵀz + b_f)``: exactly the quadratic-residual family the Rust core solves.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rempc.cost import QuadraticResidual, ResidualCost
from rempc.errors import InvalidArgumentError

__all__ = ["affine_row", "paper_cost"]


def affine_row(model: Any, name: str) -> tuple[np.ndarray, float]:
    """The affine map ``(a, b)`` with ``signal = aᵀ [x; u] + b`` in absolute units.

    ``name`` is looked up among the model's outputs, then states, then inputs. The engine's
    :class:`~rempc.engine.ReducedModel` is asked directly (``ReducedModel.affine``).

    Raises
    ------
    InvalidArgumentError
        No signal of that name.
    """
    if hasattr(model, "affine") and hasattr(model, "output_names"):   # engine ReducedModel
        a, b = model.affine(name, coords="absolute")
        return np.asarray(a, float), float(b)
    npx, m = model.n_physical, model.m
    if name in model.y_names:
        i = model.y_names.index(name)
        Ci, Di = np.asarray(model.C)[i], np.asarray(model.D)[i]
        if np.any(Ci[npx:]):
            raise InvalidArgumentError(f"{name}: the row depends on the slew-augmentation states")
        b = float(model.y_offset[i] - Ci @ model.x_offset - Di @ model.u_offset)
        return np.concatenate([Ci[:npx], Di]), b
    if name in model.x_names[:npx]:
        a = np.zeros(npx + m)
        a[model.x_names.index(name)] = 1.0
        return a, 0.0
    if name in model.u_names:
        a = np.zeros(npx + m)
        a[npx + model.u_names.index(name)] = 1.0
        return a, 0.0
    raise InvalidArgumentError(f"{name!r}: not an output, state or input of the model "
                               f"(outputs {model.y_names}, states {model.x_names}, "
                               f"inputs {model.u_names})")


def paper_cost(reduced_model: Any, psi: float = 100.0, *, speed: str = "omega_e",
               torque: str = "tau_eng", fuel: str = "mdot_f") -> ResidualCost:
    """The paper's cost ``(ω_e τ_eng/1000 − P_ref)² + (Ψ ṁ_f)²`` with ``p = [P_ref]`` (kW).

    Parameters
    ----------
    reduced_model : rempc.engine.ReducedModel or LinearModel
        Provides affine rows (absolute units) for ``speed`` (rad/s), ``torque`` (Nm) and
        ``fuel`` (kg/s, the engine's ``mdot_f``).
    psi : float
        Fuel weight Ψ ≥ 0 in kW per kg/s ("small" in the paper): the default 100 makes
        Ψ ṁ_f = 0.25 kW at 2.5 g/s, so fuel trades against a fraction of a kW of power error.
    speed, torque, fuel : str
        Signal names to use.

    Returns
    -------
    rempc.ResidualCost
        Two residuals over the physical ``[x; u]``, ``n_params = 1``.

    Examples
    --------
    >>> import numpy as np, rempc
    >>> from rempc.engine import paper_cost
    >>> Y = rempc.Polytope.box([0.0, 0.0], [400.0, 5.0])
    >>> model = rempc.LinearModel([[0.9]], [[0.1]], [[0.0], [0.0]], [[1.0], [0.01]], Y,
    ...     dt=0.1, x_names=["omega_e"], y_names=["tau_eng", "mdot_f"])
    >>> cost = paper_cost(model, psi=0.5)
    >>> float(cost.value([200.0, 250.0], [50.0]))   # (200*250/1000 - 50)^2 + (0.5*2.5)^2
    1.5625
    """
    if not (np.isfinite(psi) and psi >= 0):
        raise InvalidArgumentError(f"psi: expected a finite weight >= 0, got {psi}")
    a_w, b_w = affine_row(reduced_model, speed)
    a_t, b_t = affine_row(reduced_model, torque)
    a_f, b_f = affine_row(reduced_model, fuel)
    power = QuadraticResidual.product(a_w / 1000.0, b_w / 1000.0, a_t, b_t, param=0)
    fuel_r = QuadraticResidual.affine(psi * a_f, psi * b_f)
    return ResidualCost([power, fuel_r], n_params=1)
