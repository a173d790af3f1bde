"""Monte Carlo identification of the disturbance set W (docs/method.md §7, paper §V.A).

1. Start with a conservative box ``W⁰``.
2. Run CT-TEMPC with ``Wⁱ`` against the full nonlinear genset on many random references.
3. Record the one-step prediction error ``w_k = x_{k+1} − (A x_k + B u_k)`` of the reduced linear
   model at every step (measurement noise included).
4. ``Wⁱ⁺¹`` is the box between the 0.1 and 99.9 percentiles of each component.
5. Repeat until every bound moves by less than ``rtol`` (2 %) or ``max_rounds`` is reached.

Because percentiles are used the guarantee becomes practical, not absolute: the fraction of
steps with ``w_k ∉ W`` (the *coverage miss*) is reported for every round.

**Residual mode** (docs/method.md §9): for a controller driven by an offset-free observer the
samples are its residual ``x̂_{k+1} − (A x̂_k + B u_k + B_d d̂_k)`` instead of the measured
one-step error (``simulate_closed_loop(..., measured=True)`` logs it as ``w``), stacked with
the estimation error ``x − x̂`` so that the same rounds give W and the box E the output set is
shrunk by: :func:`rempc.experiments.offset_free.identify_residual_w`. The iteration here is the
same; only what ``run_errors`` returns differs.

Campaigns run through any :class:`concurrent.futures.Executor` (a process pool by default), or
on a Dask cluster when a scheduler address is given (``dask.distributed``), so that a user who
outgrows one machine points the same call at a cluster.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rempc.errors import InvalidArgumentError

__all__ = ["IdentificationRound", "IdentificationResult", "identify_disturbance_set",
           "percentile_box", "coverage_miss", "run_campaign"]


def percentile_box(w: np.ndarray, lower: float = 0.1, upper: float = 99.9
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Per-component percentile bounds of prediction errors.

    Parameters
    ----------
    w : ndarray, shape (K, n)
        Prediction errors, one row per step.
    lower, upper : float
        Percentiles in ``[0, 100]`` (the paper: 0.1 and 99.9).

    Returns
    -------
    (lo, hi) : tuple of ndarray, shape (n,)
        The box bounds. A box that does not contain 0 is widened to contain it (Assumption 1).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> lo, hi = percentile_box(rng.normal(size=(100000, 2)))
    >>> bool(np.allclose(hi, 3.09, atol=0.1) and np.allclose(lo, -3.09, atol=0.1))
    True
    """
    w = np.asarray(w, dtype=float)
    if w.ndim != 2 or w.shape[0] < 2 or not np.all(np.isfinite(w)):
        raise InvalidArgumentError(f"w: expected a finite (K >= 2, n) array, got shape {w.shape}")
    if not 0.0 <= lower < upper <= 100.0:
        raise InvalidArgumentError(f"lower, upper: expected 0 <= lower < upper <= 100, got "
                                   f"{lower}, {upper}")
    lo = np.minimum(np.percentile(w, lower, axis=0), 0.0)
    hi = np.maximum(np.percentile(w, upper, axis=0), 0.0)
    return lo, hi


