"""The invariant-set toolkit against the alternatives: Minkowski sums, projections, maximal
positively invariant (MPI) and minimal robust positively invariant (mRPI) sets on 2-, 4- and
6-D LQR loops, in the same process as ``rempc.bench.sets`` (same timing, same tables).

Systems: ``n/2`` coupled discrete double integrators (step 0.1), LQR gain (Q = I, R = I),
``X = [-1, 1]^n``, ``U = [-1, 1]^(n/2)``, ``W = [-0.01, 0.01]^n``. Alternatives: ampyc
(``compute_mpi``, ``eps_min_RPI``, its vertex-based ``+``), ``polytope.projection`` (tulip),
pycddlib (vertex sums + hull). Agreement is measured on support functions along 40 seeded
directions (relative to the set's size).

Time-outs: every call of an alternative is first made once in a forked child process; if it
has not returned after ``TIMEOUT`` seconds the child is killed, the case is listed as a
time-out and the alternative is not run in a larger dimension. Only calls that finished are
timed, in this process, beside rempc. (No cheaper rule works: ampyc's vertex-based sum took
0.7 s in 4-D and 693 s in 6-D.)
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import rempc
from rempc import certify, invariant
from rempc.bench.data import random_polytope_data
from rempc.bench.sets import Missing

__all__ = ["AIM", "aims", "run_invariant"]

AIM = 10.0  # the aim: at least this many times the fastest alternative that computes it
TIMEOUT = 120.0  # seconds: an alternative's call not finished by then is a time-out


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
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[1.0, 0.1], [0.0, 1.0]]
        B[2 * i : 2 * i + 2, i] = [0.005, 0.1]
        if i + 1 < k:
            A[2 * i + 1, 2 * i + 2] = 0.02
    P = solve_discrete_are(A, B, np.eye(n), np.eye(k))
    K = np.linalg.solve(np.eye(k) + B.T @ P @ B, B.T @ P @ A)
    return A, B, K


def _support_gap(
    sup_a: Callable[[np.ndarray], np.ndarray],
    sup_b: Callable[[np.ndarray], np.ndarray],
    n: int,
    tol: float = 1e-6,
) -> str:
    D = np.random.default_rng(7).normal(size=(40, n))
    a, b = np.asarray(sup_a(D), float), np.asarray(sup_b(D), float)
    err = float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))
    return f"yes ({err:.0e})" if err <= tol else f"NO (rel. gap {err:.1e})"


def _hrep_support(A: np.ndarray, b: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    P = rempc.Polytope(np.asarray(A, float), np.asarray(b, float).ravel())
    return lambda D: P.support(D)


def _mpi_check(
    A: np.ndarray, b: np.ndarray, AK: np.ndarray, reference: Callable[[np.ndarray], np.ndarray]
) -> str:
    """The support-function gap to rempc's MPI and, where they differ, whether the other set
    is invariant at all (largest relative violation of ``h_S(A_K^T H_i) <= h_i``)."""
    S = rempc.Polytope(np.asarray(A, float), np.asarray(b, float).ravel())
    gap = _support_gap(S.support, reference, AK.shape[0])
    if gap.startswith("yes"):
        return gap
    viol = float(np.max((S.support(S.H @ AK) - S.h) / np.maximum(np.abs(S.h), 1e-300)))
    return f"{gap}; not invariant: violation {viol:.1e}" if viol > 1e-9 else gap


def _certified(c: certify.SetCertificate) -> str:
    """The certificate of rempc's answer, for the agreement column."""
    return "; certified" if c.holds() else f"; NOT certified (worst residual {c.worst:.1e})"


