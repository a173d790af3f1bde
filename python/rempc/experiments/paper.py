"""The paper's §V, end to end: disturbance identification, Figures 1–5, the cost comparison.

:func:`reproduce` runs everything and writes ``fig1.png`` … ``fig5.png``, ``results.json`` and
``REPORT.md`` into an output folder. ``quick=True`` shortens every run (what the README's main
command runs); ``quick=False`` is the full reproduction.

Every comparison starts where a running plant would be, in the plant's fuel-optimal steady
state of the first request, and is repeated on several random references (seeds) that were not
used to tune the tracking baseline, so each verdict is stated with its spread over seeds.

Each closed-loop run is an independent task ``(kind, settings, reference seed)`` executed by
:func:`rempc.experiments.identification.run_campaign`, so the runs go to a process pool, a
given executor, or a Dask cluster alike. Every task rebuilds the genset and its reduced model
in the worker from the same deterministic settings, so results do not depend on where a task
ran.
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
from rempc.experiments.reference import request_changes

__all__ = [
    "PaperSettings",
    "GensetSetup",
    "genset_setup",
    "make_controller",
    "run_one",
    "reproduce",
    "CONTROLLER_KINDS",
    "BASELINE_KINDS",
    "initial_state",
    "tracking_weights",
    "default_tracking_weights",
    "with_disturbance_box",
    "TUNING_FILE",
    "PLANT_TUNING_FILE",
    "comparison_seeds",
    "PAPER_W_RPM_RPM_PCT",
]


#: The controllers of the comparison, by the paper's names.
CONTROLLER_KINDS = ("CT-TEMPC", "CT-TEMPC-H", "TEMPC", "CT-EMPC", "CT-EMPC-D", "CT-TMPC")
#: The tracking baselines: CT-TMPC tuned on its own linear model (the paper's method) and
#: CT-TMPC tuned on the nonlinear plant (the strongest tracking controller we can make).
BASELINE_KINDS = ("CT-TMPC", "CT-TMPC-plant")
#: The identification also stops when the box a round ran with lies inside the 95 %
#: confidence intervals of the percentiles it produced (a 0.1 % percentile of ≈ 5000 samples
#: rests on ≈ 5 of them and moves by 3–16 % from round to round by chance alone).
IDENT_CONFIDENCE = 0.95

_DATA = Path(__file__).with_name("data")
_TUNING_FILE = _DATA / "ct_tmpc_weights.json"
_PLANT_TUNING_FILE = _DATA / "ct_tmpc_weights_plant.json"

#: The paper's Fig. 1 bounds, read off its histograms (engine speed rpm, turbo speed rpm,
#: VGT position %): about −2 … +1 rpm, ±4×10³ rpm and ±0.1 %.
PAPER_W_RPM_RPM_PCT = {"lo": (-2.0, -4000.0, -0.1), "hi": (1.0, 4000.0, 0.1)}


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
        Power (kW) of the fuel-optimal steady state the reduced model is linearised at
        (38.5 kW, the middle of 20–57 kW: docs/genset.md §6 says why).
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
    ident_rounds, ident_runs, ident_duration_s : int, int, float
        Identification rounds (at most), runs per round and their length (0: quick / full
        default).
    run_duration_s : float
        Length of each comparison run on a random reference (0: 20 s quick / 60 s full).
    fig2_duration_s : float
        Length of the Fig. 2 step run (0: 20 s quick / 30 s full).
    fig2_horizons : tuple of int
        CT-EMPC's horizons in Fig. 2 (empty: 5, 10, 16, 25 quick / 5, 7, 10, 13, 16, 20, 25
        full).
    n_seeds : int
        References of the comparison (0: 5); each is a seed not used by the tuning of the
        tracking baselines.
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
    ident_rounds: int = 0  # 0: 2 (quick) / 8 (full), fewer when converged
    ident_runs: int = 0  # 0: 2 (quick) / 8 (full)
    ident_duration_s: float = 0.0  # 0: 20 s (quick) / 60 s (full)
    run_duration_s: float = 0.0  # 0: 20 s (quick) / 60 s (full)
    fig2_duration_s: float = 0.0  # 0: 20 s (quick) / 30 s (full)
    fig2_horizons: tuple[int, ...] = ()
    n_seeds: int = 0  # 0: 5

    def resolved(self) -> PaperSettings:
        """The settings with every 0 ("default") replaced by its quick or full value."""
        q = self.quick
        return replace(
            self,
            ident_rounds=self.ident_rounds or (2 if q else 8),
            ident_runs=self.ident_runs or (2 if q else 8),
            ident_duration_s=self.ident_duration_s or (20.0 if q else 60.0),
            run_duration_s=self.run_duration_s or (20.0 if q else 60.0),
            fig2_duration_s=self.fig2_duration_s or (20.0 if q else 30.0),
            fig2_horizons=tuple(self.fig2_horizons)
            or ((5, 10, 16, 25) if q else (5, 7, 10, 13, 16, 20, 25)),
            n_seeds=self.n_seeds or 5,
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
        from rempc.engine import Genset, controller_model, paper_cost, reduce

        g = Genset()
        rm = reduce(g, float(op_kw))
        model = controller_model(rm, W=None, slew=True)
        _SETUP_CACHE[key] = GensetSetup(
            genset=g, reduced=rm, model=model, cost=paper_cost(rm, psi=psi)
        )
    return _SETUP_CACHE[key]


def with_disturbance_box(model: Any, w_lo: Any, w_hi: Any) -> Any:
    """The model with the box W on its physical states (zero on the previous-input block)."""
    import rempc

    return model.with_disturbance(rempc.Zonotope.box(w_lo, w_hi))


TUNING_FILE = _TUNING_FILE
PLANT_TUNING_FILE = _PLANT_TUNING_FILE


def default_tracking_weights(model: Any) -> tuple[np.ndarray, np.ndarray]:
    """The untuned starting point of CT-TMPC's Q, R: diagonal, scaled by the size of each
    signal (ω_e and ω_t in rad/s, x_vgt in %; t_δ in ms, τ in Nm, u_vgt in %), zero weight on
    the previous-input block of the slew-augmented state."""
    q = np.zeros(model.n)
    q[:3] = [1.0, 1e-4, 0.1]
    return np.diag(q + 1e-9), np.diag([10.0, 1e-3, 0.01])


def tracking_weights(model: Any, tuned_on: str = "model") -> tuple[np.ndarray, np.ndarray]:
    """CT-TMPC's Q, R from a recorded offline tuning (``examples/tune_ct_tmpc.py``).

    Parameters
    ----------
    model : rempc.LinearModel
        The controller's model (the weights must match its size).
    tuned_on : {"model", "plant"}
        The tuning on the controller's own linear model (the paper's method,
        :data:`TUNING_FILE`) or on the nonlinear plant (:data:`PLANT_TUNING_FILE`).

    Returns
    -------
    (Q, R) : ndarray
        The recorded weights, or :func:`default_tracking_weights` if no record of the model's
        size exists.
    """
    if tuned_on not in ("model", "plant"):
        raise InvalidArgumentError(f"tuned_on: expected 'model' or 'plant', got {tuned_on!r}")
    path = _TUNING_FILE if tuned_on == "model" else _PLANT_TUNING_FILE
    if path.exists():
        from rempc.tuning import TuningResult

        Q, R = TuningResult.load(path).weights()
        if Q.shape == (model.n, model.n) and R.shape == (model.m, model.m):
            return Q, R
    return default_tracking_weights(model)


def _tuning_seeds() -> set[int]:
    """The reference seeds used by the recorded tunings (kept out of the comparison)."""
    from rempc.tuning import TuningResult

    seeds = set()
    for path in (_TUNING_FILE, _PLANT_TUNING_FILE):
        if path.exists():
            st = TuningResult.load(path).settings
            for key in ("seed", "reference_seed"):
                if isinstance(st.get(key), int):
                    seeds.add(int(st[key]))
    return seeds


def comparison_seeds(settings: PaperSettings) -> list[int]:
    """The reference seeds of the comparison: ``n_seeds`` consecutive seeds from
    ``seed + 1``, skipping any seed a recorded tuning used."""
    s = settings.resolved()
    used = _tuning_seeds()
    out: list[int] = []
    k = s.seed + 1
    while len(out) < s.n_seeds:
        if k not in used:
            out.append(k)
        k += 1
    return out


def make_controller(
    kind: str,
    setup: GensetSetup,
    w_lo: Any,
    w_hi: Any,
    *,
    settings: PaperSettings,
    N: int | None = None,
) -> Any:
    """One of :data:`CONTROLLER_KINDS` on the genset model with the box ``[w_lo, w_hi]``.

    Parameters
    ----------
    kind : str
        The paper's name of the controller (:data:`CONTROLLER_KINDS`), or ``"CT-TMPC-plant"``
        (CT-TMPC with the weights tuned on the plant).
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
        return c.CtTempcH(model, setup.cost, QV=settings.qv_h * QV, RV=settings.qv_h * RV, **common)
    if kind == "TEMPC":
        return c.Tempc(model, setup.cost, QV=QV, RV=RV, **common)
    if kind == "CT-EMPC":
        return c.CtEmpc(model, setup.cost, **common)
    if kind == "CT-EMPC-D":
        return c.CtEmpcD(model, setup.cost, **common)
    if kind in BASELINE_KINDS:
        Q, R = tracking_weights(model, "model" if kind == "CT-TMPC" else "plant")
        return c.CtTmpc(model, setup.cost, QV=QV, RV=RV, Q=Q, R=R, **common)
    raise InvalidArgumentError(
        f"kind: expected one of {CONTROLLER_KINDS + BASELINE_KINDS}, got {kind!r}"
    )


