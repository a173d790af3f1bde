"""Monte Carlo identification of the disturbance set W (docs/method.md §7, paper §V.A).

1. Start with a conservative box ``W⁰``.
2. Run CT-TEMPC with ``Wⁱ`` against the full nonlinear genset on many random references.
3. Record the one-step prediction error ``w_k = x_{k+1} − (A x_k + B u_k)`` of the reduced linear
   model at every step (measurement noise included).
4. ``Wⁱ⁺¹`` is the box between the 0.1 and 99.9 percentiles of each component.
5. Repeat until every bound moves by less than ``rtol`` (2 %) or ``max_rounds`` is reached;
   optionally (``confidence``) also stop when the box each round ran with lies inside the
   confidence interval of the percentiles its own closed loop produced — the iteration is at
   a fixed point as far as the samples can tell (a 0.1 % percentile of a few thousand samples
   rests on a handful of them and moves by more than 2 % from round to round by chance alone).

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
           "percentile_box", "percentile_intervals", "coverage_miss", "run_campaign"]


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


def percentile_intervals(w: np.ndarray, lower: float = 0.1, upper: float = 99.9,
                         confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray,
                                                            np.ndarray, np.ndarray]:
    """Distribution-free confidence intervals of each column's ``lower`` and ``upper``
    percentiles (order statistics, :func:`scipy.stats.quantile_test`).

    Returns
    -------
    (lo_low, lo_high, hi_low, hi_high) : ndarray, shape (n,)
        The interval of the lower percentile and that of the upper one, per component.

    Examples
    --------
    >>> w = np.random.default_rng(0).uniform(-1.0, 1.0, size=(100_000, 1))
    >>> a, b, c, d = percentile_intervals(w)
    >>> bool(a[0] < -0.998 < b[0] and c[0] < 0.998 < d[0])
    True
    """
    from scipy.stats import quantile_test

    w = np.asarray(w, dtype=float)
    if w.ndim != 2 or w.shape[0] < 2:
        raise InvalidArgumentError(f"w: expected an array (K >= 2, n), got shape {w.shape}")
    if not 0.0 < confidence < 1.0:
        raise InvalidArgumentError(f"confidence: expected a level in (0, 1), got {confidence}")
    out = np.empty((4, w.shape[1]))
    for j in range(w.shape[1]):
        for i, pct in enumerate((lower, upper)):
            col = w[:, j]
            q = float(np.percentile(col, pct))
            ci = quantile_test(col, q=q, p=pct / 100.0).confidence_interval(confidence)
            # an interval reaching past the extreme samples is closed at them
            out[2 * i, j] = ci.low if np.isfinite(ci.low) else col.min()
            out[2 * i + 1, j] = ci.high if np.isfinite(ci.high) else col.max()
    return out[0], out[1], out[2], out[3]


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
    #: The ``confidence`` intervals of this round's lower and upper percentiles (None when not
    #: asked for), and whether the box the round ran with lies inside them.
    ci_lo: np.ndarray | None = None
    ci_hi: np.ndarray | None = None
    within_ci: bool | None = None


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
        Whether the last change of every bound was within ``rtol`` or, with ``confidence``,
        the box of the last round lay inside its percentiles' confidence intervals
        (:attr:`converged_by` says which).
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
    #: ``"rtol"``, ``"confidence"`` or None (not converged).
    converged_by: str | None = None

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
    confidence: float | None = None,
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
    confidence : float, optional
        Also converged when every bound of the box a round ran with lies inside the
        ``confidence`` interval (e.g. 0.95) of the percentile that round's samples give
        (:func:`percentile_intervals`): the change is then indistinguishable from sampling
        noise. ``None`` (default): the ``rtol`` test only.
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
    if confidence is not None and not 0.0 < confidence < 1.0:
        raise InvalidArgumentError(f"confidence: expected a level in (0, 1) or None, got "
                                   f"{confidence}")
    rounds: list[IdentificationRound] = []
    samples = np.empty((0, lo.size))
    transient: np.ndarray | None = None
    converged = False
    converged_by: str | None = None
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
        ci_lo = ci_hi = None
        within: bool | None = None
        if confidence is not None and len(samples) >= 2:
            a, b, c, d = percentile_intervals(samples, *percentiles, confidence=confidence)
            # the box is clipped to contain 0 (percentile_box), so are its intervals
            ci_lo = np.stack([np.minimum(a, 0.0), np.minimum(b, 0.0)])
            ci_hi = np.stack([np.maximum(c, 0.0), np.maximum(d, 0.0)])
            within = bool(np.all((ci_lo[0] <= lo) & (lo <= ci_lo[1]))
                          and np.all((ci_hi[0] <= hi) & (hi <= ci_hi[1])))
        rounds.append(IdentificationRound(
            index=i, w_lo=lo, w_hi=hi, next_lo=nlo, next_hi=nhi, n_samples=len(samples),
            coverage_miss=coverage_miss(samples, lo, hi),
            coverage_miss_next=coverage_miss(samples, nlo, nhi), max_rel_change=change,
            ci_lo=ci_lo, ci_hi=ci_hi, within_ci=within))
        lo, hi = nlo, nhi
        if change <= rtol or within:
            converged = True
            converged_by = "rtol" if change <= rtol else "confidence"
            break
    return IdentificationResult(w_lo=lo, w_hi=hi, rounds=rounds, converged=converged,
                                samples=samples, transient=transient, converged_by=converged_by)