def _vertex_sum_hull(VP: np.ndarray, VQ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(H, h)`` of ``conv{p + q}`` over the vertex pairs, by qhull (scipy): the vertex route
    of the tools that have no H-representation sum. Rows of one facet split into simplices by
    qhull are merged (rounded to 1e-9)."""
    from scipy.spatial import ConvexHull

    S = (VP[:, None, :] + VQ[None, :, :]).reshape(-1, VP.shape[1])
    eq = ConvexHull(S).equations
    eq = np.unique(np.round(eq, 9), axis=0)
    return eq[:, :-1], -eq[:, -1]


def _silent(fn: Callable[[], Any]) -> Callable[[], Any]:
    def call() -> Any:
        with contextlib.redirect_stdout(io.StringIO()):
            return fn()

    return call


def _call_and_exit(fn: Callable[[], Any]) -> None:
    """The body of the trial child: call ``fn`` silently and leave without cleanup (no
    flushing of the parent's buffers, no traceback on the shared stderr)."""
    code = 0
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            fn()
    except BaseException:  # noqa: BLE001  (the parent reruns it and records the failure)
        code = 1
    os._exit(code)


def _times_out(fn: Callable[[], Any], seconds: float) -> bool:
    """Whether one call of ``fn`` in a forked child is still running after ``seconds``
    (the child is then killed). Without ``fork`` (Windows) nothing is trialled: False."""
    try:
        ctx = multiprocessing.get_context("fork")
    except ValueError:
        return False
    sys.stdout.flush()
    sys.stderr.flush()
    child = ctx.Process(target=_call_and_exit, args=(fn,), daemon=True)
    child.start()
    child.join(seconds)
    if child.is_alive():
        child.kill()
        child.join()
        return True
    return False


def run_invariant(quick: bool, run_one: Callable[..., Any], Result: Any) -> list[Any]:
    """Time every case with ``run_one`` (``rempc.bench.sets._run_one``); return the
    ``Result`` rows for ``rempc.bench.sets.tables``."""
    res: list[Any] = []
    timed_out: set[str] = set()

    def one(
        op: str,
        case: _Case,
        impl: str,
        fn: Callable[[], Any],
        check: Callable[[Any], str] | None,
        is_rempc: bool = False,
    ) -> Any:
        key = op + impl
        if not is_rempc:
            if key in timed_out:
                res.append(
                    Result(
                        op,
                        case.label,
                        impl,
                        None,
                        "",
                        f"not run: time-out (> {TIMEOUT:.0f} s) in a smaller dimension",
                        False,
                    )
                )
                return None
            if _times_out(fn, TIMEOUT):
                timed_out.add(key)
                res.append(
                    Result(
                        op,
                        case.label,
                        impl,
                        None,
                        "",
                        f"time-out: not finished in {TIMEOUT:.0f} s",
                        False,
                    )
                )
                return None
        return run_one(res, op, case, impl, fn, check, quick, is_rempc)

    try:
        import ampyc.utils as amu
        from ampyc.utils.set_computation import compute_mpi, eps_min_RPI
    except Exception:  # noqa: BLE001
        amu = None

    def bench_hh_sum(n: int, P: Any, H: np.ndarray, h: np.ndarray) -> None:
        """``P ⊕ Q`` of two general H-polytopes (``Q`` random, not a zonotope): rempc's lifted
        projection against the vertex routes (pycddlib, qhull, polytope, ampyc)."""
        Hq, hq = random_polytope_data(np.random.default_rng(500 + n), n, 2 * n + 2)
        Q = rempc.Polytope(Hq, 0.3 * hq)
        case = _Case(f"{n}-D, {2 * n + 6} rows ⊕ {2 * n + 2} rows")
        op = "Minkowski sum P ⊕ Q (two H-polytopes)"

        def want(D: np.ndarray) -> np.ndarray:
            return np.asarray(P.support(D)) + np.asarray(Q.support(D))

        def check(Hh: tuple[np.ndarray, np.ndarray]) -> str:
            return _support_gap(_hrep_support(*Hh), want, n)

        S = one(
            op,
            case,
            "rempc (lifted projection)",
            lambda: rempc.Polytope(H, h).minkowski_sum(Q),
            lambda S: _support_gap(S.support, want, n) + _certified(certify.minkowski_sum(P, Q, S)),
            True,
        )
        if S is not None:
            res[-1].note = f"{S.n_facets} facets"
            one(
                op,
                case,
                "rempc.certify.minkowski_sum (the check of the answer)",
                lambda: certify.minkowski_sum(P, Q, S),
                lambda c: f"worst residual {c.worst:.0e}",
                True,
            )

        def cdd_sum() -> Any:
            try:
                import cdd
            except ImportError as exc:
                raise Missing("pycddlib not installed") from exc
            VP, VQ = P.vertices(backend="cdd"), Q.vertices(backend="cdd")
            V = (VP[:, None, :] + VQ[None, :, :]).reshape(-1, n)
            gen = np.hstack([np.ones((len(V), 1)), V])
            mat = cdd.matrix_from_array(gen.tolist(), rep_type=cdd.RepType.GENERATOR)
            ineq = np.array(cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat)).array)
            return -ineq[:, 1:], ineq[:, 0]

        one(op, case, "pycddlib (vertex sums + hull)", cdd_sum, check)
        one(
            op,
            case,
            "qhull (rempc vertices, sums, scipy ConvexHull)",
            lambda: _vertex_sum_hull(P.vertices(backend="qhull"), Q.vertices(backend="qhull")),
            check,
        )
        try:
            import polytope as pc
        except ImportError:
            res.append(Result(op, case.label, "polytope", None, "", "not installed", False))
        else:

            def pc_sum() -> Any:
                VP = pc.extreme(pc.Polytope(H, h))
                VQ = pc.extreme(pc.Polytope(Hq, 0.3 * hq))
                R = pc.qhull((VP[:, None, :] + VQ[None, :, :]).reshape(-1, n))
                return R.A, R.b

            one(op, case, "polytope (extreme + qhull)", _silent(pc_sum), check)
        if amu is not None:

            def amp_sum() -> Any:
                return amu.Polytope(A=H, b=h) + amu.Polytope(A=Hq, b=0.3 * hq)

            one(
                op,
                case,
                "ampyc (vertices + qhull)",
                _silent(amp_sum),
                lambda R: check((R.A, R.b)),
            )

    def bench_dimension(n: int) -> None:
        # ---------------------------------------------------------------- Minkowski sums
        H, h = random_polytope_data(np.random.default_rng(300 + n), n, 2 * n + 6)
        P = rempc.Polytope(H, h)
        Wlo, Whi = -0.2 * np.ones(n), 0.2 * np.linspace(0.5, 1.5, n)
        Wz = rempc.Zonotope.box(Wlo, Whi)
        Wp = rempc.Polytope.box(Wlo, Whi)
        case = _Case(f"{n}-D, {2 * n + 6} rows ⊕ box")
        op = "Minkowski sum P ⊕ box"
        ref = one(
            op,
            case,
            "rempc (zonotope operand)",
            lambda: rempc.Polytope(H, h).minkowski_sum(Wz),
            None,
            True,
        )

        def want(D: np.ndarray) -> np.ndarray:
            return np.asarray(P.support(D)) + np.asarray(Wz.support(D))

        if ref is not None:
            res[-1].agree = _support_gap(ref.support, want, n)
        one(
            op,
            case,
            "rempc (two H-polytopes, lifted projection)",
            lambda: rempc.Polytope(H, h).minkowski_sum(Wp),
            lambda S: (
                _support_gap(S.support, want, n) + _certified(certify.minkowski_sum(P, Wp, S))
            ),
            True,
        )
        if amu is not None:

            def amp_sum() -> Any:
                a = amu.Polytope(A=H, b=h)
                b = amu.Polytope(A=Wp.H, b=Wp.h)
                return a + b

            one(
                op,
                case,
                "ampyc (vertices + qhull)",
                _silent(amp_sum),
                lambda S: _support_gap(_hrep_support(S.A, S.b), want, n),
            )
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

        one(
            op,
            case,
            "pycddlib (vertex sums + hull)",
            cdd_sum,
            lambda Hh: _support_gap(_hrep_support(*Hh), want, n),
        )

        bench_hh_sum(n, P, H, h)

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

                def ours_walk() -> Any:
                    return rempc.Polytope(H2, h2).project(keep, method="support-walk")

                def ours_vertices() -> Any:
                    V = rempc.Polytope(H2, h2).vertices(backend="qhull")
                    return rempc.Polytope.from_vertices(V[:, keep], backend="qhull")

                def certified(Q: Any) -> str:
                    return check(Q) + _certified(certify.projection(Pp, keep, Q))

                one(op, case, "rempc (auto)", ours, certified, True)
                one(op, case, "rempc (Fourier–Motzkin)", ours_fm, certified, True)
                if k == 2:
                    one(op, case, "rempc (support walk)", ours_walk, certified, True)
                vertex_route = "vertex route (qhull vertices, projected, hull)"
                one(op, case, vertex_route, ours_vertices, check)
                try:
                    import polytope as pc
                except ImportError:
                    res.append(Result(op, case.label, "polytope", None, "", "not installed", False))
                    return
                for solver in ("exthull", "fm", "iterhull", "esp"):

                    def theirs(solver: str = solver) -> Any:
                        return pc.projection(
                            pc.Polytope(H2, h2), [d + 1 for d in keep], solver=solver
                        )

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
        O = one(
            op,
            case,
            "rempc.invariant",
            lambda: invariant.max_positively_invariant(AK, rempc.Polytope(Hx, hx)),
            lambda r: f"reference ({r.set.n_facets} facets, index {r.index})",
            True,
        )
        if amu is not None and O is not None:
            one(
                op,
                case,
                "ampyc compute_mpi",
                _silent(lambda: compute_mpi(amu.Polytope(A=Hx, b=hx, lazy=True), AK)),
                lambda S: _mpi_check(S.A, S.b, AK, O.set.support),
            )
        W = rempc.Polytope.box(-0.01 * np.ones(n), 0.01 * np.ones(n))
        Wz = rempc.Zonotope.box(-0.01 * np.ones(n), 0.01 * np.ones(n))
        op = "mRPI outer ε-approximation (ε = 1e-4)"

        def describe(f: Any) -> str:
            return f"reference (s = {f.s}, ε = {f.epsilon:.1e})"

        F = one(
            op,
            case,
            "rempc.invariant.mrpi (zonotope, exact)",
            lambda: invariant.mrpi(AK, Wz, epsilon=1e-4),
            describe,
            True,
        )

        def close_to_F(sup: Callable[[np.ndarray], np.ndarray]) -> str:
            return _support_gap(sup, F.support, n, 3e-4 / F.size) if F is not None else ""

        if n == 2:
            one(
                op,
                case,
                "rempc.invariant.mrpi (+ H-rep, W polytope)",
                lambda: invariant.mrpi(AK, W, epsilon=1e-4, polytope=True),
                lambda f: close_to_F(f.polytope.support),
                True,
            )
        if amu is not None and F is not None:

            class _Sys:
                pass

            sys_ = _Sys()
            sys_.A, sys_.B = A, B  # type: ignore[attr-defined]
            sys_.W = amu.Polytope(A=W.H, b=W.h)  # type: ignore[attr-defined]

            def amp_rpi() -> Any:
                return eps_min_RPI(sys_, -K, epsilon=1e-4, s_max=200)[0]  # type: ignore[arg-type]

            one(
                op,
                case,
                "ampyc eps_min_RPI",
                _silent(amp_rpi),
                lambda S: close_to_F(_hrep_support(S.A, S.b)),
            )

    for n in (2, 4) if quick else (2, 4, 6):
        t0 = time.perf_counter()
        bench_dimension(n)
        print(f"# done invariant sets, {n}-D ({time.perf_counter() - t0:.0f} s)", flush=True)
    return res


