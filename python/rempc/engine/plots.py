"""Plots of the genset: steady-state maps and a full-vs-reduced step response (PNG files).

matplotlib (a dependency of rempc) is imported inside the functions (Agg backend), so that
importing :mod:`rempc.engine` does not pay for it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rempc.errors import InvalidArgumentError

from ._genset import Genset
from ._params import KRPM, RPM
from ._reduce import ReducedModel, reduce

__all__ = ["steady_state_maps", "step_response", "step_response_data"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def steady_state_maps(
    genset: Genset,
    path: str | Path,
    *,
    powers_kw: Any = None,
    speeds_rpm: Any = None,
) -> dict[str, np.ndarray]:
    """Save BSFC, lambda and turbo-speed maps over engine speed and power as one PNG.

    Each grid point is the equilibrium at that speed and power with the VGT chosen
    fuel-optimally (``Genset.steady_state(P, speed_rpm=N)``); points with no admissible
    equilibrium are left blank. The fuel-optimal operating line (speed free) is drawn on top.

    Parameters
    ----------
    genset : Genset
    path : str or Path
        Output PNG file.
    powers_kw, speeds_rpm : array_like, optional
        Grid axes (defaults: 20-57 kW in 9 steps, 1500-2500 rpm in 9 steps).

    Returns
    -------
    dict
        ``powers_kw``, ``speeds_rpm``, ``bsfc`` (g/kWh), ``lam``, ``turbo_krpm``,
        ``optimal_speed_rpm`` (per power).
    """
    from rempc.errors import RempcError

    P = np.linspace(20.0, 57.0, 9) if powers_kw is None else np.asarray(powers_kw, float)
    N = np.linspace(1500.0, 2500.0, 9) if speeds_rpm is None else np.asarray(speeds_rpm, float)
    if P.ndim != 1 or N.ndim != 1 or P.size < 2 or N.size < 2:
        raise InvalidArgumentError("powers_kw and speeds_rpm must be 1-D with at least 2 entries")
    bsfc = np.full((P.size, N.size), np.nan)
    lam = np.full_like(bsfc, np.nan)
    nt = np.full_like(bsfc, np.nan)
    for i, p in enumerate(P):
        for j, n in enumerate(N):
            try:
                ss = genset.steady_state(float(p), speed_rpm=float(n))
            except RempcError:
                continue
            bsfc[i, j], lam[i, j], nt[i, j] = ss.bsfc, ss.lam, ss.turbo_krpm
    opt = np.array([genset.steady_state(float(p)).speed_rpm for p in P])
    plt = _pyplot()
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.5), constrained_layout=True)
    for ax, data, title in zip(
        axs,
        (bsfc, lam, nt),
        ("BSFC (g/kWh)", "air-fuel ratio lambda", "turbo speed (krpm)"),
        strict=True,
    ):
        cs = ax.contourf(N, P, data, levels=14, cmap="viridis")
        fig.colorbar(cs, ax=ax)
        ax.plot(opt, P, "w.-", lw=2, label="fuel-optimal speed")
        ax.set_xlabel("engine speed (rpm)")
        ax.set_ylabel("power (kW)")
        ax.set_title(title)
    axs[0].legend(loc="lower right")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return {
        "powers_kw": P,
        "speeds_rpm": N,
        "bsfc": bsfc,
        "lam": lam,
        "turbo_krpm": nt,
        "optimal_speed_rpm": opt,
    }


def step_response_data(
    genset: Genset,
    reduced: ReducedModel | None = None,
    *,
    du: Any = (0.02, 0.0, 0.0),
    t_end: float = 5.0,
) -> dict[str, np.ndarray]:
    """Full, reduced nonlinear and reduced linear responses to an input step at the operating point.

    Parameters
    ----------
    genset : Genset
    reduced : ReducedModel, optional
        Defaults to ``reduce(genset)``.
    du : array_like, shape (3,)
        Input step ``[dt_delta (ms), dtau_load (Nm), du_vgt (%)]``.
    t_end : float
        Duration, s.

    Returns
    -------
    dict
        ``t`` (K+1,), ``full`` (K+1, 3), ``reduced`` (K+1, 3), ``linear`` (K+1, 3) in
        reduced coordinates.
    """
    rm = reduce(genset) if reduced is None else reduced
    step = np.asarray(du, dtype=float)
    if step.shape != (3,):
        raise InvalidArgumentError(f"du must have shape (3,), got {step.shape}")
    K = round(t_end / rm.dt)
    u = rm.u_op + step
    xf = rm.x_full_op.copy()
    xr = rm.x_op.copy()
    dx = np.zeros(3)
    full, red, lin = [rm.project(xf)], [xr], [rm.x_op.copy()]
    for _ in range(K):
        xf = genset.step(xf, u, rm.dt)
        xr = rm.step(xr, u)
        dx = rm.A @ dx + rm.B @ step
        full.append(rm.project(xf))
        red.append(xr)
        lin.append(rm.x_op + dx)
    return {
        "t": rm.dt * np.arange(K + 1),
        "full": np.array(full),
        "reduced": np.array(red),
        "linear": np.array(lin),
    }


def step_response(
    genset: Genset,
    path: str | Path,
    reduced: ReducedModel | None = None,
    *,
    du: Any = (0.02, 0.0, 0.0),
    t_end: float = 5.0,
) -> dict[str, np.ndarray]:
    """Save the step-response comparison of full and reduced models as a PNG.

    Parameters and return value as :func:`step_response_data`; ``path`` is the PNG file.
    """
    d = step_response_data(genset, reduced, du=du, t_end=t_end)
    plt = _pyplot()
    fig, axs = plt.subplots(1, 3, figsize=(15, 4), constrained_layout=True)
    scale = (1 / RPM, 1 / KRPM, 1.0)
    labels = ("engine speed (rpm)", "turbo speed (krpm)", "VGT position (%)")
    for k, ax in enumerate(axs):
        ax.plot(d["t"], d["full"][:, k] * scale[k], "k-", label="full (5 states)")
        ax.plot(d["t"], d["reduced"][:, k] * scale[k], "C1--", label="reduced nonlinear")
        ax.plot(d["t"], d["linear"][:, k] * scale[k], "C0:", label="reduced linear (ZOH)")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(labels[k])
    axs[0].legend()
    du_list = [float(v) for v in np.asarray(du, float)]
    fig.suptitle(f"input step du = {du_list} (ms, Nm, %) at the operating point")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return d
