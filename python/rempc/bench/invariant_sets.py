"""The invariant-set toolkit against the alternatives: Minkowski sums, projections, maximal
positively invariant (MPI) and minimal robust positively invariant (mRPI) sets on 2-, 4- and
6-D LQR loops, in the same process as ``rempc.bench.sets`` (same timing, same tables).

Systems: ``n/2`` coupled discrete double integrators (step 0.1), LQR gain (Q = I, R = I),
``X = [-1, 1]^n``, ``U = [-1, 1]^(n/2)``, ``W = [-0.01, 0.01]^n``. Alternatives: ampyc
(``compute_mpi``, ``eps_min_RPI``, its vertex-based ``+``), ``polytope.projection`` (tulip),
pycddlib (vertex sums + hull). A computation an alternative cannot finish within the budget is
listed, not run: each alternative is skipped in a dimension once it took more than
``BUDGET`` seconds in a smaller one. Agreement is measured on support functions along 40
seeded directions (relative to the set's size).
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Callable
from typing import Any

import numpy as np

import rempc
from rempc import invariant
from rempc.bench._data import random_polytope_data

__all__ = ["run_invariant"]

BUDGET = 60.0  # seconds: an alternative slower than this is not run in a larger dimension


class _Case:
    def __init__(self, label: str) -> None:
        self.label = label


def lqr_system(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, K)`` of ``n/2`` weakly coupled double integrators with their LQR gain
    (``u = -K x``)."""
    from scipy.linalg import solve_discrete_are

    k = n // 2
    A = np.zeros((n, n))
    B = np.zeros((n, k))
    for i in range(k):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[1.0, 0.1], [0.0, 1.0]]
        B[2 * i:2 * i + 2, i] = [0.005, 0.1]
        if i + 1 < k:
            A[2 * i + 1, 2 * i + 2] = 0.02
    P = solve_discrete_are(A, B, np.eye(n), np.eye(k))
    K = np.linalg.solve(np.eye(k) + B.T @ P @ B, B.T @ P @ A)
    return A, B, K


def _support_gap(sup_a: Callable[[np.ndarray], np.ndarray],
                 sup_b: Callable[[np.ndarray], np.ndarray], n: int, tol: float = 1e-6) -> str:
    D = np.random.default_rng(7).normal(size=(40, n))
    a, b = np.asarray(sup_a(D), float), np.asarray(sup_b(D), float)
    err = float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))
    return f"yes ({err:.0e})" if err <= tol else f"NO (rel. gap {err:.1e})"