OPS = ("Minkowski sum", "projection", "MPI", "mRPI")


def aims(results: list[Any]) -> str:
    """One line per case of the invariant-set section: rempc's reference time against the
    fastest alternative whose answer agrees (aim ``AIM``×), or why no alternative counts."""
    out: list[str] = []
    rows = [r for r in results if r.op.startswith(OPS)]
    for op, case in dict.fromkeys((r.op, r.case) for r in rows):
        crs = [r for r in rows if r.op == op and r.case == case]
        ours = next((r for r in crs if r.is_rempc and r.seconds), None)
        alts = [r for r in crs if not r.is_rempc]
        ok = [r for r in alts if r.seconds and r.agree.startswith("yes")]
        if ours is None or ours.seconds is None:
            out.append(f"- {op}, {case}: rempc did not run")
            continue
        if not ok:
            why = "; ".join(
                f"{r.impl}: {r.note or r.agree or 'no answer'}"
                + (f", {r.seconds / ours.seconds:.3g}× rempc's time" if r.seconds else "")
                for r in alts
            )
            out.append(f"- {op}, {case}: no alternative computed an agreeing answer ({why})")
            continue
        best = min(ok, key=lambda r: r.seconds)
        ratio = best.seconds / ours.seconds
        verdict = "met" if ratio >= AIM else "NOT met"
        out.append(f"- {op}, {case}: {ratio:.3g}× {best.impl} (aim ≥ {AIM:g}×): {verdict}")
    return "\n".join(out)