def initial_state(setup: GensetSetup, p0_kw: float) -> tuple[np.ndarray, np.ndarray]:
    """The common initial plant state of every run: where a running plant would be, the
    plant's fuel-optimal steady state for the first request ``p0_kw``.

    Returns
    -------
    (x0, u0) : ndarray (5,), ndarray (3,)
        Plant state and the input that holds it.
    """
    ss = setup.genset.steady_state(float(p0_kw))
    return np.asarray(ss.x, float), np.asarray(ss.u, float)


def run_one(
    kind: str,
    settings_dict: dict[str, Any],
    w_lo: Any,
    w_hi: Any,
    reference: str,
    seed: int,
    N: int | None = None,
    name: str | None = None,
) -> dict[str, Any]:
    """One closed-loop run as a picklable task; returns its log as plain arrays and summary.

    Parameters
    ----------
    kind : str
        Controller name (:data:`CONTROLLER_KINDS` or :data:`BASELINE_KINDS`).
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
    name : str, optional
        Label of the run (default ``kind``, with ``N=…`` when ``N`` is given).

    Returns
    -------
    dict
        ``summary`` (:meth:`ClosedLoopResult.summary`) and the logged signals.
    """
    from rempc.experiments.closed_loop import simulate_closed_loop
    from rempc.experiments.reference import random_power_reference, step_reference

    s = _settings_from_dict(settings_dict)
    setup = genset_setup(s.op_kw, s.psi)
    ctrl = make_controller(kind, setup, w_lo, w_hi, settings=s, N=N)
    if reference == "step":
        p = step_reference(s.fig2_duration_s, before_kw=20.0, after_kw=57.0, at_s=10.0)
    else:
        p = random_power_reference(s.run_duration_s, seed=seed, start_kw=20.0)
    x0, u0 = initial_state(setup, float(p[0]))
    if name is None:
        name = kind if N is None else f"{kind} N={N}"
    res = simulate_closed_loop(
        ctrl, setup.genset, setup.reduced, p, psi=s.psi, x0=x0, u_prev0=u0, seed=seed + 7, name=name
    )
    return {
        "summary": res.summary(),
        "kind": kind,
        "seed": seed,
        "N": N,
        "t": res.t,
        "p_ref": res.p_ref,
        "power_kw": res.power_kw,
        "omega_e_rpm": res.x[: len(res.t), 0] / RPM,
        "lam": res.lam,
        "w": res.w,
        "y_meas": res.y_meas,
        "u": res.u,
        "status": res.status,
        "fallback": res.fallback,
        "w_in_W": res.w_in_W,
        "hard_infeasible": res.hard_infeasible,
        "solve_time_s": res.solve_time_s,
        "stage_cost": res.stage_cost,
        "u_prev0": u0,
    }


