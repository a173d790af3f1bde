"""The seeded random power reference of the paper's §V.

The paper's reference "is constructed with step changes every 5 seconds of a random size, to
represent an aggressive test-case. The power request is limited between 20 kW and 57 kW with a
maximum absolute step size of 20 kW." Each new level is drawn uniformly from the levels that
respect both limits, so every value is reachable and no clipping piles probability on the bounds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rempc.errors import InvalidArgumentError

__all__ = ["random_power_reference", "request_changes", "step_reference"]


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise InvalidArgumentError(f"{name}: expected a finite positive number, got {value!r}")
    return value


def random_power_reference(
    duration_s: float,
    *,
    dt: float = 0.1,
    seed: int | np.random.Generator | None = 0,
    hold_s: float = 5.0,
    lo_kw: float = 20.0,
    hi_kw: float = 57.0,
    max_step_kw: float = 20.0,
    start_kw: float | None = None,
) -> np.ndarray:
    """Piecewise-constant random power request, one value per control step (kW).

    Parameters
    ----------
    duration_s : float
        Length of the reference in seconds; ``round(duration_s / dt)`` samples are returned.
    dt : float, default 0.1
        Control time step in seconds.
    seed : int, numpy Generator or None, default 0
        Seed of the generator, so that a run is reproducible.
    hold_s : float, default 5.0
        Time between steps in seconds.
    lo_kw, hi_kw : float, default 20 and 57
        Bounds of the request.
    max_step_kw : float, default 20
        Largest absolute change at a step.
    start_kw : float or None
        First level; drawn uniformly in ``[lo_kw, hi_kw]`` when None.

    Returns
    -------
    numpy.ndarray
        ``(K,)`` array of requested power in kW.

    Raises
    ------
    InvalidArgumentError
        If a duration or step is not positive, the bounds are reversed, or ``start_kw`` lies
        outside them.

    Examples
    --------
    >>> p = random_power_reference(20.0, seed=1)
    >>> p.shape
    (200,)
    >>> bool(((p >= 20) & (p <= 57)).all()), bool(np.abs(np.diff(p)).max() <= 20)
    (True, True)
    >>> len(np.unique(p[:50])) == 1  # held for 5 s
    True
    """
    duration_s = _check_positive("duration_s", duration_s)
    dt = _check_positive("dt", dt)
    hold_s = _check_positive("hold_s", hold_s)
    max_step_kw = _check_positive("max_step_kw", max_step_kw)
    if not (math.isfinite(lo_kw) and math.isfinite(hi_kw) and lo_kw <= hi_kw):
        raise InvalidArgumentError(
            f"lo_kw, hi_kw: expected finite lo_kw <= hi_kw, got {lo_kw}, {hi_kw}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    n = round(duration_s / dt)
    hold = max(1, round(hold_s / dt))
    if start_kw is None:
        level = float(rng.uniform(lo_kw, hi_kw))
    else:
        level = float(start_kw)
        if not lo_kw <= level <= hi_kw:
            raise InvalidArgumentError(
                f"start_kw: expected a value in [{lo_kw}, {hi_kw}], got {level}")
    out = np.empty(n)
    for k0 in range(0, n, hold):
        if k0 > 0:
            level = float(rng.uniform(max(lo_kw, level - max_step_kw),
                                      min(hi_kw, level + max_step_kw)))
        out[k0:k0 + hold] = level
    return out


def step_reference(duration_s: float, *, dt: float = 0.1, before_kw: float = 20.0,
                   after_kw: float = 57.0, at_s: float = 10.0) -> np.ndarray:
    """A single step of the power request (the paper's Fig. 2 run: 20 → 57 kW at 10 s).

    Parameters
    ----------
    duration_s : float
        Length in seconds.
    dt : float, default 0.1
        Control time step in seconds.
    before_kw, after_kw : float
        Levels before and after the step (kW).
    at_s : float, default 10
        Time of the step in seconds.

    Returns
    -------
    numpy.ndarray
        ``(K,)`` array of requested power in kW.

    Examples
    --------
    >>> p = step_reference(20.0)
    >>> float(p[99]), float(p[100])
    (20.0, 57.0)
    """
    duration_s = _check_positive("duration_s", duration_s)
    dt = _check_positive("dt", dt)
    n = round(duration_s / dt)
    k = round(at_s / dt)
    out = np.full(n, float(before_kw))
    out[k:] = float(after_kw)
    return out


def request_changes(p_ref: Any) -> np.ndarray:
    """The steps at which a power request changes: every ``k`` with ``p_ref[k] != p_ref[k − 1]``.

    Examples
    --------
    >>> request_changes([20.0, 20.0, 35.0, 35.0, 20.0]).tolist()
    [2, 4]
    """
    p = np.asarray(p_ref, dtype=float).ravel()
    return np.flatnonzero(np.diff(p) != 0.0) + 1
