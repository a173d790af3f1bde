"""The paper's Figures 1–4, drawn with matplotlib (Agg) from the run logs of :mod:`.paper`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rempc.engine import RPM

__all__ = ["fig1", "fig2", "fig3", "fig4"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def fig1(path: str | Path, ident: Any) -> None:
    """Prediction-error histograms of each reduced state with the identified bounds.

    Parameters
    ----------
    path : str or Path
        PNG file.
    ident : rempc.experiments.identification.IdentificationResult
    """
    plt = _plt()
    w = np.asarray(ident.samples)
    scale = np.array([1.0 / RPM, 1e-3 / RPM, 1.0])
    titles = ("Engine speed (rpm)", "Turbine speed (rpm × 10³)", "VGT position (%)")
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
    for j, ax in enumerate(axes):
        ax.hist(w[:, j] * scale[j], bins=60, color="0.55")
        for b in (ident.w_lo[j], ident.w_hi[j]):
            ax.axvline(b * scale[j], color="C3", lw=1.5)
        ax.set_title(titles[j])
        ax.set_xlabel("one-step prediction error")
    axes[0].set_ylabel("count")
    fig.suptitle(f"Fig. 1 — prediction errors, 0.1/99.9 percentile bounds "
                 f"({len(w)} samples, {100 * ident.coverage_miss:.2f} % outside W)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig2(path: str | Path, logs: Sequence[dict[str, Any]], horizons: Sequence[int],
         errors: dict[str, float]) -> None:
    """CT-EMPC after a 20 → 57 kW step for each horizon, and the final tracking error."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 3.6), gridspec_kw={"width_ratios": [2, 1]})
    for log, n in zip(logs, horizons, strict=True):
        ax.plot(log["t"], log["power_kw"], label=f"N={n}")
    ax.plot(logs[0]["t"], logs[0]["p_ref"], "k--", label="Ref")
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("Power output (kW)")
    ax.legend()
    ax2.plot(list(horizons), [errors[str(n)] for n in horizons], "o-")
    ax2.set_xlabel("N")
    ax2.set_ylabel("Final tracking error (kW)")
    fig.suptitle("Fig. 2 — CT-EMPC after a step in power request")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _comparison(path: str | Path, logs: Sequence[dict[str, Any]], title: str,
                failure_time: float | None = None, failed: str | None = None) -> None:
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    axes[0].plot(logs[0]["t"], logs[0]["p_ref"], "k--", label="Ref")
    for log in logs:
        name = log["summary"]["name"]
        axes[0].plot(log["t"], log["power_kw"], label=name)
        axes[1].plot(log["t"], log["power_kw"] - log["p_ref"], label=name)
        axes[2].plot(log["t"], log["omega_e_rpm"] / 1e3, label=name)
    for lim in (1.5, 2.5):
        axes[2].axhline(lim, color="0.6", lw=0.8, ls=":")
    if failure_time is not None and failed is not None:
        log = next(lg for lg in logs if lg["summary"]["name"] == failed)
        k = int(np.searchsorted(log["t"], failure_time))
        k = min(k, len(log["t"]) - 1)
        axes[2].plot([log["t"][k]], [log["omega_e_rpm"][k] / 1e3], "rx", ms=12, mew=2,
                     label=f"{failed} fails")
    axes[0].set_ylabel("Power output (kW)")
    axes[1].set_ylabel("Power error (kW)")
    axes[2].set_ylabel("Engine speed (rpm × 10³)")
    axes[2].set_xlabel("Time (s)")
    axes[0].legend(ncol=4, fontsize=8)
    axes[2].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig3(path: str | Path, logs: Sequence[dict[str, Any]], failure_time: float | None) -> None:
    """CT-TEMPC-H, CT-TEMPC and TEMPC on the random reference; TEMPC's failure marked."""
    _comparison(path, logs, "Fig. 3 — comparison of economic MPC formulations",
                failure_time=failure_time, failed="TEMPC")


def fig4(path: str | Path, logs: Sequence[dict[str, Any]]) -> None:
    """CT-TMPC against CT-TEMPC on the random reference."""
    _comparison(path, logs, "Fig. 4 — tracking (CT-TMPC) and economic (CT-TEMPC) MPC")