def _hrep_support(A: np.ndarray, b: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    P = rempc.Polytope(np.asarray(A, float), np.asarray(b, float).ravel())
    return lambda D: P.support(D)


def _silent(fn: Callable[[], Any]) -> Callable[[], Any]:
    def call() -> Any:
        with contextlib.redirect_stdout(io.StringIO()):
            return fn()
    return call


def run_invariant(quick: bool, measure: Callable[..., Any], Result: Any,
                  Missing: type[Exception]) -> list[Any]:
    """Time every case; return ``Result`` rows for ``rempc.bench.sets.tables``."""
    res: list[Any] = []
    slow: dict[str, float] = {}  # alternative -> seconds in the last dimension it ran

    def one(op: str, case: _Case, impl: str, fn: Callable[[], Any],
            check: Callable[[Any], str] | None, is_rempc: bool = False) -> Any:
        if not is_rempc and slow.get(op + impl, 0.0) > BUDGET:
            res.append(Result(op, case.label, impl, None, "",
                              f"not run: {slow[op + impl]:.0f} s in a smaller dimension",
                              False))
            return None
        try:
            sec, best, out = measure(fn, quick)
        except Missing as exc:
            res.append(Result(op, case.label, impl, None, "", str(exc), is_rempc))
            return None
        except Exception as exc:  # noqa: BLE001  (an alternative failing is a finding)
            msg = str(exc).splitlines()[0][:60] if str(exc) else ""
            res.append(Result(op, case.label, impl, None, "",
                              f"failed: {type(exc).__name__}: {msg}", is_rempc))
            return None
        slow[op + impl] = sec
        agree = ""
        if check is not None:
            try:
                agree = check(out)
            except Exception as exc:  # noqa: BLE001
                agree = f"NO ({type(exc).__name__})"
        res.append(Result(op, case.label, impl, sec, agree, "", is_rempc, best))
        return out

    try:
        import ampyc.utils as amu
        from ampyc.utils.set_computation import compute_mpi, eps_min_RPI
    except Exception:  # noqa: BLE001
        amu = None

    def bench_dimension(n: int) -> None:
        # ---------------------------------------------------------------- Minkowski sums
        H, h = random_polytope_data(np.random.default_rng(300 + n), n, 2 * n + 6)
        P = rempc.Polytope(H, h)
        Wlo, Whi = -0.2 * np.ones(n), 0.2 * np.linspace(0.5, 1.5, n)
        Wz = rempc.Zonotope.box(Wlo, Whi)
        Wp = rempc.Polytope.box(Wlo, Whi)
        case = _Case(f"{n}-D, {2 * n + 6} rows ⊕ box")
        op = "Minkowski sum P ⊕ box"
        ref = one(op, case, "rempc (zonotope operand, closed form)",
                  lambda: rempc.Polytope(H, h).minkowski_sum(Wz), None, True)
        def want(D: np.ndarray) -> np.ndarray:
            return np.asarray(P.support(D)) + np.asarray(Wz.support(D))
        if ref is not None:
            res[-1].agree = _support_gap(ref.support, want, n)
        if n <= 4:
            one(op, case, "rempc (two H-polytopes, lifted projection)",
                lambda: rempc.Polytope(H, h).minkowski_sum(Wp),
                lambda S: _support_gap(S.support, want, n), True)
        if amu is not None:
            def amp_sum() -> Any:
                a = amu.Polytope(A=H, b=h)
                b = amu.Polytope(A=Wp.H, b=Wp.h)
                return a + b
            one(op, case, "ampyc (vertices + qhull)", _silent(amp_sum),
                lambda S: _support_gap(_hrep_support(S.A, S.b), want, n))
        else:
            res.append(Result(op, case.label, "ampyc", None, "", "not installed", False))

        def cdd_sum() -> Any:
            try:
                import cdd
            except ImportError as exc:
                raise Missing("pycddlib not installed") from exc
            VP = P.vertices(backend="cdd")
            VW = Wp.vertices(backend="cdd")
            S = (VP[:, None, :] + VW[None, :, :]).reshape(-1, n)
            gen = np.hstack([np.ones((len(S), 1)), S])
            mat = cdd.matrix_from_array(gen.tolist(), rep_type=cdd.RepType.GENERATOR)
            ineq = np.array(cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat)).array)
            return -ineq[:, 1:], ineq[:, 0]
        one(op, case, "pycddlib (vertex sums + hull)", cdd_sum,
            lambda Hh: _support_gap(_hrep_support(*Hh), want, n))

        # ---------------------------------------------------------------- projection
        if n >= 4:
            H2, h2 = random_polytope_data(np.random.default_rng(400 + n), n, 3 * n)
            Pp = rempc.Polytope(H2, h2)
            def bench_projection(keep: list[int]) -> None:
                case = _Case(f"{n}-D, {3 * n} rows → {len(keep)}-D")
                op = "projection"
                k = len(keep)

                def lifted(D: np.ndarray) -> np.ndarray:
                    L = np.zeros((len(D), n))
                    L[:, keep] = D
                    return np.asarray(Pp.support(L))

                def check(Q: Any) -> str:
                    return _support_gap(Q.support, lifted, k)

                def check_pc(Q: Any) -> str:
                    return _support_gap(_hrep_support(Q.A, Q.b), lifted, k)

                def ours() -> Any:
                    return rempc.Polytope(H2, h2).project(keep)

                def ours_fm() -> Any:
                    return rempc.Polytope(H2, h2).project(keep, method="fourier-motzkin")
                one(op, case, "rempc (auto)", ours, check, True)
                one(op, case, "rempc (Fourier–Motzkin)", ours_fm, check, True)
                try:
                    import polytope as pc
                except ImportError:
                    res.append(Result(op, case.label, "polytope", None, "", "not installed",
                                      False))
                    return
                for solver in ("exthull", "fm", "iterhull", "esp"):
                    def theirs(solver: str = solver) -> Any:
                        return pc.projection(pc.Polytope(H2, h2), [d + 1 for d in keep],
                                             solver=solver)
                    one(op, case, f"polytope.projection ({solver})", _silent(theirs), check_pc)
            bench_projection([0, 1])
            bench_projection([0, 1, 2])

        # ---------------------------------------------------------------- MPI, mRPI
        A, B, K = lqr_system(n)
        AK = A - B @ K
        m = B.shape[1]
        Hx = np.vstack([np.eye(n), -np.eye(n), K, -K])
        hx = np.concatenate([np.ones(2 * n), np.ones(2 * m)])
        case = _Case(f"{n}-D LQR loop")
        op = "MPI (x+ = A_K x in X ∩ {|K x| ≤ 1})"
        O = one(op, case, "rempc.invariant",
                lambda: invariant.max_positively_invariant(AK, rempc.Polytope(Hx, hx)),
                lambda r: f"reference ({r.set.n_facets} facets, index {r.index})", True)
        if amu is not None and O is not None:
            one(op, case, "ampyc compute_mpi",
                _silent(lambda: compute_mpi(amu.Polytope(A=Hx, b=hx, lazy=True), AK)),
                lambda S: _support_gap(_hrep_support(S.A, S.b), O.set.support, n))
        W = rempc.Polytope.box(-0.01 * np.ones(n), 0.01 * np.ones(n))
        Wz = rempc.Zonotope.box(-0.01 * np.ones(n), 0.01 * np.ones(n))
        op = "mRPI outer ε-approximation (ε = 1e-4)"
        def describe(f: Any) -> str:
            return f"reference (s = {f.s}, ε = {f.epsilon:.1e})"
        F = one(op, case, "rempc.invariant.mrpi (zonotope, exact)",
                lambda: invariant.mrpi(AK, Wz, epsilon=1e-4), describe, True)

        def close_to_F(sup: Callable[[np.ndarray], np.ndarray]) -> str:
            return _support_gap(sup, F.support, n, 3e-4 / F.size) if F is not None else ""
        if n == 2:
            one(op, case, "rempc.invariant.mrpi (+ H-rep, W polytope)",
                lambda: invariant.mrpi(AK, W, epsilon=1e-4, polytope=True),
                lambda f: close_to_F(f.polytope.support), True)
        if amu is not None and F is not None:
            class _Sys:
                pass
            sys_ = _Sys()
            sys_.A, sys_.B = A, B  # type: ignore[attr-defined]
            sys_.W = amu.Polytope(A=W.H, b=W.h)  # type: ignore[attr-defined]

            def amp_rpi() -> Any:
                return eps_min_RPI(sys_, -K, epsilon=1e-4, s_max=200)[0]  # type: ignore[arg-type]
            one(op, case, "ampyc eps_min_RPI", _silent(amp_rpi),
                lambda S: close_to_F(_hrep_support(S.A, S.b)))
    for n in (2, 4) if quick else (2, 4, 6):
        bench_dimension(n)
    return res
