"""The paper's Figures 1–4 and our Fig. 5, drawn with matplotlib (Agg) from the run logs of
:mod:`.paper`.

Each ``figN(path, …)`` saves a PNG; ``figN(None, …)`` returns the open matplotlib figure
instead (the tests inspect its axes, labels and lines). Every axis carries its unit, every
constraint line its name, every trace stays visible (CT-TEMPC-H is drawn wider and dashed under
CT-TEMPC), a controller's trace is greyed after it has failed, and error axes span at least
±2 kW so that measurement noise is not magnified.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rempc.engine import RPM

__all__ = ["fig1", "fig2", "fig3", "fig4", "fig5"]

#: Line styles per controller, so that no trace hides another.
_STYLE: dict[str, dict[str, Any]] = {
    "CT-TEMPC": {"color": "C0", "lw": 1.3, "zorder": 4},
    "CT-TEMPC-H": {"color": "C1", "lw": 2.6, "ls": "--", "zorder": 3},
    "TEMPC": {"color": "C3", "lw": 1.2, "zorder": 2},
    "CT-TMPC": {"color": "C2", "lw": 1.3, "zorder": 3},
    "CT-TMPC-plant": {"color": "C4", "lw": 1.6, "ls": "-.", "zorder": 2},
}
#: Smallest half-range of a power-error axis, kW.
_MIN_ERR_KW = 2.0


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: str | Path | None, rect: Any = None) -> Any:
    """Save and close the figure; with ``path=None`` return it open (for inspection)."""
    fig.tight_layout(**({} if rect is None else {"rect": rect}))
    if path is None:
        return fig
    fig.savefig(path, dpi=120)
    _plt().close(fig)
    return None


def fig1(path: str | Path | None, ident: Any, noise_std: Any = None) -> Any:
    """Prediction-error histograms of each reduced state with the identified bounds.

    Samples taken within 2 s of a request change (transient) are stacked on the steady ones;
    the band that measurement noise alone would fill (its 0.1/99.9 percentiles, ±3.29σ of
    ``w = n_{k+1} − A n_k``) is shaded.

    Parameters
    ----------
    path : str or Path
        PNG file.
    ident : rempc.experiments.identification.IdentificationResult
    noise_std : array_like, shape (3,), optional
        Standard deviation of the noise-only part of ``w`` (rad/s, rad/s, %).
    """
    plt = _plt()
    from matplotlib.ticker import MaxNLocator

    w = np.asarray(ident.samples)
    tr = ident.transient if ident.transient is not None else np.zeros(len(w), bool)
    scale = np.array([1.0 / RPM, 1e-3 / RPM, 1.0])
    titles = ("Engine speed", "Turbo speed", "VGT position")
    units = ("rpm per step", "10³ rpm per step", "% per step")
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for j, ax in enumerate(axes):
        v = w[:, j] * scale[j]
        bins = np.linspace(
            min(v.min(), ident.w_lo[j] * scale[j]), max(v.max(), ident.w_hi[j] * scale[j]), 61
        )
        ax.hist(
            [v[~tr], v[tr]],
            bins=bins,
            stacked=True,
            color=["0.45", "C1"],
            label=["steady", "transient (≤ 2 s after a change)"],
        )
        if noise_std is not None:
            nb = 3.29 * float(np.asarray(noise_std)[j]) * scale[j]
            ax.axvspan(-nb, nb, color="C0", alpha=0.12, label="noise alone (0.1–99.9 %)")
        for b, lab in ((ident.w_lo[j], "W bounds"), (ident.w_hi[j], None)):
            ax.axvline(b * scale[j], color="C3", lw=1.5, label=lab)
        ax.set_title(titles[j])
        ax.set_xlabel(f"one-step prediction error ({units[j]})")
        ax.xaxis.set_major_locator(MaxNLocator(5))
    axes[0].set_ylabel("samples")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(
        f"Fig. 1 — prediction errors of the reduced linear model, 0.1/99.9 percentile "
        f"box W ({len(w)} samples, {100 * ident.coverage_miss:.2f} % outside W)"
    )
    return _save(fig, path, rect=(0.0, 0.07, 1.0, 1.0))


def fig2(
    path: str | Path | None,
    logs: Sequence[dict[str, Any]],
    horizons: Sequence[int],
    errors: dict[str, float],
    fallback_fraction: dict[str, float] | None = None,
    nominal_errors: dict[str, float] | None = None,
) -> Any:
    """CT-EMPC after a 20 → 57 kW step for each horizon, and the final tracking error.

    Horizons whose run spent more than 20 % of its steps on a fallback (soft problem or
    candidate) are drawn hollow in the right panel and named in its legend: their error is not
    the hard problem's. ``nominal_errors`` (the same step with the linear model as the plant)
    are drawn beside the plant's, to separate the horizon's effect from the model's bias.
    """
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 3.8), gridspec_kw={"width_ratios": [2, 1]})
    cmap = plt.get_cmap("viridis")
    for i, (log, n) in enumerate(zip(logs, horizons, strict=True)):
        ax.plot(
            log["t"], log["power_kw"], color=cmap(i / max(1, len(horizons) - 1)), label=f"N = {n}"
        )
    ax.plot(logs[0]["t"], logs[0]["p_ref"], "k--", label="request")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("brake power (kW)")
    ax.legend(fontsize=7, ncol=2)
    fb = fallback_fraction or {}
    hs = list(horizons)
    e = [errors[str(n)] for n in hs]
    hard = [fb.get(str(n), 0.0) <= 0.2 for n in hs]
    ax2.plot(hs, e, "-", color="C0")
    ax2.plot(
        [h for h, ok in zip(hs, hard, strict=True) if ok],
        [v for v, ok in zip(e, hard, strict=True) if ok],
        "o",
        color="C0",
        label="hard problem",
    )
    if not all(hard):
        ax2.plot(
            [h for h, ok in zip(hs, hard, strict=True) if not ok],
            [v for v, ok in zip(e, hard, strict=True) if not ok],
            "o",
            mfc="none",
            color="C3",
            label="> 20 % fallback steps",
        )
    if nominal_errors:
        ax2.plot(
            hs,
            [nominal_errors[str(n)] for n in hs],
            "s--",
            color="0.5",
            ms=4,
            label="linear model as the plant",
        )
    ax2.set_ylim(0.0, max(_MIN_ERR_KW, 1.15 * max(e)))
    ax2.set_xlabel("horizon N (steps of 0.1 s)")
    ax2.set_ylabel("final tracking error (kW)")
    ax2.legend(fontsize=7)
    fig.suptitle("Fig. 2 — CT-EMPC after a 20 → 57 kW step in the power request")
    return _save(fig, path)


def _failed_from(log: dict[str, Any], t_fail: float | None) -> int:
    if t_fail is None:
        return len(log["t"])
    return min(len(log["t"]), int(np.searchsorted(log["t"], t_fail)))


def _comparison(
    path: str | Path | None,
    logs: Sequence[dict[str, Any]],
    title: str,
    failure_time: float | None = None,
    failed: str | None = None,
    violation_time: float | None = None,
) -> Any:
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    axes[0].plot(logs[0]["t"], logs[0]["p_ref"], "k:", lw=1.0, label="request", zorder=5)
    err_max = _MIN_ERR_KW
    for log in logs:
        name = log["summary"]["name"]
        st = dict(_STYLE.get(name, {}))
        t = np.asarray(log["t"])
        signals = (
            log["power_kw"],
            np.asarray(log["power_kw"]) - np.asarray(log["p_ref"]),
            log["omega_e_rpm"],
        )
        k = _failed_from(log, failure_time) if name == failed else len(t)
        for ax, sig in zip(axes, signals, strict=True):
            sig = np.asarray(sig)
            ax.plot(t[: k + 1], sig[: k + 1], label=name if ax is axes[0] else None, **st)
            if k < len(t):
                ax.plot(
                    t[k:],
                    sig[k:],
                    color="0.75",
                    lw=0.8,
                    zorder=1,
                    label=f"{name} after it failed (soft problem)" if ax is axes[0] else None,
                )
        err_max = max(err_max, float(np.max(np.abs(signals[1][: k + 1]))))
    lim = 1500.0, 2500.0
    axes[2].axhline(lim[0], color="k", lw=0.8, ls="--")
    t_end = max(float(np.asarray(lg["t"])[-1]) for lg in logs)
    axes[2].text(t_end, lim[0], "ω_e ≥ 1500 rpm ", va="bottom", ha="right", fontsize=7)
    lo = min(float(np.min(lg["omega_e_rpm"])) for lg in logs)
    hi = max(float(np.max(lg["omega_e_rpm"])) for lg in logs)
    axes[2].set_ylim(min(lo, lim[0]) - 20.0, max(hi, lim[0] + 100.0) + 20.0)
    axes[1].set_ylim(-1.1 * err_max, 1.1 * err_max)
    axes[1].axhline(0.0, color="k", lw=0.6)
    if failed is not None:
        log = next(lg for lg in logs if lg["summary"]["name"] == failed)
        for t_ev, mark, lab in (
            (violation_time, "v", "first violation"),
            (failure_time, "X", "loses feasibility"),
        ):
            if t_ev is None:
                continue
            k = min(_failed_from(log, t_ev), len(log["t"]) - 1)
            axes[2].plot(
                [log["t"][k]],
                [log["omega_e_rpm"][k]],
                mark,
                color="C3",
                ms=10,
                label=f"{failed} {lab} ({t_ev:.1f} s)",
                zorder=6,
            )
        axes[2].legend(fontsize=7, loc="upper right")
    axes[0].set_ylabel("brake power (kW)")
    axes[1].set_ylabel("power error (kW)")
    axes[2].set_ylabel("engine speed (rpm)")
    axes[2].set_xlabel("time (s)")
    axes[0].legend(ncol=3, fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def fig3(
    path: str | Path | None,
    logs: Sequence[dict[str, Any]],
    failure_time: float | None,
    violation_time: float | None = None,
) -> Any:
    """CT-TEMPC-H, CT-TEMPC and TEMPC on the random reference; TEMPC's first violation and
    loss of feasibility marked, its trace greyed after it fails."""
    return _comparison(
        path,
        logs,
        "Fig. 3 — economic MPC formulations on a random power request",
        failure_time=failure_time,
        failed="TEMPC",
        violation_time=violation_time,
    )


def fig4(path: str | Path | None, logs: Sequence[dict[str, Any]]) -> Any:
    """The tracking baselines (CT-TMPC tuned on the model and on the plant) against CT-TEMPC."""
    return _comparison(path, logs, "Fig. 4 — tracking (CT-TMPC) and economic (CT-TEMPC) MPC")


def fig5(path: str | Path | None, picture: dict[str, Any]) -> Any:
    """Why CT-EMPC-D is infeasible after a request change: the slice (engine speed, turbo
    speed) of the states from which its terminal target is reachable in N steps, and the
    states the run visited around the change.

    Parameters
    ----------
    path : str or Path
    picture : dict
        What :func:`rempc.experiments.paper._d_picture` computed.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 5))
    if "slice_rpm_krpm" not in picture:
        ax.text(
            0.5,
            0.5,
            "no request change with an admissible target in this run",
            ha="center",
            transform=ax.transAxes,
        )
        return _save(fig, path)
        return
    P = np.asarray(picture["slice_rpm_krpm"])
    if len(P) >= 3:
        ax.fill(
            P[:, 0], P[:, 1], color="C0", alpha=0.2, label="x_N = x*_s reachable in N steps (slice)"
        )
        ax.plot(np.r_[P[:, 0], P[:1, 0]], np.r_[P[:, 1], P[:1, 1]], color="C0", lw=1)
    else:
        ax.text(
            0.02,
            0.95,
            "the slice through the state at the change is empty",
            transform=ax.transAxes,
            fontsize=8,
        )
    V = np.asarray(picture["visited_rpm_krpm"])
    bad = np.asarray(picture["visited_infeasible"], bool)
    ax.plot(V[:, 0], V[:, 1], "-", color="0.5", lw=0.8)
    ax.plot(V[~bad, 0], V[~bad, 1], "o", color="0.3", ms=3, label="visited, feasible")
    if bad.any():
        ax.plot(V[bad, 0], V[bad, 1], "x", color="C3", ms=6, label="visited, infeasible")
    c = picture["change_step"] - picture["visited_start"]
    ax.plot([V[c, 0]], [V[c, 1]], "s", mfc="none", color="k", ms=9, label="at the change")
    T = np.asarray(picture["target_rpm_krpm"])
    ax.plot([T[0]], [T[1]], "*", color="C2", ms=14, label="new target x*_s")
    ax.set_xlabel("engine speed (rpm)")
    ax.set_ylabel("turbo speed (10³ rpm)")
    ax.legend(fontsize=7)
    ax.set_title(
        f"Fig. 5 — CT-EMPC-D, N = 10: request {picture['from_kw']:.1f} → "
        f"{picture['to_kw']:.1f} kW at {picture['change_time_s']:.1f} s "
        f"({picture['infeasible_after']} infeasible steps in the 2 s after)",
        fontsize=9,
    )
    return _save(fig, path)
