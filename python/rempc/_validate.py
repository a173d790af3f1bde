"""The Python layer's one way of turning user arrays into float arrays, with typed errors.

Every error names the argument and the expected shape or property: a value that is not a real
number array (strings, ragged lists, complex numbers, objects) or has the wrong shape is a
:class:`~rempc.DimensionError`; NaN or infinite entries are a :class:`~rempc.DimensionError`
too (the rule the model and the native core apply).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rempc.errors import DimensionError

__all__ = ["real_array", "matrix", "vector"]


def real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; complex, non-numeric and ragged values are errors."""
    if (isinstance(value, np.ndarray) and value.dtype.kind == "c") or np.iscomplexobj(value):
        raise DimensionError(f"{name}: expected real numbers, got complex values")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{name}: expected a real number array, got "
                             f"{type(value).__name__} ({exc})") from exc
    return arr


def matrix(name: str, value: Any, shape: tuple[int | None, int | None]) -> np.ndarray:
    """A finite float matrix of ``shape`` (None: any size on that axis).

    A 1-D value is taken as a column when one column is expected, a scalar as ``(1, 1)``.
    """
    arr = real_array(name, value)
    if arr.ndim == 1 and shape[1] == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim == 0 and shape == (1, 1):
        arr = arr.reshape(1, 1)
    exp = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
    if arr.ndim != 2 or any(
        s is not None and s != g for s, g in zip(shape, arr.shape, strict=True)
    ):
        raise DimensionError(f"{name}: expected shape {exp}, got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name}: expected finite entries, got NaN or inf")
    return arr


def vector(name: str, value: Any, n: int) -> np.ndarray:
    """A finite float vector of length ``n`` (a scalar when ``n == 1``)."""
    arr = real_array(name, value)
    if arr.ndim == 0 and n == 1:
        arr = arr.reshape(1)
    if arr.shape != (n,):
        raise DimensionError(f"{name}: expected shape ({n},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name}: expected finite entries, got NaN or inf")
    return arr
