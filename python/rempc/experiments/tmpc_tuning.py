"""CT-TMPC's recorded tracking weights for the genset, and how they are made (paper §V.C).

Two baselines, each tuned by :func:`rempc.tuning.tune_tracking_weights` (Bryson-normalised
Cholesky factors, Powell stopped on a relative tolerance) on a 150 s random power reference:

* the paper's: the closed loop runs on the controller's own linear model (an offline tuning
  that needs no plant), from the Bryson diagonal, in two stages (a scale per signal, then
  full Cholesky factors over the physical states and the inputs); recorded in
  ``data/ct_tmpc_weights.json`` (the comparison's ``CT-TMPC``);
* the strongest tracking controller we can make: the full genset
  (:class:`rempc.engine.Genset`, measurement noise with a fixed seed) as the plant, starting
  from the paper's tuning and retuning a scale per signal (a closed loop on the plant costs
  about four times one on the linear model, which leaves room for six parameters to
  converge, not twelve); recorded in ``data/ct_tmpc_weights_plant.json``
  (``CT-TMPC-plant``).

:func:`rempc.experiments.paper.tracking_weights` loads either; :func:`recorded_tuning` gives
the whole record (convergence per stage, objective history, reference, W, start).

The Bryson ranges (:func:`bryson_ranges`) are the widths of the operating ranges of Table I:
engine speed 1500–2500 rpm, turbocharger speed 50–140 krpm, VGT position and demand 65–85 %,
injection duration 0.35–1.0 ms, load torque 0–400 Nm. ``examples/tune_ct_tmpc.py`` reruns
either tuning.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rempc.errors import InvalidArgumentError
from rempc.experiments.paper import PLANT_TUNING_FILE, TUNING_FILE

__all__ = ["PACKAGED_FILES", "PLANTS", "GensetPlant", "bryson_ranges", "recorded_tuning",
           "tune_genset", "TUNING_SEED", "TUNING_W"]

#: The tuning plants: the controller's own linear model, or the full genset.
PLANTS = ("linear", "nonlinear")

#: The packaged record of each tuning.
PACKAGED_FILES: dict[str, Path] = {"linear": TUNING_FILE, "nonlinear": PLANT_TUNING_FILE}

#: Seed of the tuning reference (the comparison skips the seeds a record names).
TUNING_SEED = 42

#: The disturbance box the packaged tunings were made with: W identified by the full
#: reproduction run on the J_e = 2.0 kg m² plant (rad/s, rad/s, % per step; −6.41 … +0.77 rpm
#: in engine speed).
TUNING_W = {"lo": (-0.671068662807146, -365.5815110567744, -0.01637865458368195),
            "hi": (0.08083535339428408, 141.9289101583709, 0.0163983591834418)}


def bryson_ranges(limits: Any) -> tuple[np.ndarray, np.ndarray]:
    """Bryson ranges of the genset's reduced state ``[ω_e, ω_t, x_vgt]`` and input
    ``[t_δ, τ_load, u_vgt]``: the widths of their operating ranges (rad/s, rad/s, %; ms, Nm, %).

    The VGT position has no bound of its own; it follows its demand, so it takes the demand's.

    Examples
    --------
    >>> from rempc.engine import Genset
    >>> xr, ur = bryson_ranges(Genset().limits)
    >>> xr.round(1).tolist(), ur.round(2).tolist()
    ([104.7, 9424.8, 20.0], [0.65, 400.0, 20.0])
    """
    def width(r: tuple[float, float]) -> float:
        return float(r[1] - r[0])

    xr = np.array([width(limits.omega_e), width(limits.omega_t), width(limits.u_vgt)])
    ur = np.array([width(limits.t_delta), width(limits.tau_load), width(limits.u_vgt)])
    return xr, ur


@dataclass
class GensetPlant:
    """The full genset as the plant of a tuning closed loop (picklable).

    ``plant(ctrl, reference)`` runs :func:`rempc.experiments.closed_loop.simulate_closed_loop`
    from :meth:`start` (the plant's fuel-optimal steady state for the first request, where
    every comparison run starts) with measurement noise of seed ``seed`` (the same noise for
    every evaluation, so the objective is a deterministic function of the weights) and
    returns the cumulative economic cost on the plant; ``inf`` if the plant left its physical
    domain.
    """

    genset: Any
    reduced: Any
    psi: float
    seed: int = 7
    name: str = "nonlinear genset"
    _starts: dict = field(default_factory=dict, repr=False, compare=False)

    def start(self, p0: float) -> tuple[np.ndarray, np.ndarray]:
        """The plant's fuel-optimal steady state and its input for the request ``p0`` (kW),
        as :func:`rempc.experiments.paper.initial_state`; solved once per request."""
        key = float(p0)
        if key not in self._starts:
            ss = self.genset.steady_state(key)
            self._starts[key] = (np.asarray(ss.x, float), np.asarray(ss.u, float))
        return self._starts[key]

    def __call__(self, ctrl: Any, reference: Any) -> float:
        from rempc.experiments.closed_loop import simulate_closed_loop

        p = np.ravel(reference)
        x0, u0 = self.start(p[0])
        res = simulate_closed_loop(ctrl, self.genset, self.reduced, p, psi=self.psi, x0=x0,
                                   u_prev0=u0, seed=self.seed)
        return float("inf") if res.failed_at is not None else res.cumulative_cost


def _check_plant(plant: str) -> str:
    if plant not in PLANTS:
        raise InvalidArgumentError(f"plant: expected one of {PLANTS}, got {plant!r}")
    return plant


def tune_genset(plant: str = "linear", *, w_lo: Any = None, w_hi: Any = None,
                duration_s: float = 150.0, seed: int = TUNING_SEED, start_kw: float = 20.0,
                settings: Any = None, Q0: Any = None, R0: Any = None,
                noise_seed: int | None = None, **tune_kwargs: Any) -> Any:
    """Tune CT-TMPC on the genset as the comparison runs it (N, Q_V, R_V of ``settings``).

    Parameters
    ----------
    plant : {"linear", "nonlinear"}
        The controller's own linear model (the paper's offline tuning) or the full genset.
    w_lo, w_hi : array_like, shape (3,), optional
        The disturbance box of the controller (rad/s, rad/s, %): its constraints are
        tightened for it, as in the comparison (default :data:`TUNING_W`).
    duration_s, seed, start_kw : float, int, float
        The random power reference (:func:`rempc.experiments.reference.random_power_reference`).
    settings : rempc.experiments.paper.PaperSettings, optional
        Operating point, Ψ, N, Q_V, R_V (default ``PaperSettings()``).
    Q0, R0 : array_like, optional
        Start (default the Bryson diagonal of :func:`bryson_ranges`).
    noise_seed : int, optional
        Measurement-noise seed of the genset closed loop (default ``seed + 7``, the
        comparison runs' rule).
    **tune_kwargs
        Passed to :func:`rempc.tuning.tune_tracking_weights` (``method``, ``xtol``, ``ftol``,
        ``parametrisation``, ``max_evaluations``, ``callback``, ``path`` …).

    Returns
    -------
    rempc.tuning.TuningResult
        With the reference, W and plant in its ``settings``.
    """
    from rempc.experiments.paper import PaperSettings, genset_setup, with_disturbance_box
    from rempc.experiments.reference import random_power_reference
    from rempc.tuning import tune_tracking_weights

    _check_plant(plant)
    s = PaperSettings() if settings is None else settings
    setup = genset_setup(s.op_kw, s.psi)
    w_lo = np.asarray(TUNING_W["lo"] if w_lo is None else w_lo, float).ravel()
    w_hi = np.asarray(TUNING_W["hi"] if w_hi is None else w_hi, float).ravel()
    noise_seed = int(seed) + 7 if noise_seed is None else int(noise_seed)
    model = with_disturbance_box(setup.model, w_lo, w_hi)
    qv = np.zeros(model.n)
    qv[:3] = s.qv
    xr, ur = bryson_ranges(setup.genset.limits)
    ref = random_power_reference(duration_s, seed=seed, start_kw=start_kw)
    the_plant = None if plant == "linear" else GensetPlant(setup.genset, setup.reduced, s.psi,
                                                           seed=noise_seed)
    record = {"seed": int(seed),
              "reference": {"kind": "random_power_reference", "seed": int(seed),
                            "duration_s": float(duration_s), "start_kw": float(start_kw)},
              "w_lo": w_lo.tolist(), "w_hi": w_hi.tolist(), "op_kw": s.op_kw, "psi": s.psi,
              "qv": list(s.qv), "rv": s.rv,
              "start": "Bryson diagonal" if Q0 is None and R0 is None else "given",
              **({"noise_seed": int(noise_seed)} if plant == "nonlinear" else {})}
    record.update(tune_kwargs.pop("record", None) or {})
    return tune_tracking_weights(model, setup.cost, ref, N=s.N, QV=np.diag(qv),
                                 RV=s.rv * np.eye(model.m), Q0=Q0, R0=R0, x_range=xr,
                                 u_range=ur, plant=the_plant, record=record, **tune_kwargs)


def recorded_tuning(plant: str = "linear") -> Any:
    """The packaged tuning record of ``plant`` ("linear" or "nonlinear").

    Returns
    -------
    rempc.tuning.TuningResult

    Examples
    --------
    >>> rec = recorded_tuning("nonlinear")
    >>> rec.plant, rec.converged, len(rec.history["cost"]) == rec.n_evaluations
    ('nonlinear genset', True, True)
    """
    from rempc.tuning import TuningResult

    return TuningResult.load(PACKAGED_FILES[_check_plant(plant)])
