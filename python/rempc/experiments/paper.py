"""The paper's §V, end to end: disturbance identification, Figures 1–4 and the cost table.

:func:`reproduce` runs everything and writes ``fig1.png`` … ``fig4.png``, ``results.json`` and
``REPORT.md`` into an output folder. ``quick=True`` shortens every run (about a minute on two
cores: what the README's main command runs); ``quick=False`` is the full reproduction.

Each closed-loop run is an independent task ``(kind, settings, reference seed)`` executed by
:func:`rempc.experiments.identification.run_campaign`, so the runs of a figure go to a process
pool, a given executor, or a Dask cluster alike. Every task rebuilds the genset and its reduced
model in the worker from the same deterministic settings, so results do not depend on where a
task ran.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from rempc.engine import RPM
from rempc.errors import InvalidArgumentError

__all__ = ["PaperSettings", "GensetSetup", "genset_setup", "make_controller", "run_one",
           "reproduce", "CONTROLLER_KINDS", "initial_state",
           "tracking_weights", "default_tracking_weights", "with_disturbance_box", "TUNING_FILE"]


#: The controllers of the comparison, by the paper's names.
CONTROLLER_KINDS = ("CT-TEMPC", "CT-TEMPC-H", "TEMPC", "CT-EMPC", "CT-EMPC-D", "CT-TMPC")

_TUNING_FILE = Path(__file__).with_name("data") / "ct_tmpc_weights.json"


@dataclass(frozen=True)
class PaperSettings:
    """Everything that defines a reproduction run (stored in ``results.json``).

    Attributes
    ----------
    quick : bool
        Short runs (tests and the README's main command) instead of the paper's lengths.
    seed : int
        Base seed of references and measurement noise.
    op_kw : float
        Power (kW) of the fuel-optimal steady state the reduced model is linearised at.
    psi : float
        Fuel weight Ψ of the cost (kW per kg/s).
    N : int
        Horizon of the comparison controllers (the paper: 10).
    qv : tuple of float
        Diagonal of Q_V over the physical states ``[ω_e, ω_t, x_vgt]`` (per rad/s, rad/s, %)
        for CT-TEMPC, TEMPC and CT-TMPC; R_V is ``rv`` times I over the inputs.
    qv_h : float
        The multiplier of Q_V and R_V for CT-TEMPC-H ("Q_V large").
    w0_hi : tuple of float
        Half-widths of the conservative initial box W⁰ of the identification
        (rad/s, rad/s, %).
    """

    quick: bool = True
    seed: int = 0
    op_kw: float = 38.5
    psi: float = 100.0
    N: int = 10
    qv: tuple[float, float, float] = (1.0, 0.01, 1.0)
    rv: float = 1.0
    qv_h: float = 1000.0
    w0_hi: tuple[float, float, float] = (5.0 * RPM * 6.0, 3000.0 * RPM, 0.05)
    ident_rounds: int = 0          # 0: 2 (quick) / 5 (full)
    ident_runs: int = 0            # 0: 2 (quick) / 8 (full)
    ident_duration_s: float = 0.0  # 0: 20 s (quick) / 60 s (full)
    run_duration_s: float = 0.0    # 0: 20 s (quick) / 60 s (full)
    fig2_duration_s: float = 0.0   # 0: 20 s (quick) / 30 s (full)
    fig2_horizons: tuple[int, ...] = (10, 13, 16)

    def resolved(self) -> PaperSettings:
        """The settings with every 0 ("default") replaced by its quick or full value."""
        q = self.quick
        return replace(
            self,
            ident_rounds=self.ident_rounds or (2 if q else 5),
            ident_runs=self.ident_runs or (2 if q else 8),
            ident_duration_s=self.ident_duration_s or (20.0 if q else 60.0),
            run_duration_s=self.run_duration_s or (20.0 if q else 60.0),
            fig2_duration_s=self.fig2_duration_s or (20.0 if q else 30.0),
        )


@dataclass
class GensetSetup:
    """The plant, its reduction, the controller's nominal model and the economic cost."""

    genset: Any
    reduced: Any
    model: Any  # slew-augmented LinearModel without W
    cost: Any


_SETUP_CACHE: dict[tuple[float, float], GensetSetup] = {}


def genset_setup(op_kw: float = 38.5, psi: float = 100.0) -> GensetSetup:
    """Build (once per process) the genset, its reduced model at ``op_kw`` and the paper cost.

    Parameters
    ----------
    op_kw : float
        Power of the linearisation point (kW).
    psi : float
        Fuel weight of the cost.

    Returns
    -------
    GensetSetup
    """
    key = (float(op_kw), float(psi))
    if key not in _SETUP_CACHE:
        from rempc.engine import Genset, controller_model, reduce
        from rempc.engine.cost import paper_cost

        g = Genset()
        rm = reduce(g, float(op_kw))
        model = controller_model(rm, W=None, slew=True)
        _SETUP_CACHE[key] = GensetSetup(genset=g, reduced=rm, model=model,
                                        cost=paper_cost(rm, psi=psi))
    return _SETUP_CACHE[key]


def with_disturbance_box(model: Any, w_lo: Any, w_hi: Any) -> Any:
    """The model with the box W on its physical states (zero on the previous-input block)."""
    import rempc

    return model.with_disturbance(rempc.Zonotope.box(w_lo, w_hi))


TUNING_FILE = _TUNING_FILE


def default_tracking_weights(model: Any) -> tuple[np.ndarray, np.ndarray]:
    """The untuned starting point of CT-TMPC's Q, R: diagonal, scaled by the size of each
    signal (ω_e and ω_t in rad/s, x_vgt in %; t_δ in ms, τ in Nm, u_vgt in %), zero weight on
    the previous-input block of the slew-augmented state."""
    q = np.zeros(model.n)
    q[:3] = [1.0, 1e-4, 0.1]
    return np.diag(q + 1e-9), np.diag([10.0, 1e-3, 0.01])


def tracking_weights(model: Any) -> tuple[np.ndarray, np.ndarray]:
    """CT-TMPC's Q, R: the recorded offline tuning (``examples/tune_ct_tmpc.py``) if present
    and of the model's size, else :func:`default_tracking_weights`."""
    if _TUNING_FILE.exists():
        from rempc.tuning import TuningResult

        Q, R = TuningResult.load(_TUNING_FILE).weights()
        if Q.shape == (model.n, model.n) and R.shape == (model.m, model.m):
            return Q, R
    return default_tracking_weights(model)


def make_controller(kind: str, setup: GensetSetup, w_lo: Any, w_hi: Any, *,
                    settings: PaperSettings, N: int | None = None) -> Any:
    """One of :data:`CONTROLLER_KINDS` on the genset model with the box ``[w_lo, w_hi]``.

    Parameters
    ----------
    kind : str
        The paper's name of the controller.
    setup : GensetSetup
    w_lo, w_hi : array_like, shape (3,)
        The disturbance box on ``[ω_e, ω_t, x_vgt]``.
    settings : PaperSettings
    N : int, optional
        Horizon (default ``settings.N``).

    Returns
    -------
    rempc.controllers.HorizonController
    """
    from rempc import controllers as c

    model = with_disturbance_box(setup.model, w_lo, w_hi)
    N = settings.N if N is None else int(N)
    qv = np.zeros(model.n)
    qv[:3] = settings.qv
    QV, RV = np.diag(qv), settings.rv * np.eye(model.m)
    common: dict[str, Any] = dict(N=N, feedback="optimal")
    if kind == "CT-TEMPC":
        return c.CtTempc(model, setup.cost, QV=QV, RV=RV, **common)
    if kind == "CT-TEMPC-H":
        return c.CtTempcH(model, setup.cost, QV=settings.qv_h * QV, RV=settings.qv_h * RV,
                          **common)
    if kind == "TEMPC":
        return c.Tempc(model, setup.cost, QV=QV, RV=RV, **common)
    if kind == "CT-EMPC":
        return c.CtEmpc(model, setup.cost, **common)
    if kind == "CT-EMPC-D":
        return c.CtEmpcD(model, setup.cost, **common)
    if kind == "CT-TMPC":
        Q, R = tracking_weights(model)
        return c.CtTmpc(model, setup.cost, QV=QV, RV=RV, Q=Q, R=R, **common)
    raise InvalidArgumentError(f"kind: expected one of {CONTROLLER_KINDS}, got {kind!r}")


def initial_state(setup: GensetSetup, w_lo: Any, w_hi: Any, p0_kw: float,
                  settings: PaperSettings) -> tuple[np.ndarray, np.ndarray]:
    """The common initial plant state of every run: the plant's steady state for ``p0_kw`` at
    the engine speed of CT-TEMPC's robust target (the fuel-optimal plant point sits on the
    1500 rpm bound, where measurement noise alone would put any controller outside Y_0).

    Returns
    -------
    (x0, u0) : ndarray (5,), ndarray (3,)
        Plant state and the input that holds it.
    """
    ctrl = make_controller("CT-TEMPC", setup, w_lo, w_hi, settings=settings)
    status, xs, _ = ctrl.target_model([p0_kw])
    speed = None
    if status == "solved":
        speed = float(xs[0] + ctrl.model.x_offset[0]) / RPM
    ss = setup.genset.steady_state(p0_kw, speed_rpm=speed)
    return np.asarray(ss.x, float), np.asarray(ss.u, float)


def run_one(kind: str, settings_dict: dict[str, Any], w_lo: Any, w_hi: Any, reference: str,
            seed: int, N: int | None = None) -> dict[str, Any]:
    """One closed-loop run as a picklable task; returns its log as plain arrays and summary.

    Parameters
    ----------
    kind : str
        Controller name (:data:`CONTROLLER_KINDS`).
    settings_dict : dict
        ``asdict(PaperSettings)`` (resolved).
    w_lo, w_hi : array_like, shape (3,)
        Disturbance box.
    reference : {"random", "step"}
        The paper's random reference (``run_duration_s``) or the Fig. 2 step
        (``fig2_duration_s``).
    seed : int
        Seed of the reference and of the measurement noise.
    N : int, optional
        Horizon override.
    """
    from rempc.experiments.closed_loop import simulate_closed_loop
    from rempc.experiments.reference import random_power_reference, step_reference

    fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                              for k, v in settings_dict.items()}
    s = PaperSettings(**fields)
    setup = genset_setup(s.op_kw, s.psi)
    ctrl = make_controller(kind, setup, w_lo, w_hi, settings=s, N=N)
    if reference == "step":
        p = step_reference(s.fig2_duration_s, before_kw=20.0, after_kw=57.0, at_s=10.0)
    else:
        p = random_power_reference(s.run_duration_s, seed=seed, start_kw=20.0)
    x0, u0 = initial_state(setup, w_lo, w_hi, float(p[0]), s)
    res = simulate_closed_loop(ctrl, setup.genset, setup.reduced, p, psi=s.psi, x0=x0,
                               u_prev0=u0, seed=seed + 7,
                               name=kind if N is None else f"{kind} N={N}")
    return {"summary": res.summary(), "t": res.t, "p_ref": res.p_ref, "power_kw": res.power_kw,
            "omega_e_rpm": res.x[:len(res.t), 0] / RPM, "lam": res.lam, "w": res.w,
            "status": res.status, "fallback": res.fallback, "solve_time_s": res.solve_time_s,
            "stage_cost": res.stage_cost}