def run_nominal(
    kind: str, settings_dict: dict[str, Any], w_lo: Any, w_hi: Any, N: int, name: str
) -> dict[str, Any]:
    """The Fig. 2 step with the controller's own linear model as the plant (no model error,
    no noise): separates what the horizon does from what the model's bias does.

    Returns
    -------
    dict
        ``summary`` (name, steps, steady-state error, fallback steps), ``kind``, ``t``,
        ``p_ref``, ``power_kw`` (the model's affine power prediction).
    """
    from rempc.engine import affine_row
    from rempc.experiments.closed_loop import ClosedLoopResult
    from rempc.experiments.reference import step_reference
    from rempc.tuning import closed_loop_cost

    s = _settings_from_dict(settings_dict)
    setup = genset_setup(s.op_kw, s.psi)
    ctrl = make_controller(kind, setup, w_lo, w_hi, settings=s, N=N)
    m = ctrl.model
    p = step_reference(s.fig2_duration_s, before_kw=20.0, after_kw=57.0, at_s=10.0)
    a_t, c_t = affine_row(setup.reduced, "tau_eng")
    status, xs, _ = ctrl.target_model([float(p[0])])
    x0 = (xs if status == "solved" else np.zeros(m.n)) + m.x_offset
    _, info = closed_loop_cost(ctrl, p, x0=x0)
    z = np.hstack([info["x"][:-1, : m.n_physical], info["u"]])
    power = z[:, 0] * (z @ a_t + c_t) / 1000.0
    dt = float(setup.reduced.dt)
    t = np.arange(len(p)) * dt
    err = ClosedLoopResult.steady_state_error_of(t, p, power, dt)
    return {
        "summary": {
            "name": name,
            "steps": len(p),
            "steady_state_error_kw": err,
            "fallback_steps": int(info["fallbacks"]),
        },
        "kind": f"{kind} (nominal)",
        "t": t,
        "p_ref": p,
        "power_kw": power,
    }


