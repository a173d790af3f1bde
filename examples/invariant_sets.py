"""Invariant sets in 2-D and 3-D: the minimal RPI set and the MPI set of an LQR loop, and the
tightened output sets of the genset's reduced model.

Run: ``python examples/invariant_sets.py [--quick] [--out DIR]``; prints the files it wrote.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.linalg import solve_discrete_are

import rempc
from rempc import invariant


def lqr(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The LQR gain ``K`` (``u = -K x``) for ``Q = I``, ``R = I``."""
    P = solve_discrete_are(A, B, np.eye(A.shape[0]), np.eye(B.shape[1]))
    return np.linalg.solve(np.eye(B.shape[1]) + B.T @ P @ B, B.T @ P @ A)


def lqr_loop_sets(
    n: int, eps: float, hrep: bool = True
) -> tuple[rempc.Polytope, invariant.InvariantSet, invariant.Mrpi]:
    """``X``, the MPI set and the mRPI approximation of a chain of double integrators."""
    A = np.eye(n) + np.diag(np.full(n - 1, 0.1), 1)
    B = np.zeros((n, 1))
    B[-1, 0] = 0.1
    K = lqr(A, B)
    AK = A - B @ K
    X = rempc.Polytope(
        np.vstack([np.eye(n), -np.eye(n), K, -K]),
        np.concatenate([np.ones(2 * n), 2.0 * np.ones(2)]),
    )
    W = rempc.Zonotope.box(np.full(n, -0.01), np.full(n, 0.01))
    O = invariant.max_positively_invariant(AK, X, W)
    F = invariant.mrpi(AK, W, epsilon=eps, polytope=hrep)
    return X, O, F


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarser sets, shorter horizon")
    parser.add_argument("--out", default="invariant-sets-out", help="output directory")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    eps = 1e-3 if args.quick else 1e-5
    written = []

    # --- 2-D: X, the robust MPI set and the mRPI set of an LQR loop
    X, O, F = lqr_loop_sets(2, eps)
    print(
        f"2-D LQR loop: MPI {O.status}, index {O.index}, {O.set.n_facets} facets, "
        f"certificate {O.certificate:.1e}; mRPI s = {F.s}, ε = {F.epsilon:.1e}, "
        f"{F.polytope.n_facets} facets, certificate {F.certificate:.1e}"
    )
    fig, ax = plt.subplots(figsize=(5, 4))
    X.plot(ax, facecolor="0.85", label="X")
    O.set.plot(ax, facecolor="C0", label="MPI (robust)")
    F.polytope.plot(ax, facecolor="C3", alpha=0.8, label="mRPI (ε-outer)")
    ax.set_xlabel("x1")
    ax.set_ylabel("x2")
    ax.legend(loc="upper right")
    path = out / "lqr_sets_2d.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)

    # --- 3-D: the same for a triple integrator (the mRPI is an exact zonotope)
    _, O3, F3 = lqr_loop_sets(3, 10 * eps, hrep=False)
    if F3.zonotope is None:  # W is a zonotope, so the mRPI is one
        raise RuntimeError("expected the mRPI as a zonotope")
    print(
        f"3-D LQR loop: MPI {O3.status}, index {O3.index}, {O3.set.n_facets} facets; "
        f"mRPI s = {F3.s}, a zonotope of {F3.zonotope.generators.shape[1]} generators"
    )
    fig = plt.figure(figsize=(9, 4))
    ax1 = fig.add_subplot(1, 2, 1, projection="3d")
    O3.set.plot(ax1, dims=(0, 1, 2), facecolor="C0", alpha=0.35)
    ax1.set_title("MPI of the LQR loop")
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    F3.zonotope.plot(ax2, dims=(0, 1, 2), facecolor="C3", alpha=0.5)
    ax2.set_title("mRPI (ε-outer)")
    path = out / "lqr_sets_3d.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)

    # --- the genset's reduced model: tightened output sets Y_j, 2-D and 3-D
    from rempc.engine import LINEAR_OUTPUT_NAMES, Genset, controller_model, reduce

    rm = reduce(Genset(), 40.0)
    W = rempc.Zonotope.box([-0.3, -30.0, -0.01], [0.3, 30.0, 0.01])
    model = controller_model(rm, W, slew=False)
    fb = rempc.nilpotent_feedback(model.A, model.B, method="deadbeat")
    N = 4 if args.quick else 10
    t = rempc.tighten(model.Y_model, W, model.C, model.D, fb, N=N)
    stages = [t.stage(j) for j in range(N + 1)]
    names = LINEAR_OUTPUT_NAMES
    print(
        f"genset: Y has {model.Y_model.n_facets} facets in R^{model.Y_model.dim}; "
        f"{N + 1} tightened stages"
    )
    fig = plt.figure(figsize=(10, 4))
    ax1 = fig.add_subplot(1, 2, 1)
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    for j, S in enumerate(stages):
        if S.is_empty():
            continue
        color = plt.cm.viridis(j / max(N, 1))
        S.plot(ax1, dims=(0, 1), facecolor=color, alpha=0.25)
        if j in (0, N // 2, N):
            S.plot(ax2, dims=(0, 1, 2), facecolor=color, alpha=0.25)
    ax1.set_xlabel(names[0])
    ax1.set_ylabel(names[1])
    ax1.set_title("tightened output sets Y_j (deviation)")
    ax2.set_xlabel(names[0])
    ax2.set_ylabel(names[1])
    ax2.set_zlabel(names[2])
    path = out / "genset_tightened_sets.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)

    for p in written:
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
