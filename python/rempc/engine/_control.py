"""The genset's controller model: the reduced linear model, Table I and the smoke planes."""

from __future__ import annotations

from typing import Any

from rempc.errors import InvalidArgumentError

from ._afr import AfrPolytope
from ._constraints import constraints
from ._reduce import ReducedModel

__all__ = ["controller_model"]


def controller_model(
    reduced: ReducedModel, W: Any = None, *, slew: bool = True, afr: AfrPolytope | None = None
) -> Any:
    """The :class:`rempc.LinearModel` every genset controller uses.

    The reduced model's ``A``, ``B`` (deviation coordinates, offsets at its operating point so
    that states, inputs and outputs are absolute), the output polytope of :func:`constraints`
    (Table I and the smoke-limit planes) and, with ``slew``, the VGT slew of ±5 % per step by
    :meth:`rempc.LinearModel.augment_slew` (state ``[ω_e, ω_t, x_vgt, u_prev]``).

    Parameters
    ----------
    reduced : ReducedModel
        From :func:`rempc.engine.reduce`.
    W : rempc.Zonotope or rempc.Polytope, optional
        Disturbance set on the reduced state ``[ω_e, ω_t, x_vgt]`` (rad/s, rad/s, %); for a
        slew-augmented model a set of dimension 3 is extended by zeros on the ``u_prev`` block.
    slew : bool, default True
        Add the VGT slew-rate constraint (augmented state).
    afr : AfrPolytope, optional
        Smoke-limit planes (default those of :func:`rempc.engine.afr_polytope`).

    Returns
    -------
    rempc.LinearModel

    Examples
    --------
    >>> from rempc.engine import Genset, reduce, controller_model
    >>> model = controller_model(reduce(Genset(), 40.0))
    >>> model.n, model.m, model.n_physical
    (6, 3, 3)
    """
    import rempc

    if not isinstance(reduced, ReducedModel):
        raise InvalidArgumentError(
            f"reduced: expected a rempc.engine.ReducedModel, got {type(reduced).__name__}"
        )
    oc = constraints(reduced, afr, slew=False)
    model = rempc.LinearModel(
        reduced.A,
        reduced.B,
        oc.C,
        oc.D,
        rempc.Polytope(oc.H, oc.h_abs),
        W,
        reduced.dt,
        x_names=list(reduced.state_names),
        u_names=list(reduced.input_names),
        y_names=list(oc.output_names),
        x_offset=reduced.x_op,
        u_offset=reduced.u_op,
        y_offset=oc.y_op,
    )
    if slew:
        model = model.augment_slew(["u_vgt"], [reduced.genset.limits.du_vgt])
    return model
