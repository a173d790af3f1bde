"""The Python layer's one way of validating arguments, with typed errors.

Every error names the argument and the expected shape or property: a value that is not a real
number array (strings, ragged lists, complex numbers, objects) or has the wrong shape is a
:class:`~rempc.DimensionError`; NaN or infinite entries are a :class:`~rempc.DimensionError`
too (the rule the model and the native core apply). Scalars (:func:`integer`,
:func:`real`, :func:`choice`) of the wrong type are an :class:`~rempc.ArgumentTypeError`
(both an :class:`~rempc.InvalidArgumentError` and a ``TypeError``), out of range an
:class:`~rempc.InvalidArgumentError`: ``max_iter=1.5``, ``N=None`` or ``tol="a"`` never
reach numpy or the native module as a bare ``TypeError``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rempc.errors import ArgumentTypeError, DimensionError, InvalidArgumentError

__all__ = [
    "ArgumentTypeError",
    "real_array",
    "matrix",
    "vector",
    "integer",
    "real",
    "choice",
    "optional",
]

#: The largest horizon (or other count) a Python entry point accepts; the native core also
#: refuses any size whose workspace exceeds its stated memory limit.
MAX_COUNT = 10**7


def real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; complex, non-numeric and ragged values are errors."""
    if value is None or isinstance(value, (str, bytes)):
        raise DimensionError(
            f"{name}: expected a real number array, got {type(value).__name__} {value!r}"
        )
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise DimensionError(
            f"{name}: expected a real number array, got a ragged {type(value).__name__} ({exc})"
        ) from exc
    if raw.dtype.kind == "c":
        raise DimensionError(f"{name}: expected real numbers, got complex values")
    # bool, int, uint and float dtypes only (as the native conversion): object arrays (mixed
    # lists such as [1.0, None]), strings and dates are refused, never guessed at
    if raw.dtype.kind not in "biuf":
        raise DimensionError(
            f"{name}: expected a real number array, got dtype {raw.dtype} "
            f"(from {type(value).__name__})"
        )
    return raw.astype(float)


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


def integer(name: str, value: Any, *, minimum: int = 0, maximum: int = MAX_COUNT) -> int:
    """``value`` as an ``int`` in ``[minimum, maximum]``: a Python or numpy integer (not a
    bool, not a float such as ``1.5`` or ``2.0``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ArgumentTypeError(
            f"{name}: expected an integer in [{minimum}, {maximum}], "
            f"got {type(value).__name__} {value!r}"
        )
    v = int(value)
    if not minimum <= v <= maximum:
        raise InvalidArgumentError(
            f"{name}: expected an integer in [{minimum}, {maximum}], got {v}"
        )
    return v


def real(
    name: str,
    value: Any,
    *,
    minimum: float = -np.inf,
    maximum: float = np.inf,
    strict_minimum: bool = False,
) -> float:
    """``value`` as a finite ``float`` in ``[minimum, maximum]`` (``(minimum, maximum]`` with
    ``strict_minimum``): a real Python or numpy number, not a bool, string or complex."""
    bound = f"{'(' if strict_minimum else '['}{minimum}, {maximum}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise ArgumentTypeError(
            f"{name}: expected a finite real number in {bound}, got "
            f"{type(value).__name__} {value!r}"
        )
    v = float(value)
    low_ok = v > minimum if strict_minimum else v >= minimum
    if not (np.isfinite(v) and low_ok and v <= maximum):
        raise InvalidArgumentError(f"{name}: expected a finite real number in {bound}, got {v}")
    return v


def choice(name: str, value: Any, options: tuple[str, ...]) -> str:
    """``value``, one of the strings ``options``."""
    if not isinstance(value, str):
        raise ArgumentTypeError(
            f"{name}: expected one of {', '.join(map(repr, options))}, "
            f"got {type(value).__name__} {value!r}"
        )
    if value not in options:
        raise InvalidArgumentError(
            f"{name}: expected one of {', '.join(map(repr, options))}, got {value!r}"
        )
    return value


def optional(check: Any, name: str, value: Any, **kw: Any) -> Any:
    """``None`` or ``check(name, value, **kw)``."""
    return None if value is None else check(name, value, **kw)