def coverage_miss(w: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Fraction of rows of ``w`` outside the box ``[lo, hi]`` (any component).

    Examples
    --------
    >>> coverage_miss(np.array([[0.0], [2.0], [-0.5], [0.9]]), np.array([-1.0]), np.array([1.0]))
    0.25
    """
    w = np.asarray(w, dtype=float)
    if w.size == 0:
        return 0.0
    out = (w < lo).any(axis=1) | (w > hi).any(axis=1)
    return float(np.mean(out))


@dataclass
class IdentificationRound:
    """One round: the box used by the controller, the errors seen, the next box."""

    index: int
    w_lo: np.ndarray
    w_hi: np.ndarray
    next_lo: np.ndarray
    next_hi: np.ndarray
    n_samples: int
    coverage_miss: float          # fraction of this round's w outside the box it ran with
    coverage_miss_next: float     # fraction outside the box it produced
    max_rel_change: float


@dataclass
class IdentificationResult:
    """Outcome of :func:`identify_disturbance_set`.

    Attributes
    ----------
    w_lo, w_hi : ndarray
        The final box ``W``.
    rounds : list of IdentificationRound
        Every round, in order.
    converged : bool
        Whether the last change of every bound was within ``rtol``.
    samples : ndarray, shape (K, n)
        The prediction errors of the last round (for the histograms of Fig. 1).
    transient : ndarray of bool, shape (K,) or None
        Which of ``samples`` were taken in a transient (as tagged by ``run_errors``; None if
        it returned plain arrays).
    """

    w_lo: np.ndarray
    w_hi: np.ndarray
    rounds: list[IdentificationRound]
    converged: bool
    samples: np.ndarray
    transient: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def coverage_miss(self) -> float:
        """Fraction of the last round's errors outside the final box."""
        return self.rounds[-1].coverage_miss_next if self.rounds else float("nan")


def run_campaign(task: Callable[..., Any], args: Sequence[tuple[Any, ...]], *,
                 executor: Executor | None = None, workers: int | None = None,
                 scheduler: str | None = None,
                 on_done: Callable[[], None] | None = None) -> list[Any]:
    """Map ``task(*a)`` over ``args`` on an executor, a Dask cluster, or serially.

    Parameters
    ----------
    task : callable
        A picklable top-level function.
    args : sequence of tuple
        Arguments of each call.
    executor : concurrent.futures.Executor, optional
        Used as given (not shut down).
    workers : int, optional
        Without ``executor`` and ``scheduler``: ``1`` (or ``None`` with one task) runs serially
        in this process; more starts a :class:`~concurrent.futures.ProcessPoolExecutor`.
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler (e.g. ``"tcp://10.0.0.5:8786"``); needs the
        ``cluster`` extra.
    on_done : callable, optional
        Called once as each task finishes (in completion order), e.g. to advance a progress
        bar.

    Returns
    -------
    list
        The results, in the order of ``args``.
    """
    tick = on_done if on_done is not None else (lambda: None)
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError as exc:  # pragma: no cover - depends on the extra
            raise InvalidArgumentError("scheduler: dask.distributed is not installed "
                                       "(pip install 'rempc[cluster]')") from exc
        from dask.distributed import as_completed as dask_completed

        with Client(scheduler) as client:
            futures = [client.submit(task, *a, pure=False) for a in args]
            for _ in dask_completed(futures):
                tick()
            return list(client.gather(futures))
    if executor is not None:
        return _gather(executor, task, args, tick)
    if workers is None or workers <= 1 or len(args) <= 1:
        out = []
        for a in args:
            out.append(task(*a))
            tick()
        return out
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return _gather(pool, task, args, tick)


def _gather(executor: Executor, task: Callable[..., Any], args: Sequence[tuple[Any, ...]],
            tick: Callable[[], None]) -> list[Any]:
    """Submit every task, tick as each completes, return the results in submission order."""
    futures = [executor.submit(task, *a) for a in args]
    for _ in as_completed(futures):
        tick()
    return [f.result() for f in futures]


def identify_disturbance_set(
    run_errors: Callable[[np.ndarray, np.ndarray, int], np.ndarray | dict[str, np.ndarray]],
    w0_lo: Any,
    w0_hi: Any,
    *,
    runs_per_round: int = 8,
    max_rounds: int = 5,
    rtol: float = 0.02,
    percentiles: tuple[float, float] = (0.1, 99.9),
    seed: int = 0,
    executor: Executor | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
    on_run_done: Callable[[], None] | None = None,
) -> IdentificationResult:
    """Iterate closed-loop Monte Carlo campaigns until the percentile box of ``w`` settles.

    Parameters
    ----------
    run_errors : callable ``(w_lo, w_hi, seed) -> ndarray (K, n)`` or mapping
        One closed-loop run with the controller built for the box ``[w_lo, w_hi]`` on the
        random reference of ``seed``; returns its one-step prediction errors, or a mapping
        with those as ``"w"`` and a boolean ``"transient"`` (K,) tagging the samples taken in
        a transient (kept for Fig. 1's split). Must be a picklable top-level function to run
        on processes or a cluster.
    w0_lo, w0_hi : array_like, shape (n,)
        The conservative initial box ``W⁰``.
    runs_per_round : int
        Closed-loop runs (random references) per round.
    max_rounds : int
        Upper bound on the number of rounds.
    rtol : float
        Convergence: every bound changes by at most ``rtol`` relative to its magnitude.
    percentiles : (float, float)
        Lower and upper percentiles of the box (paper: 0.1 and 99.9).
    seed : int
        Base seed; run ``r`` of round ``i`` uses ``seed + 1000 i + r``.
    executor, workers, scheduler
        Where the runs of a round execute (see :func:`run_campaign`).
    progress : bool
        Show a tqdm progress bar over rounds.
    on_run_done : callable, optional
        Called as each closed-loop run finishes (see :func:`run_campaign`).

    Returns
    -------
    IdentificationResult

    Raises
    ------
    InvalidArgumentError
        If the initial box is malformed or a count is not positive.
    """
    lo = np.asarray(w0_lo, dtype=float).ravel()
    hi = np.asarray(w0_hi, dtype=float).ravel()
    if lo.shape != hi.shape or not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)) \
            or np.any(lo > 0) or np.any(hi < 0):
        raise InvalidArgumentError("w0_lo, w0_hi: expected finite boxes of equal shape "
                                   "containing 0")
    if runs_per_round < 1 or max_rounds < 1:
        raise InvalidArgumentError("runs_per_round, max_rounds: expected positive integers")
    if not (math.isfinite(rtol) and rtol > 0):
        raise InvalidArgumentError(f"rtol: expected a positive tolerance, got {rtol}")
    rounds: list[IdentificationRound] = []
    samples = np.empty((0, lo.size))
    transient: np.ndarray | None = None
    converged = False
    it: Any = range(max_rounds)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc="identify W", leave=False)
    for i in it:
        args = [(lo, hi, seed + 1000 * i + r) for r in range(runs_per_round)]
        parts = run_campaign(run_errors, args, executor=executor, workers=workers,
                             scheduler=scheduler, on_done=on_run_done)
        ws = [np.asarray(p["w"] if isinstance(p, dict) else p, float).reshape(-1, lo.size)
              for p in parts]
        samples = np.vstack(ws)
        tagged = all(isinstance(p, dict) and "transient" in p for p in parts)
        transient = (np.concatenate([np.asarray(p["transient"], bool).reshape(-1)
                                     for p in parts]) if tagged else None)
        if transient is not None and transient.shape != (len(samples),):
            raise InvalidArgumentError("run_errors: 'transient' must tag every sample of 'w'")
        nlo, nhi = percentile_box(samples, *percentiles)
        scale = np.maximum(np.maximum(np.abs(lo), np.abs(hi)), 1e-12)
        change = float(max(np.max(np.abs(nlo - lo) / scale), np.max(np.abs(nhi - hi) / scale)))
        rounds.append(IdentificationRound(
            index=i, w_lo=lo, w_hi=hi, next_lo=nlo, next_hi=nhi, n_samples=len(samples),
            coverage_miss=coverage_miss(samples, lo, hi),
            coverage_miss_next=coverage_miss(samples, nlo, nhi), max_rel_change=change))
        lo, hi = nlo, nhi
        if change <= rtol:
            converged = True
            break
    return IdentificationResult(w_lo=lo, w_hi=hi, rounds=rounds, converged=converged,
                                samples=samples, transient=transient)
