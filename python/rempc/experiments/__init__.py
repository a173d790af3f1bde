"""The paper's experiments: reference, closed-loop simulation, W identification, §V runs.

* :mod:`.reference` — the seeded random power request (steps every 5 s, 20–57 kW, ≤ 20 kW).
* :mod:`.closed_loop` — the full genset under a reduced-model controller, with logging.
* :mod:`.identification` — Monte Carlo identification of W (executors, Dask).
* :mod:`.paper` — Figures 1–4, ``results.json`` and ``REPORT.md`` (:func:`reproduce`).
"""

from rempc.experiments.closed_loop import ClosedLoopResult, simulate_closed_loop
from rempc.experiments.identification import (
    IdentificationResult,
    identify_disturbance_set,
    run_campaign,
)
from rempc.experiments.reference import random_power_reference, step_reference

__all__ = [
    "ClosedLoopResult",
    "simulate_closed_loop",
    "IdentificationResult",
    "identify_disturbance_set",
    "run_campaign",
    "random_power_reference",
    "step_reference",
    "reproduce",
]


def reproduce(*args, **kwargs):  # type: ignore[no-untyped-def]
    """Alias of :func:`rempc.experiments.paper.reproduce` (imported lazily)."""
    from rempc.experiments.paper import reproduce as _reproduce

    return _reproduce(*args, **kwargs)
