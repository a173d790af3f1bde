"""The series-hybrid diesel genset of the paper's case study (docs/genset.md).

The full-order plant :class:`Genset` (5 states), its reduction to the controller's model
(:func:`reduce` -> :class:`ReducedModel`, 3 states), the convex inner approximation of the
smoke limit (:func:`afr_polytope`), the output constraint set of Table I (:func:`constraints`)
and the paper's economic cost on the reduced model (:func:`paper_cost`). Plots live in
:mod:`rempc.engine.plots` (matplotlib imported on first use).
"""

from ._afr import AfrPolytope, afr_polytope, intake_pressure, smoke_limit_t_delta
from ._constraints import OutputConstraints, constraints
from ._control import controller_model
from ._genset import Genset, GensetOutputs, SteadyState
from ._paper_cost import affine_row, paper_cost
from ._params import KRPM, RPM, GensetParams, Limits
from ._reduce import LINEAR_OUTPUT_NAMES, REDUCED_STATE_NAMES, ReducedModel, reduce

__all__ = [
    "paper_cost",
    "affine_row",
    "Genset",
    "GensetOutputs",
    "GensetParams",
    "Limits",
    "SteadyState",
    "ReducedModel",
    "reduce",
    "AfrPolytope",
    "OutputConstraints",
    "constraints",
    "controller_model",
    "afr_polytope",
    "intake_pressure",
    "smoke_limit_t_delta",
    "LINEAR_OUTPUT_NAMES",
    "REDUCED_STATE_NAMES",
    "RPM",
    "KRPM",
]
