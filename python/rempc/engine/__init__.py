"""The series-hybrid diesel genset of the paper's case study (engine.md)."""

from ._genset import Genset, GensetOutputs, SteadyState
from ._params import KRPM, RPM, GensetParams, Limits

__all__ = ["Genset", "GensetOutputs", "GensetParams", "Limits", "SteadyState", "RPM", "KRPM"]