def _settings_from_dict(settings_dict: dict[str, Any]) -> PaperSettings:
    fields_: dict[str, Any] = {
        k: tuple(v) if isinstance(v, list) else v for k, v in settings_dict.items()
    }
    return PaperSettings(**fields_)


#: Samples within this long after a request change are "transient" in Fig. 1.
TRANSIENT_S = 2.0


def _ident_task(
    w_lo: np.ndarray, w_hi: np.ndarray, seed: int, settings_dict: dict
) -> dict[str, np.ndarray]:
    s = dict(settings_dict)
    s["run_duration_s"] = s["ident_duration_s"]
    log = run_one("CT-TEMPC", s, w_lo, w_hi, "random", seed)
    # w_k is the error of the prediction from step k to k + 1 (k = 0 … K − 2)
    p = np.asarray(log["p_ref"])
    k_hold = round(TRANSIENT_S / (log["t"][1] - log["t"][0])) if len(p) > 1 else 1
    changes = request_changes(p)
    since = np.full(len(p), 10**9)
    for c in changes:
        since[c:] = np.minimum(since[c:], np.arange(len(p) - c))
    transient = since[: len(log["w"])] < k_hold
    return {"w": log["w"], "transient": transient}


class _IdentTask:
    """Picklable ``(w_lo, w_hi, seed) -> {"w", "transient"}`` closure over the settings."""

    def __init__(self, settings_dict: dict[str, Any]) -> None:
        self.settings_dict = settings_dict

    def __call__(self, w_lo: np.ndarray, w_hi: np.ndarray, seed: int) -> dict[str, np.ndarray]:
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


def _stats(values: list[float]) -> dict[str, Any]:
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return {"mean": None, "min": None, "max": None, "n": 0}
    return {
        "mean": float(np.mean(v)),
        "min": float(np.min(v)),
        "max": float(np.max(v)),
        "n": len(v),
    }


def _steps_after_changes(log: dict[str, Any], within_s: float = 2.0) -> list[int]:
    """Steps whose hard problem was infeasible within ``within_s`` after a request change."""
    p = np.asarray(log["p_ref"])
    t = np.asarray(log["t"])
    inf = np.asarray(log["hard_infeasible"], bool)
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.1
    k_win = round(within_s / dt)
    out = []
    for c in request_changes(p):
        out += [int(k) for k in range(c, min(c + k_win, len(p))) if inf[k]]
    return out


def _noise_floor(setup: GensetSetup) -> np.ndarray:
    """Standard deviation of the part of ``w`` that measurement noise alone makes:
    ``w = n_{k+1} − A n_k`` for noise ``n`` of :data:`DEFAULT_NOISE_STD` (reduced coordinates)."""
    from rempc.experiments.closed_loop import DEFAULT_NOISE_STD

    A = np.asarray(setup.reduced.A, float)
    S = np.diag(DEFAULT_NOISE_STD**2)
    return np.sqrt(np.diag(S + A @ S @ A.T))


