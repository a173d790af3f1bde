"""Set operations and whole-horizon tightening: rempc against the alternatives, in one run.

For random polytopes P in R^n (n = 3, 6) with m = 20, 50, 100, 200 rows (the box [-1, 1]^n
plus random cuts, some redundant; :func:`rempc.bench.data.random_polytope_data`) and the
disturbance box W = [-0.05, 0.05]^n, each operation is timed (median of repeated
``time.perf_counter`` runs) for rempc and for what a user would otherwise pick, and the
results are compared (offsets, row counts, vertex counts, radii).

rempc's LP-based operations are timed on a freshly constructed ``Polytope`` each call (the
core caches a feasible point inside a polytope, so a reused object would flatter it); the
closed forms (``P ⊖`` zonotope, ``tighten``) reuse their inputs, as numpy does.

Alternatives: pycddlib (``matrix_canonicalize``, vertex enumeration), ``polytope``
(``reduce``/``cheby_ball``/``extreme`` with GLPK via cvxopt, and with SciPy), ``pytope``,
``pypoman``, plain ``scipy.optimize.linprog`` (HiGHS), clarabel's Python API, GLPK via cvxopt,
and plain numpy for the closed forms. Missing or failing alternatives are reported, never
fatal.
"""

from __future__ import annotations

import importlib
import platform
import statistics
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

import rempc
from rempc.bench.data import random_box, random_polytope_data

__all__ = ["Result", "run"]

SEED = 20141215


@dataclass
class Result:
    """One timed implementation of one operation on one case."""

    op: str
    case: str
    impl: str
    seconds: float | None  # median; None: missing or failed
    agree: str = ""
    note: str = ""
    is_rempc: bool = False
    best: float | None = None  # fastest repeat (less sensitive to a loaded machine)


class Missing(Exception):
    """An alternative is not installed or does not work here."""


# --------------------------------------------------------------------------------- timing


def measure(fn: Callable[[], Any], quick: bool) -> tuple[float, float, Any]:
    """Median and fastest seconds per call of fn over repeats (autoranged), and fn's last
    result."""
    t0 = time.perf_counter()
    out = fn()
    first = time.perf_counter() - t0
    min_time = 0.01 if quick else 0.05
    repeats = 3 if quick else 7
    if first > 2.0:  # a very slow alternative: one timed call is enough to rank it
        return first, first, out
    if first > 0.2:
        repeats = 1 if quick else 3
    number = max(1, min(20000, int(min_time / max(first, 1e-7))))
    # warm up for as long as one repeat takes: one call leaves the first implementation timed
    # in a case slower by up to 1.8x (caches, the clock), which skewed its ratios
    for _ in range(number):
        out = fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(number):
            out = fn()
        times.append((time.perf_counter() - t) / number)
    return statistics.median(times), min(times), out


def _try_import(name: str) -> Any:
    try:
        return importlib.import_module(name)
    except Exception as exc:  # ImportError, or a broken install raising anything
        raise Missing(f"not installed ({type(exc).__name__})") from exc


# ----------------------------------------------------------------------- LP alternatives


