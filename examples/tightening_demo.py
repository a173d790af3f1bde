"""Tighten the genset's output constraints for three nilpotent feedbacks and print the sets.

The controller's model is the reduced diesel-genset model (docs/genset.md §5): states
x = [ω_e (rad/s), ω_t (rad/s), x_vgt (%)], inputs u = [t_δ (ms), τ_load (Nm), u_vgt (%)],
discretised at 0.1 s around a mid-power operating point (the A_d, B_d quoted in
docs/genset.md §5). The constrained outputs y = C x + D u are the two speeds and the three
inputs, with the bounds of docs/genset.md §1. The disturbance set W is a box of the size of
the paper's Fig. 1: ±2 rpm engine speed, ±3000 rpm turbo speed, ±0.1 % VGT position.

For a deadbeat gain and the LP-optimal nilpotent sequences of 2 and 3 steps, the demo prints
how much each constraint is tightened, the steady-state set Y^s and whether it is non-empty,
and writes the same table to ``--out``/tightening.txt.

Run: ``python examples/tightening_demo.py [--out tightening-demo-out] [--quick]``
(formerly ``python -m rempc.demo``).

Examples
--------
>>> T = tightened_engine_constraints("optimal", N_np=2)
>>> T.offsets.shape
(17, 10)
"""

from __future__ import annotations

import argparse
import contextlib
import io
from pathlib import Path

import numpy as np

import rempc

RPM = 2.0 * np.pi / 60.0  # rad/s per rpm

#: Discrete-time pair of the reduced engine model at a mid-power point (docs/genset.md §5).
A_D = np.array([[0.949, 3.5e-4, -0.054], [15.9, 0.789, 19.6], [0.0, 0.0, 0.368]])
B_D = np.array([[94.0, -0.162, -0.033], [2797.0, -1.39, 12.2], [0.0, 0.0, 0.632]])

#: Output map: y = [ω_e, ω_t, t_δ, τ_load, u_vgt].
C_Y = np.vstack([np.eye(2, 3), np.zeros((3, 3))])
D_Y = np.vstack([np.zeros((2, 3)), np.eye(3)])
OUTPUTS = ["engine speed [rpm]", "turbo speed [krpm]", "injection t_δ [ms]",
           "load torque [Nm]", "VGT demand [%]"]
#: Conversion from the output's SI/model unit to the unit printed.
TO_DISPLAY = np.array([1 / RPM, 1e-3 / RPM, 1.0, 1.0, 1.0])
Y_LO = np.array([1500 * RPM, 50e3 * RPM, 0.35, 0.0, 65.0])
Y_HI = np.array([2500 * RPM, 140e3 * RPM, 1.0, 400.0, 85.0])
#: Fig. 1-sized disturbance box on the state (rad/s, rad/s, %).
W_HALF = np.array([2 * RPM, 3000 * RPM, 0.1])

N_HORIZON = 16
EPS = 1e-3


def engine_sets() -> tuple[rempc.Polytope, rempc.Zonotope]:
    """The output constraint set Y and the disturbance set W of the engine example.

    Returns
    -------
    Y : Polytope
        The box of docs/genset.md §1 on y = [ω_e, ω_t, t_δ, τ_load, u_vgt] (10 facets).
    W : Zonotope
        The box ±[2 rpm, 3000 rpm, 0.1 %] on the state.

    Examples
    --------
    >>> Y, W = engine_sets()
    >>> Y.n_facets, W.dim
    (10, 3)
    """
    return rempc.Polytope.box(Y_LO, Y_HI), rempc.Zonotope.box(-W_HALF, W_HALF)