def _ident_task(w_lo: np.ndarray, w_hi: np.ndarray, seed: int, settings_dict: dict) -> np.ndarray:
    s = dict(settings_dict)
    s["run_duration_s"] = s["ident_duration_s"]
    return run_one("CT-TEMPC", s, w_lo, w_hi, "random", seed)["w"]


class _IdentTask:
    """Picklable ``(w_lo, w_hi, seed) -> w`` closure over the settings."""

    def __init__(self, settings_dict: dict[str, Any]) -> None:
        self.settings_dict = settings_dict

    def __call__(self, w_lo: np.ndarray, w_hi: np.ndarray, seed: int) -> np.ndarray:
        return _ident_task(w_lo, w_hi, seed, self.settings_dict)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


@dataclass
class ReproductionResult:
    """What :func:`reproduce` computed: the JSON-ready results and the raw run logs."""

    results: dict[str, Any]
    runs: dict[str, dict[str, Any]] = field(default_factory=dict)
    identification: Any = None


def reproduce(out: str | Path = "reproduce-out", *, quick: bool = True, seed: int = 0,
              workers: int | None = None, scheduler: str | None = None,
              executor: Any = None, progress: bool = True,
              settings: PaperSettings | None = None) -> ReproductionResult:
    """Reproduce the paper's §V and write figures, ``results.json`` and ``REPORT.md``.

    Parameters
    ----------
    out : str or Path
        Output folder (created).
    quick : bool
        Short runs (about a minute) instead of the full lengths.
    seed : int
        Base seed: the same seed gives the same ``results.json`` (timings aside).
    workers : int, optional
        Processes for the independent runs (default: the number of CPUs, at most 4).
    scheduler : str, optional
        A ``dask.distributed`` scheduler address; runs go to that cluster.
    executor : concurrent.futures.Executor, optional
        Run on this executor instead.
    progress : bool
        Progress bars.
    settings : PaperSettings, optional
        Full control over the run (``quick`` and ``seed`` are then taken from it).

    Returns
    -------
    ReproductionResult
    """
    import os

    from rempc.experiments import figures, report
    from rempc.experiments.identification import identify_disturbance_set, run_campaign

    s = (settings or PaperSettings(quick=quick, seed=seed)).resolved()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if workers is None:
        workers = max(1, min(4, os.cpu_count() or 1))
    sd = asdict(s)
    t0 = time.perf_counter()
    bar: Any = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=5, desc="rempc reproduce", unit="stage")

    def tick(label: str) -> None:
        if bar is not None:
            bar.set_postfix_str(label)
            bar.update(1)

    # ---- §V.A: disturbance-set identification (Fig. 1)
    w0 = np.asarray(s.w0_hi, float)
    ident = identify_disturbance_set(
        _IdentTask(sd), -w0, w0, runs_per_round=s.ident_runs, max_rounds=s.ident_rounds,
        seed=s.seed + 100, executor=executor, workers=workers, scheduler=scheduler,
        progress=progress)
    w_lo, w_hi = ident.w_lo, ident.w_hi
    tick("W identified")

    def campaign(tasks: list[tuple]) -> list[dict[str, Any]]:
        return run_campaign(run_one, tasks, executor=executor, workers=workers,
                            scheduler=scheduler)

    seed_run = s.seed + 1
    # ---- Fig. 2: CT-EMPC, 20 -> 57 kW step, N = 10, 13, 16; CT-EMPC-D at N = 10 on the
    # random reference; Fig. 3 and 4 on the same random reference.
    tasks: list[tuple] = [("CT-EMPC", sd, w_lo, w_hi, "step", seed_run, n)
                          for n in s.fig2_horizons]
    kinds = ["CT-TEMPC", "CT-TEMPC-H", "TEMPC", "CT-TMPC", "CT-EMPC-D"]
    tasks += [(k, sd, w_lo, w_hi, "random", seed_run, None) for k in kinds]
    logs = campaign(tasks)
    tick("closed loops run")
    runs: dict[str, dict[str, Any]] = {}
    for log in logs:
        runs[log["summary"]["name"]] = log

    cost = {k: runs[k]["summary"]["cumulative_cost"] for k in runs}
    empc_err = {str(n): runs[f"CT-EMPC N={n}"]["summary"]["steady_state_error_kw"]
                for n in s.fig2_horizons}
    d_log = runs["CT-EMPC-D"]
    # infeasibility is the solver's (or the target's) verdict, not any unsolved step: a step
    # whose SQP stopped at its iteration limit with a certified plan is not infeasible
    d_infeasible = [k for k, st in enumerate(d_log["status"])
                    if st in ("infeasible", "target_infeasible")]
    results: dict[str, Any] = {
        "cost_ratio_ct_tempc_vs_ct_tmpc": cost["CT-TEMPC"] / cost["CT-TMPC"],
        "tempc_failure_time_s": runs["TEMPC"]["summary"]["failure_time_s"],
        "tempc_first_violation_time_s": runs["TEMPC"]["summary"]["violations"]["first_time_s"],
        "ct_empc_steady_error_kw": empc_err,
        "ct_empc_d_infeasible_n10": bool(d_infeasible),
        "ct_empc_d_infeasible_steps": len(d_infeasible),
        "ct_empc_d_first_infeasible_time_s": (float(d_log["t"][d_infeasible[0]])
                                              if d_infeasible else None),
        "w_bounds": {"lo": w_lo, "hi": w_hi, "units": ["rad/s", "rad/s", "%"],
                     "lo_rpm_rpm_pct": w_lo / np.array([RPM, RPM, 1.0]),
                     "hi_rpm_rpm_pct": w_hi / np.array([RPM, RPM, 1.0])},
        "w_coverage": {"miss_fraction": ident.coverage_miss,
                       "rounds": [{"index": r.index, "miss_with_own_W": r.coverage_miss,
                                   "miss_with_next_W": r.coverage_miss_next,
                                   "samples": r.n_samples, "max_rel_change": r.max_rel_change}
                                  for r in ident.rounds],
                       "converged": ident.converged},
        "violations": {k: runs[k]["summary"]["violations"] for k in runs},
        "cumulative_cost": cost,
        "steady_state_error_kw": {k: runs[k]["summary"]["steady_state_error_kw"] for k in runs},
        "solve_time_ms": {k: runs[k]["summary"]["solve_time_ms"] for k in runs},
        "fallback_steps": {k: runs[k]["summary"]["fallback_steps"] for k in runs},
        "seed": s.seed,
        "quick": s.quick,
        "settings": sd,
        "elapsed_s": None,
    }
    figures.fig1(out / "fig1.png", ident)
    figures.fig2(out / "fig2.png", [runs[f"CT-EMPC N={n}"] for n in s.fig2_horizons],
                 s.fig2_horizons, empc_err)
    figures.fig3(out / "fig3.png", [runs[k] for k in ("CT-TEMPC-H", "CT-TEMPC", "TEMPC")],
                 failure_time=results["tempc_failure_time_s"])
    figures.fig4(out / "fig4.png", [runs[k] for k in ("CT-TMPC", "CT-TEMPC")])
    tick("figures")
    results["elapsed_s"] = time.perf_counter() - t0
    results = _jsonable(results)
    (out / "results.json").write_text(json.dumps(results, indent=2, sort_keys=True))
    (out / "REPORT.md").write_text(report.render(results))
    tick("report")
    if bar is not None:
        bar.update(1)
        bar.close()
    return ReproductionResult(results=results, runs=runs, identification=ident)