def _lp_scipy(c: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray:
    from scipy.optimize import linprog

    res = linprog(c, A_ub=G, b_ub=h, bounds=[(None, None)] * len(c), method="highs")
    if res.status != 0:
        raise RuntimeError(res.message)
    return res.x


def _lp_glpk() -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    cvxopt = _try_import("cvxopt")
    from cvxopt import solvers

    solvers.options["glpk"] = {"msg_lev": "GLP_MSG_OFF"}
    solvers.options["show_progress"] = False

    def solve(c: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray:
        sol = solvers.lp(cvxopt.matrix(c), cvxopt.matrix(G), cvxopt.matrix(h), solver="glpk")
        if sol["status"] != "optimal":
            raise RuntimeError(sol["status"])
        return np.array(sol["x"]).ravel()

    return solve


def _lp_clarabel() -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    clarabel = _try_import("clarabel")
    import scipy.sparse as sp

    settings = clarabel.DefaultSettings()
    settings.verbose = False

    def solve(c: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray:
        n = len(c)
        s = clarabel.DefaultSolver(
            sp.csc_matrix((n, n)),
            c,
            sp.csc_matrix(G),
            h,
            [clarabel.NonnegativeConeT(len(h))],
            settings,
        )
        sol = s.solve()
        if str(sol.status) != "Solved":
            raise RuntimeError(str(sol.status))
        return np.array(sol.x)

    return solve


_LPS: dict[str, Callable[[], Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]]] = {
    "GLPK (cvxopt)": _lp_glpk,
    "clarabel-py": _lp_clarabel,
    "scipy linprog (HiGHS)": lambda: _lp_scipy,
}


def _lp_support(lp: Callable, H: np.ndarray, h: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    return np.array([a @ lp(-a, H, h) for a in dirs])


def _cheby_lp(lp: Callable, H: np.ndarray, h: np.ndarray) -> float:
    n = H.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    G = np.hstack([H, np.linalg.norm(H, axis=1, keepdims=True)])
    return float(lp(c, G, h)[-1])


# ------------------------------------------------------------------------------ the cases


@dataclass
class Case:
    n: int
    m: int
    H: np.ndarray
    h: np.ndarray
    P: rempc.Polytope
    lo: np.ndarray
    hi: np.ndarray

    @property
    def label(self) -> str:
        return f"{self.n}-D, {self.m} rows"


def _cases(quick: bool) -> list[Case]:
    grid = [(3, 20), (3, 50)] if quick else [(n, m) for n in (3, 6) for m in (20, 50, 100, 200)]
    out = []
    for n, m in grid:
        H, h = random_polytope_data(np.random.default_rng(SEED + 100 * n + m), n, m)
        P = rempc.Polytope(H, h)
        lo, hi = random_box(n, 0.05)
        out.append(Case(n, m, P.H, P.h, P, lo, hi))  # normalised rows for everyone
    return out


def _agree(x: Any, ref: Any, rtol: float = 1e-7) -> str:
    if ref is None:
        return "no reference (rempc failed)"
    x, ref = np.asarray(x, float), np.asarray(ref, float)
    if x.shape != ref.shape:
        return f"no: shape {x.shape} vs {ref.shape}"
    if x.size == 0:
        return "yes"
    err = float(np.max(np.abs(x - ref) / np.maximum(1.0, np.abs(ref))))
    return f"yes ({err:.0e})" if err <= rtol else f"NO (rel. err {err:.1e})"


def _rows_key(H: np.ndarray, h: np.ndarray) -> set[tuple[float, ...]]:
    nrm = np.linalg.norm(H, axis=1, keepdims=True)
    A = np.hstack([H / nrm, h[:, None] / nrm])
    return {tuple(r) for r in np.round(A, 7)}


def _agree_rows(H: np.ndarray, h: np.ndarray, ref: rempc.Polytope) -> str:
    if len(h) != ref.n_facets:
        return f"NO: {len(h)} rows vs {ref.n_facets}"
    same = _rows_key(H, h) == _rows_key(ref.H, ref.h)
    return f"yes ({len(h)} rows)" if same else f"NO: {len(h)} rows, different rows"


# ------------------------------------------------------------------------- the operations


def _run_one(
    results: list[Result],
    op: str,
    case: Case,
    impl: str,
    fn: Callable[[], Any],
    check: Callable[[Any], str] | None,
    quick: bool,
    is_rempc: bool = False,
) -> Any:
    try:
        sec, best, out = measure(fn, quick)
    except Missing as exc:
        results.append(Result(op, case.label, impl, None, "", str(exc), is_rempc))
        return None
    except Exception as exc:  # an alternative failing is a finding, not a crash  # noqa: BLE001
        msg = f"failed: {type(exc).__name__}: {str(exc).splitlines()[0][:60] if str(exc) else ''}"
        results.append(Result(op, case.label, impl, None, "", msg, is_rempc))
        return None
    agree = ""
    if check is not None:
        try:
            agree = check(out)
        except Exception as exc:  # noqa: BLE001
            agree = f"NO ({type(exc).__name__})"
    results.append(Result(op, case.label, impl, sec, agree, "", is_rempc, best))
    return out


def bench_support(case: Case, res: list[Result], quick: bool) -> None:
    op = "support, 20 directions"
    dirs = np.random.default_rng(SEED).standard_normal((20, case.n))
    ref = _run_one(
        res,
        op,
        case,
        "rempc",
        lambda: rempc.Polytope(case.H, case.h).support(dirs),
        None,
        quick,
        True,
    )
    for name, make in _LPS.items():

        def fn(make=make):
            return _lp_support(make(), case.H, case.h, dirs)

        _run_one(res, op, case, name, fn, lambda v: _agree(v, ref), quick)


def bench_pontryagin(case: Case, res: list[Result], quick: bool) -> None:
    op = "P ⊖ box"
    Wz = rempc.Zonotope.box(case.lo, case.hi)
    ref = _run_one(
        res,
        op,
        case,
        "rempc (closed form, W zonotope)",
        lambda: case.P.pontryagin_difference(Wz).h,
        None,
        quick,
        True,
    )
    _run_one(
        res,
        op,
        case,
        "rempc (LP per row, W polytope)",
        lambda: (
            rempc.Polytope(case.H, case.h)
            .pontryagin_difference(rempc.Polytope.box(case.lo, case.hi))
            .h
        ),
        lambda v: _agree(v, ref, 1e-12),
        quick,
        True,
    )
    r = 0.5 * (case.hi - case.lo)
    _run_one(
        res,
        op,
        case,
        "numpy closed form b - abs(A) @ r",
        lambda: case.h - np.abs(case.H) @ r,
        lambda v: _agree(v, ref, 1e-12),
        quick,
    )
    WH = np.vstack([np.eye(case.n), -np.eye(case.n)])
    Wh = np.concatenate([case.hi, -case.lo])
    for name, make in _LPS.items():

        def fn(make=make):
            lp = make()
            return case.h - np.array([a @ lp(-a, WH, Wh) for a in case.H])

        _run_one(res, op, case, f"LP per row, {name}", fn, lambda v: _agree(v, ref, 1e-12), quick)

    def pytope_fn():
        pytope = _try_import("pytope")
        P = pytope.Polytope(case.H, case.h)
        W = pytope.Polytope(lb=case.lo, ub=case.hi)
        D = P - W
        return D

    def pytope_check(D: Any) -> str:
        return _agree_rows(
            np.asarray(D.A), np.asarray(D.b).ravel(), case.P.pontryagin_difference(Wz).minimal()
        )

    _run_one(res, op, case, "pytope P - W (+ reduce)", pytope_fn, pytope_check, quick)


def bench_minimal(case: Case, res: list[Result], quick: bool) -> None:
    op = "minimal H-rep"
    ref = _run_one(
        res, op, case, "rempc", lambda: rempc.Polytope(case.H, case.h).minimal(), None, quick, True
    )

    def cdd_fn():
        cdd = _try_import("cdd")
        mat = cdd.matrix_from_array(
            np.hstack([case.h[:, None], -case.H]).tolist(), rep_type=cdd.RepType.INEQUALITY
        )
        cdd.matrix_canonicalize(mat)
        return np.array(mat.array, dtype=float)

    _run_one(
        res,
        op,
        case,
        "cdd matrix_canonicalize",
        cdd_fn,
        lambda A: _agree_rows(-A[:, 1:], A[:, 0], ref),
        quick,
    )
    for solver in ("glpk", "scipy"):

        def poly_fn(solver=solver):
            pc = _try_import("polytope")
            if solver == "glpk":
                _try_import("cvxopt")
            pc.solvers.default_solver = solver
            return pc.reduce(pc.Polytope(case.H, case.h))

        _run_one(
            res,
            op,
            case,
            f"polytope.reduce ({solver})",
            poly_fn,
            lambda Q: _agree_rows(np.asarray(Q.A), np.asarray(Q.b), ref),
            quick,
        )

    def scipy_fn():
        keep = []
        for i in range(len(case.h)):
            hh = case.h.copy()
            hh[i] += 1.0
            x = _lp_scipy(-case.H[i], case.H, hh)
            if case.H[i] @ x > case.h[i] + 1e-9 * max(1.0, abs(case.h[i])):
                keep.append(i)
        return keep

    _run_one(
        res,
        op,
        case,
        "scipy linprog, LP per row",
        scipy_fn,
        lambda k: _agree_rows(case.H[k], case.h[k], ref),
        quick,
    )


def bench_chebyshev(case: Case, res: list[Result], quick: bool) -> None:
    op = "Chebyshev centre"
    out = _run_one(
        res,
        op,
        case,
        "rempc",
        lambda: rempc.Polytope(case.H, case.h).chebyshev_center(),
        None,
        quick,
        True,
    )
    r_ref = out[1] if out is not None else np.nan

    def radius_of(c: np.ndarray) -> float:
        return float(np.min((case.h - case.H @ np.ravel(c)) / np.linalg.norm(case.H, axis=1)))

    def pypoman_fn():
        pypoman = _try_import("pypoman")
        return pypoman.compute_chebyshev_center(case.H, case.h)

    _run_one(res, op, case, "pypoman", pypoman_fn, lambda c: _agree(radius_of(c), r_ref), quick)
    for solver in ("glpk", "scipy"):

        def poly_fn(solver=solver):
            pc = _try_import("polytope")
            if solver == "glpk":
                _try_import("cvxopt")
            pc.solvers.default_solver = solver
            P = pc.Polytope(case.H, case.h)
            return pc.cheby_ball(P)[0]

        _run_one(
            res,
            op,
            case,
            f"polytope.cheby_ball ({solver})",
            poly_fn,
            lambda r: _agree(r, r_ref),
            quick,
        )
    for name, make in _LPS.items():

        def cheby_fn(make: Callable[[], Callable] = make) -> float:
            return _cheby_lp(make(), case.H, case.h)

        _run_one(res, op, case, name, cheby_fn, lambda r: _agree(r, r_ref), quick)


def bench_vertices(case: Case, res: list[Result], quick: bool) -> None:
    op = "vertices"
    ref = _run_one(
        res,
        op,
        case,
        "rempc (qhull)",
        lambda: rempc.Polytope(case.H, case.h).vertices(backend="qhull"),
        None,
        quick,
        True,
    )
    nv = None if ref is None else len(ref)

    def count(V: Any) -> str:
        k = len(np.asarray(V))
        return f"yes ({k})" if k == nv else f"NO: {k} vs {nv}"

    def rempc_cdd():
        if not rempc.sets.cdd_available():
            raise Missing("pycddlib not installed")
        return rempc.Polytope(case.H, case.h).vertices(backend="cdd")

    _run_one(res, op, case, "rempc (cdd)", rempc_cdd, count, quick, True)

    def pypoman_fn():
        pypoman = _try_import("pypoman")
        return pypoman.compute_polytope_vertices(case.H, case.h)

    _run_one(res, op, case, "pypoman (cdd)", pypoman_fn, count, quick)

    def poly_fn():
        pc = _try_import("polytope")
        if case.n >= 6 and case.m >= 100:
            raise Missing("skipped: took 213 s for one call at 6-D, 100 rows in a trial run")
        pc.solvers.default_solver = "glpk" if _has("cvxopt") else "scipy"
        return pc.extreme(pc.Polytope(case.H, case.h))

    _run_one(res, op, case, "polytope.extreme", poly_fn, count, quick)

    def scipy_fn():
        from scipy.spatial import HalfspaceIntersection

        n = case.n
        c = np.zeros(n + 1)
        c[-1] = -1.0
        x = _lp_scipy(c, np.hstack([case.H, np.ones((len(case.h), 1))]), case.h)
        hs = HalfspaceIntersection(np.hstack([case.H, -case.h[:, None]]), x[:n])
        return np.unique(np.round(hs.intersections, 9), axis=0)

    _run_one(res, op, case, "scipy HalfspaceIntersection (raw)", scipy_fn, count, quick)


def _has(name: str) -> bool:
    try:
        importlib.import_module(name)
    except Exception:  # noqa: BLE001 - an alternative failing in any way is reported, not fatal
        return False
    return True


def bench_tighten(case: Case, res: list[Result], quick: bool) -> None:
    op = "tighten, N = 16"
    n, N = case.n, 16
    rng = np.random.default_rng(SEED + n)
    # A chain of integrators (shift matrix) perturbed a little, one input at its end: the
    # deadbeat gain takes N_np = n steps with moderate gains, and W small enough that no
    # stage empties.
    A = np.eye(n, k=1) + 0.05 * rng.standard_normal((n, n))
    B = np.eye(n)[:, -1:]
    F = rempc.nilpotent_feedback(A, B)  # deadbeat, N_np = n
    C, D = np.eye(n), np.zeros((n, 1))
    W = rempc.Zonotope.box(0.2 * case.lo, 0.2 * case.hi)
    Y = case.P
    ref = _run_one(
        res,
        op,
        case,
        "rempc.tighten",
        lambda: rempc.tighten(Y, W, C, D, F, N).offsets,
        None,
        quick,
        True,
    )
    L, M, Hn, hn = F.L, F.M, case.H, case.h
    c, G = W.center, W.generators
    n_np = F.N_np

    def numpy_fn():
        out = np.empty((N + 1, len(hn)))
        h = hn.copy()
        out[0] = h
        for j in range(N):
            if j < n_np:
                HE = Hn @ (C @ L[j] + D @ M[j])
                h = h - (HE @ c + np.abs(HE @ G).sum(axis=1))
            out[j + 1] = h
        return out

    _run_one(
        res, op, case, "numpy loop (closed form)", numpy_fn, lambda v: _agree(v, ref, 1e-12), quick
    )


OPS = [
    bench_support,
    bench_pontryagin,
    bench_minimal,
    bench_chebyshev,
    bench_vertices,
    bench_tighten,
]


# ------------------------------------------------------------------------------ reporting


def _fmt(sec: float | None) -> str:
    if sec is None:
        return "—"
    if sec < 1e-3:
        return f"{sec * 1e6:.1f} µs"
    if sec < 1.0:
        return f"{sec * 1e3:.2f} ms"
    return f"{sec:.2f} s"


def _version(mod: str) -> str:
    try:
        from importlib.metadata import version

        return version(mod)
    except Exception:  # noqa: BLE001 - an alternative failing in any way is reported, not fatal
        return "missing"


def machine() -> str:
    """The CPU model, core count, Python and library versions, in one line each."""
    model = platform.processor() or "unknown CPU"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    import os

    libs = ["numpy", "scipy", "pycddlib", "pypoman", "polytope", "pytope", "cvxopt", "clarabel"]
    vers = ", ".join(f"{m} {_version(m)}" for m in libs)
    return (
        f"- CPU: {model}, {os.cpu_count()} logical cores\n"
        f"- Python {platform.python_version()}, rempc {rempc.__version__}\n"
        f"- {vers}"
    )


def tables(results: list[Result]) -> str:
    """Markdown tables, one per operation: median, ratio to rempc (alt / rempc), agreement."""
    lines: list[str] = []
    ops = list(dict.fromkeys(r.op for r in results))
    for op in ops:
        rows = [r for r in results if r.op == op]
        lines += [
            f"### {op}",
            "",
            "| case | implementation | median | fastest | × rempc | agrees |",
            "|---|---|---|---|---|---|",
        ]
        for case in dict.fromkeys(r.case for r in rows):
            crs = [r for r in rows if r.case == case]
            base = next((r.seconds for r in crs if r.is_rempc and r.seconds), None)
            for r in crs:
                if r.seconds is None:
                    ratio = ""
                elif r.is_rempc:
                    ratio = "1" if r.seconds == base else f"{r.seconds / base:.2g}" if base else ""
                else:
                    ratio = f"{r.seconds / base:.3g}" if base else ""
                agree = r.agree or ("reference" if r.is_rempc and r.seconds == base else "")
                if r.seconds is None:
                    lines.append(f"| {case} | {r.impl} | {r.note} | | | |")
                    continue
                lines.append(
                    f"| {case} | {r.impl} | {_fmt(r.seconds)} | {_fmt(r.best)} | "
                    f"{ratio} | {agree} |"
                )
        lines.append("")
    return "\n".join(lines)


def verdicts(results: list[Result]) -> str:
    """Check the issue's aims: tighten < 5 µs (3-D, 20 rows, N = 16); minimal H-rep >= 5x
    faster than the fastest of cdd and polytope for m >= 50, no slower below."""
    out = []
    for r in results:
        if r.op.startswith("tighten") and r.impl == "rempc.tighten" and r.case == "3-D, 20 rows":
            ok = r.seconds is not None and r.seconds < 5e-6
            out.append(
                f"- tighten 20 facets, N = 16: median {_fmt(r.seconds)}, fastest "
                f"{_fmt(r.best)} (aim < 5 µs): {'met' if ok else 'NOT met'} (median)"
            )
    for case in dict.fromkeys(r.case for r in results if r.op == "minimal H-rep"):
        crs = [r for r in results if r.op == "minimal H-rep" and r.case == case]
        ours = next((r.seconds for r in crs if r.is_rempc), None)
        alts = [
            r.seconds
            for r in crs
            if (r.impl.startswith("cdd") or r.impl.startswith("polytope")) and r.seconds
        ]
        if ours is None or not alts:
            continue
        speedup = min(alts) / ours
        m = int(case.split(", ")[1].split()[0])
        need = 5.0 if m >= 50 else 1.0
        out.append(
            f"- minimal H-rep {case}: {speedup:.1f}× the fastest of cdd/polytope "
            f"(aim ≥ {need:g}×): {'met' if speedup >= need else 'NOT met'}"
        )
    return "\n".join(out)


def run(quick: bool = False, markdown: str | None = None, part: str = "all") -> int:
    """Run every operation on every case and print the tables; return 0.

    Parameters
    ----------
    quick : bool
        Two small cases and few repeats (a smoke run of the harness).
    markdown : str, optional
        Also write the report to this file.
    part : {"all", "operations", "invariant"}
        Everything, only the set operations and tightening, or only the invariant-set
        toolkit (``rempc.bench.invariant_sets``).

    Returns
    -------
    int
        0 (the process exit status).
    """
    from rempc.bench.invariant_sets import aims as invariant_aims
    from rempc.bench.invariant_sets import run_invariant

    results: list[Result] = []
    t0 = time.perf_counter()
    if part in ("all", "operations"):
        for case in _cases(quick):
            for op in OPS:
                op(case, results, quick)
            print(f"# done {case.label} ({time.perf_counter() - t0:.0f} s)", flush=True)
    if part in ("all", "invariant"):
        results += run_invariant(quick, _run_one, Result)
        print(f"# done invariant sets ({time.perf_counter() - t0:.0f} s)", flush=True)
    report = "\n".join(
        [
            "## Machine",
            "",
            machine(),
            "",
            "## Results",
            "",
            (
                "Median and fastest of repeated time.perf_counter runs (each repeat "
                "autoranged to >= 50 ms); × rempc = alternative median / rempc median."
            ),
            "",
            tables(results),
            "## Aims",
            "",
            verdicts(results),
            invariant_aims(results),
            "",
        ]
    )
    print(report)
    if markdown:
        with open(markdown, "w", encoding="utf-8") as fh:
            fh.write(report)
    return 0