def _d_picture(
    setup: GensetSetup, w_lo: np.ndarray, w_hi: np.ndarray, s: PaperSettings, log: dict[str, Any]
) -> dict[str, Any]:
    """What Fig. 5 draws for a CT-EMPC-D run: at the request change with the most infeasible
    steps after it (or the first change), the slice (ω_e, ω_t) of the states from which the
    new target is reachable in N steps, and the states the run visited around it."""
    from rempc.experiments.feasibility import feasible_slice

    ctrl = make_controller("CT-EMPC-D", setup, w_lo, w_hi, settings=s)
    model = ctrl.model
    p = np.asarray(log["p_ref"])
    changes = [int(c) for c in request_changes(p)]
    if not changes:
        return {}
    inf = np.asarray(log["hard_infeasible"], bool)
    win = 20
    counts = [int(inf[c : c + win].sum()) for c in changes]
    c = changes[int(np.argmax(counts))] if max(counts) > 0 else changes[0]
    y, u = np.asarray(log["y_meas"]), np.asarray(log["u"])
    u_prev = np.vstack([np.asarray(log["u_prev0"])[None], u[:-1]])
    X = np.array(
        [model.to_model_state(model.augment_state(y[k], u_prev[k])) for k in range(len(y))]
    )
    status, xs, _ = ctrl.target_model([float(p[c])])
    out: dict[str, Any] = {
        "change_step": c,
        "change_time_s": float(log["t"][c]),
        "from_kw": float(p[c - 1]),
        "to_kw": float(p[c]),
        "infeasible_after": counts[changes.index(c)],
        "target_status": status,
    }
    if status != "solved":
        return out
    sl = feasible_slice(ctrl, X[c], (0, 1), xs)
    k1 = min(len(X), c + 3 * win)
    off = model.x_offset[:2]
    sc = np.array([1.0 / RPM, 1e-3 / RPM])
    out.update(
        {
            "slice_rpm_krpm": (sl.vertices + off) * sc if not sl.empty else np.zeros((0, 2)),
            "visited_rpm_krpm": (X[max(0, c - win) : k1, :2] + off) * sc,
            "visited_start": max(0, c - win),
            "visited_infeasible": inf[max(0, c - win) : k1],
            "target_rpm_krpm": (xs[:2] + off) * sc,
            "state_at_change_inside": bool(sl.contains(X[c][None, :2])[0]),
        }
    )
    return out


def identify_with_settings(
    task: Any,
    w0_hi: Any,
    s: PaperSettings,
    *,
    executor: Any = None,
    workers: int | None = None,
    scheduler: str | None = None,
    on_run_done: Any = None,
) -> Any:
    """The reproduction's identification of W (docs/method.md §7) for the campaign ``task``
    from ``W⁰ = [−w0_hi, w0_hi]``: the rounds, runs per round and seed of the resolved
    settings ``s`` and the :data:`IDENT_CONFIDENCE` stop, so that every identification of the
    reproduction (the paper's, the offset-free one) follows the same rule."""
    from rempc.experiments.identification import identify_disturbance_set

    w0 = np.asarray(w0_hi, float)
    return identify_disturbance_set(
        task,
        -w0,
        w0,
        runs_per_round=s.ident_runs,
        max_rounds=s.ident_rounds,
        confidence=IDENT_CONFIDENCE,
        seed=s.seed + 100,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        on_run_done=on_run_done,
    )


