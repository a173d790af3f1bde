"""Input validation shared by the engine module (typed errors, never ``assert``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rempc._validate import real_array, vector
from rempc.errors import DimensionError, DomainError, InvalidArgumentError

__all__ = ["as_vector", "as_batch", "as_positive_float", "check_state_domain", "check_input_domain"]

STATE_NAMES = ("omega_e", "p_im", "p_em", "omega_t", "x_vgt")
INPUT_NAMES = ("t_delta", "tau_load", "u_vgt")


def as_vector(name: str, value: Any, n: int) -> np.ndarray:
    """Return ``value`` as a finite float vector of shape ``(n,)`` (:func:`rempc._validate.vector`,
    the package's one rule).

    Raises
    ------
    DimensionError
        If the shape is not ``(n,)``, the values are not real numbers, or an entry is NaN or
        infinite.
    """
    return vector(name, value, n)


def as_batch(name: str, value: Any, n: int) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(..., n)``.

    Raises
    ------
    DimensionError
        If the last axis does not have length ``n``, the values are not real numbers (as
        :func:`rempc._validate.real_array`), or an entry is NaN or infinite.
    """
    arr = real_array(name, value)
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise DimensionError(f"{name}: expected shape (..., {n}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name}: expected finite entries, got NaN or inf")
    return arr


def as_positive_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite, strictly positive float.

    Raises
    ------
    InvalidArgumentError
        If it is not a finite positive number.
    """
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"{name} must be a positive number, got {value!r}") from exc
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidArgumentError(f"{name} must be a finite positive number, got {v}")
    return v


def check_state_domain(x: np.ndarray, where: str = "x") -> None:
    """Raise :class:`DomainError` unless speeds and pressures are strictly positive.

    ``x`` has shape ``(..., 5)``; the message names the first offending state.
    """
    for i in (0, 1, 2, 3):
        col = x[..., i]
        if np.any(~np.isfinite(col)) or np.any(col <= 0.0):
            bad = col[~(np.isfinite(col) & (col > 0.0))].ravel()[0]
            raise DomainError(
                f"{where} left the model's physical domain: {STATE_NAMES[i]} = {bad!r} "
                f"(speeds and pressures must be finite and > 0)"
            )
    col = x[..., 4]
    if np.any(~np.isfinite(col)):
        raise DomainError(f"{where} left the model's physical domain: x_vgt is not finite")


def check_input_domain(u: np.ndarray, where: str = "u") -> None:
    """Raise :class:`DomainError` unless ``t_delta >= 0`` and ``0 <= u_vgt <= 100``."""
    if np.any(u[..., 0] < 0.0):
        raise DomainError(f"{where}: t_delta (ms) must be >= 0, got {np.min(u[..., 0])}")
    if np.any((u[..., 2] < 0.0) | (u[..., 2] > 100.0)):
        raise DomainError(f"{where}: u_vgt (%) must lie in [0, 100]")