def tightened_engine_constraints(method: str = "optimal", N_np: int | None = None,
                                 N: int = N_HORIZON, eps: float = EPS) -> rempc.Tightening:
    """Whole-horizon tightening of the engine's constraints for one feedback choice.

    Parameters
    ----------
    method : {"deadbeat", "optimal"}
    N_np : int, optional
        Steps of the nilpotent sequence (``"optimal"``); 3 by default.
    N : int
        Horizon.
    eps : float
        Steady-state margin (∞-ball radius, in the outputs' units).

    Returns
    -------
    Tightening

    Raises
    ------
    EmptySetError
        If a tightened set is empty.
    """
    Y, W = engine_sets()
    if method == "deadbeat":
        F = rempc.nilpotent_feedback(A_D, B_D, "deadbeat", N_np=N_np)
    else:
        F = rempc.nilpotent_feedback(A_D, B_D, "optimal", C=C_Y, D=D_Y, Y=Y, W=W,
                                     N_np=3 if N_np is None else N_np)
    return rempc.tighten(Y, W, C_Y, D_Y, F, N, eps=eps)


def _bounds(P: rempc.Polytope) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = P.bounding_box()
    return lo * TO_DISPLAY + 0.0, hi * TO_DISPLAY + 0.0  # + 0.0: no "-0" in the table


def report() -> None:
    """Print the tightened engine constraints for deadbeat and LP-optimal feedback."""
    np.set_printoptions(precision=4, suppress=True)
    Y, _W = engine_sets()
    print("rempc demo: constraint tightening for the diesel-genset example")
    print(f"  W = ±[{W_HALF[0] / RPM:g} rpm, {W_HALF[1] / RPM:g} rpm, {W_HALF[2]:g} %]"
          f" on [ω_e, ω_t, x_vgt];  horizon N = {N_HORIZON}, ε = {EPS:g}\n")
    lo, hi = _bounds(Y)
    print(f"  {'constraint':22s} {'Y lower':>10s} {'Y upper':>10s}")
    for name, a, b in zip(OUTPUTS, lo, hi, strict=True):
        print(f"  {name:22s} {a:10.4g} {b:10.4g}")
    for label, method, n_np in [("deadbeat K = -B⁻¹A", "deadbeat", None),
                                ("LP-optimal, N_np = 2", "optimal", 2),
                                ("LP-optimal, N_np = 3", "optimal", 3)]:
        print(f"\n== {label}")
        try:
            T = tightened_engine_constraints(method, n_np)
        except rempc.EmptySetError as e:
            print(f"   a tightened set is empty: stage {e.stage}, facet {e.facet}: {e}")
            continue
        Ys = T.steady_set()
        slo, shi = _bounds(Ys)
        print(f"   {'constraint':22s} {'tightening':>11s} {'Y^s lower':>10s} {'Y^s upper':>10s}")
        H = Y.H
        total = T.offsets[0] - T.offsets[-1]
        for i, name in enumerate(OUTPUTS):
            rows = np.flatnonzero(np.abs(H[:, i]) > 0.5)  # the two box facets of output i
            tight = float(total[rows].max()) * TO_DISPLAY[i]
            print(f"   {name:22s} {tight:11.4g} {slo[i]:10.4g} {shi[i]:10.4g}")
        print(f"   Y^s non-empty: {not Ys.is_empty()}; stages tightened: "
              f"{int(np.sum(np.any(np.diff(T.offsets, axis=0) != 0, axis=1)))}")


def main(argv: list[str] | None = None) -> int:
    """Print the table and write it into ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="accepted as by the other examples (this demo takes a second anyway)")
    ap.add_argument("--out", type=Path, default=Path("tightening-demo-out"),
                    help="folder for tightening.txt, created if needed (default %(default)s)")
    out = ap.parse_args(argv).out
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        report()
    print(buf.getvalue(), end="")
    table = out / "tightening.txt"
    try:
        out.mkdir(parents=True, exist_ok=True)
        table.write_text(buf.getvalue(), encoding="utf-8")
    except OSError as exc:
        ap.error(f"--out {out}: cannot write {table.name} ({exc.strerror})")
    print(f"wrote {table}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