def reproduce(
    out: str | Path = "reproduce-out",
    *,
    quick: bool = True,
    seed: int = 0,
    workers: int | None = None,
    scheduler: str | None = None,
    executor: Any = None,
    progress: bool = True,
    settings: PaperSettings | None = None,
) -> ReproductionResult:
    """Reproduce the paper's §V and write figures, ``results.json`` and ``REPORT.md``.

    Parameters
    ----------
    out : str or Path
        Output folder (created).
    quick : bool
        Short runs (under a minute on two cores) instead of the full lengths.
    seed : int
        Base seed: the same seed gives the same ``results.json`` (timings aside).
    workers : int, optional
        Processes for the independent runs (default: the number of CPUs, at most 4).
    scheduler : str, optional
        A ``dask.distributed`` scheduler address; runs go to that cluster.
    executor : concurrent.futures.Executor, optional
        Run on this executor instead.
    progress : bool
        A progress bar that advances by closed-loop run and by stage.
    settings : PaperSettings, optional
        Full control over the run (``quick`` and ``seed`` are then taken from it).

    Returns
    -------
    ReproductionResult
    """
    import os

    from rempc.experiments import figures, report
    from rempc.experiments.identification import run_campaign

    s = (settings or PaperSettings(quick=quick, seed=seed)).resolved()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if workers is None:
        workers = max(1, min(4, os.cpu_count() or 1))
    sd = asdict(s)
    seeds = comparison_seeds(s)
    first = seeds[0]
    # ---- the runs after the identification: every comparison kind on every seed (the
    # first seed's runs are Figures 3 and 4), CT-TEMPC-H on the first, Fig. 2's horizons
    # the plant-tuned baseline runs only where its tuning is recorded (never on made-up weights)
    plant_tuned = _PLANT_TUNING_FILE.exists()
    kinds = [
        "CT-TEMPC",
        "CT-TMPC",
        *(["CT-TMPC-plant"] if plant_tuned else []),
        "TEMPC",
        "CT-EMPC-D",
    ]

    def label(kind: str, sd_: int) -> str:
        return kind if sd_ == first else f"{kind} seed={sd_}"

    t0 = time.perf_counter()
    bar: Any = None
    n_ident = s.ident_rounds * s.ident_runs
    n_runs = len(kinds) * len(seeds) + 1 + 2 * len(s.fig2_horizons)
    n_runs += n_ident + len(seeds)  # the offset-free comparison (at most)
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_ident + n_runs + 2, desc="rempc reproduce", unit="step")

    def tick(label_: str | None = None) -> None:
        if bar is not None:
            if label_ is not None:
                bar.set_postfix_str(label_)
            bar.update(1)

    # ---- §V.A: disturbance-set identification (Fig. 1)
    if bar is not None:
        bar.set_postfix_str("identifying W")
    ident = identify_with_settings(
        _IdentTask(sd),
        np.asarray(s.w0_hi, float),
        s,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        on_run_done=tick,
    )
    w_lo, w_hi = ident.w_lo, ident.w_hi
    if bar is not None:  # rounds the identification did not need
        bar.total -= n_ident - len(ident.rounds) * s.ident_runs
        bar.set_postfix_str("closed-loop runs")
        bar.refresh()

    tasks: list[tuple] = [
        (k, sd, w_lo, w_hi, "random", sd_, None, label(k, sd_)) for sd_ in seeds for k in kinds
    ]
    tasks.append(("CT-TEMPC-H", sd, w_lo, w_hi, "random", first, None, "CT-TEMPC-H"))
    tasks += [
        ("CT-EMPC", sd, w_lo, w_hi, "step", first, n, f"CT-EMPC N={n}") for n in s.fig2_horizons
    ]
    logs = run_campaign(
        run_one, tasks, executor=executor, workers=workers, scheduler=scheduler, on_done=tick
    )
    runs: dict[str, dict[str, Any]] = {log["summary"]["name"]: log for log in logs}
    nominal = run_campaign(
        run_nominal,
        [("CT-EMPC", sd, w_lo, w_hi, n, f"CT-EMPC N={n} nominal") for n in s.fig2_horizons],
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        on_done=tick,
    )
    setup = genset_setup(s.op_kw, s.psi)
    results = _results(s, seeds, runs, ident, setup)
    # beyond the paper: CT-TEMPC with the offset-free observer (docs/method.md §9)
    from rempc.experiments import offset_free

    results["offset_free"], of_logs = offset_free.compare_offset_free(
        s,
        runs,
        (w_lo, w_hi),
        seeds,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        on_done=tick,
    )
    results["solve_time_ms"].update(results["offset_free"].pop("solve_time_ms"))
    offset_free.figure(out / "fig6.png", results["offset_free"], of_logs, runs, ident.samples)
    results["ct_empc_nominal_steady_error_kw"] = {
        str(n): lg["summary"]["steady_state_error_kw"]
        for n, lg in zip(s.fig2_horizons, nominal, strict=True)
    }
    d_pic = _d_picture(setup, w_lo, w_hi, s, runs["CT-EMPC-D"])
    results["ct_empc_d_reachability"] = {
        k: v for k, v in d_pic.items() if not isinstance(v, np.ndarray)
    }
    if bar is not None:
        bar.set_postfix_str("figures")
    figures.fig1(out / "fig1.png", ident, noise_std=_noise_floor(setup))
    figures.fig2(
        out / "fig2.png",
        [runs[f"CT-EMPC N={n}"] for n in s.fig2_horizons],
        s.fig2_horizons,
        results["ct_empc_steady_error_kw"],
        results["ct_empc_fallback_fraction"],
        nominal_errors=results["ct_empc_nominal_steady_error_kw"],
    )
    figures.fig3(
        out / "fig3.png",
        [runs[k] for k in ("CT-TEMPC-H", "CT-TEMPC", "TEMPC")],
        failure_time=results["tempc_failure_time_s"],
        violation_time=results["tempc_first_violation_time_s"],
    )
    figures.fig4(
        out / "fig4.png", [runs[k] for k in ("CT-TMPC", "CT-TMPC-plant", "CT-TEMPC") if k in runs]
    )
    figures.fig5(out / "fig5.png", d_pic)
    tick("report")
    results["elapsed_s"] = time.perf_counter() - t0
    results = _jsonable(results)
    (out / "results.json").write_text(json.dumps(results, indent=2, sort_keys=True))
    (out / "REPORT.md").write_text(report.render(results))
    tick("done")
    if bar is not None:
        bar.close()
    return ReproductionResult(results=results, runs=runs, identification=ident)


def _results(
    s: PaperSettings,
    seeds: list[int],
    runs: dict[str, dict[str, Any]],
    ident: Any,
    setup: GensetSetup,
) -> dict[str, Any]:
    """``results.json`` (before JSON conversion) from the run logs."""
    first = seeds[0]
    w_lo, w_hi = ident.w_lo, ident.w_hi

    def run(kind: str, sd_: int) -> dict[str, Any]:
        return runs[kind if sd_ == first else f"{kind} seed={sd_}"]

    summ = {k: v["summary"] for k, v in runs.items()}
    cost = {k: v["cumulative_cost"] for k, v in summ.items()}
    ratio = {
        str(sd_): run("CT-TEMPC", sd_)["summary"]["cumulative_cost"]
        / run("CT-TMPC", sd_)["summary"]["cumulative_cost"]
        for sd_ in seeds
    }
    ratio_p = {
        str(sd_): run("CT-TEMPC", sd_)["summary"]["cumulative_cost"]
        / run("CT-TMPC-plant", sd_)["summary"]["cumulative_cost"]
        for sd_ in seeds
        if "CT-TMPC-plant" in runs
    }
    empc = {str(n): runs[f"CT-EMPC N={n}"] for n in s.fig2_horizons}
    empc_err = {n: lg["summary"]["steady_state_error_kw"] for n, lg in empc.items()}
    empc_fb = {
        n: lg["summary"]["fallback_steps"] / max(1, lg["summary"]["steps"])
        for n, lg in empc.items()
    }
    d_log = runs["CT-EMPC-D"]
    # infeasibility is the hard problem's verdict, not any unsolved step: a step whose SQP
    # stopped at its iteration limit with a certified plan is not infeasible
    d_infeasible = [int(k) for k in np.flatnonzero(d_log["hard_infeasible"])]
    tempc = {
        str(sd_): {
            "first_violation_time_s": run("TEMPC", sd_)["summary"]["violations"]["first_time_s"],
            "failure_time_s": run("TEMPC", sd_)["summary"]["failure_time_s"],
        }
        for sd_ in seeds
    }
    d_by_seed = {
        str(sd_): {
            "hard_infeasible_steps": run("CT-EMPC-D", sd_)["summary"]["hard_infeasible_steps"],
            "after_request_changes": len(_steps_after_changes(run("CT-EMPC-D", sd_))),
            "steps": run("CT-EMPC-D", sd_)["summary"]["steps"],
        }
        for sd_ in seeds
    }
    kinds = sorted({v["kind"] for v in runs.values()})
    by_ctrl = {}
    for kind in kinds:
        logs = [v for v in runs.values() if v["kind"] == kind]
        by_ctrl[kind] = {
            "runs": len(logs),
            "steps": int(sum(v["summary"]["steps"] for v in logs)),
            "w_outside_steps": int(sum(v["summary"]["w_outside_steps"] for v in logs)),
            "hard_infeasible_steps": int(sum(v["summary"]["hard_infeasible_steps"] for v in logs)),
            "soft_steps": int(sum(v["summary"]["soft_steps"] for v in logs)),
            "violation_steps": int(sum(v["summary"]["violations"]["count"] for v in logs)),
        }
    w = np.asarray(ident.samples)
    sc = np.array([RPM, RPM, 1.0])
    tr = ident.transient
    w_stats: dict[str, Any] = {
        "median_rpm_rpm_pct": np.median(w, axis=0) / sc,
        "p0.1_rpm_rpm_pct": np.percentile(w, 0.1, axis=0) / sc,
        "p99.9_rpm_rpm_pct": np.percentile(w, 99.9, axis=0) / sc,
    }
    if tr is not None and tr.any() and (~tr).any():
        w_stats["steady_median_rpm_rpm_pct"] = np.median(w[~tr], axis=0) / sc
        w_stats["transient_median_rpm_rpm_pct"] = np.median(w[tr], axis=0) / sc
        w_stats["transient_fraction"] = float(np.mean(tr))
    w_stats["noise_std_rpm_rpm_pct"] = _noise_floor(setup) / sc
    return {
        "cost_ratio_ct_tempc_vs_ct_tmpc": ratio[str(first)],
        "cost_ratio_by_seed": ratio,
        "cost_ratio_summary": _stats(list(ratio.values())),
        "cost_ratio_vs_plant_tuned_tmpc": {
            "by_seed": ratio_p,
            **_stats(list(ratio_p.values())),
            "recorded": bool(ratio_p),
        },
        "comparison_seeds": seeds,
        "tempc_failure_time_s": summ["TEMPC"]["failure_time_s"],
        "tempc_first_violation_time_s": summ["TEMPC"]["violations"]["first_time_s"],
        "tempc_by_seed": tempc,
        "ct_empc_steady_error_kw": empc_err,
        "ct_empc_fallback_fraction": empc_fb,
        "ct_empc_d_infeasible_n10": bool(d_infeasible),
        "ct_empc_d_infeasible_steps": len(d_infeasible),
        "ct_empc_d_infeasible_after_changes": len(_steps_after_changes(d_log)),
        "ct_empc_d_first_infeasible_time_s": (
            float(d_log["t"][d_infeasible[0]]) if d_infeasible else None
        ),
        "ct_empc_d_by_seed": d_by_seed,
        "w_bounds": {
            "lo": w_lo,
            "hi": w_hi,
            "units": ["rad/s", "rad/s", "%"],
            "lo_rpm_rpm_pct": w_lo / sc,
            "hi_rpm_rpm_pct": w_hi / sc,
            "paper_rpm_rpm_pct": PAPER_W_RPM_RPM_PCT,
        },
        "w_samples": w_stats,
        "w_coverage": {
            "miss_fraction": ident.coverage_miss,
            "rounds": [
                {
                    "index": r.index,
                    "miss_with_own_W": r.coverage_miss,
                    "miss_with_next_W": r.coverage_miss_next,
                    "samples": r.n_samples,
                    "max_rel_change": r.max_rel_change,
                    "within_confidence_intervals": r.within_ci,
                }
                for r in ident.rounds
            ],
            "converged": ident.converged,
            "converged_by": ident.converged_by,
            "confidence": IDENT_CONFIDENCE,
        },
        "violations": {k: v["violations"] for k, v in summ.items()},
        "cumulative_cost": cost,
        "steady_state_error_kw": {k: v["steady_state_error_kw"] for k, v in summ.items()},
        "solve_time_ms": {k: v["solve_time_ms"] for k, v in summ.items()},
        "fallback_steps": {k: v["fallback_steps"] for k, v in summ.items()},
        "hard_infeasible_steps": {k: v["hard_infeasible_steps"] for k, v in summ.items()},
        "w_outside_steps": {k: v["w_outside_steps"] for k, v in summ.items()},
        "infeasible_at_start": {k: v["infeasible_at_start"] for k, v in summ.items()},
        "by_controller": by_ctrl,
        "seed": s.seed,
        "quick": s.quick,
        "settings": asdict(s),
        "elapsed_s": None,
    }
