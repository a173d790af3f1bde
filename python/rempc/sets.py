"""Polytopes and zonotopes for robust MPC: the native set classes and their Python helpers.

:class:`Polytope` (``{x : H x <= h}``) and :class:`Zonotope` (``{c + G xi : |xi|_inf <= 1}``)
are immutable native values implemented in the Rust core (``rempc._core``). Vertex and facet
enumeration and plotting, which lean on scipy's qhull, pycddlib and matplotlib, are
implemented here and added to the native classes when this module is imported (``rempc``
imports it): ``Polytope.vertices``, ``Polytope.from_vertices``, ``Polytope.plot`` and
``Zonotope.plot``. The native module never calls back into Python.

Vertex enumeration (``backend``):

* ``"qhull"``: scipy's ``HalfspaceIntersection`` seeded with the Chebyshev centre, after the
  affine change of variables ``x = c + r y`` that gives the inscribed ball unit radius (so a
  box of half-width 1e-8 behaves like the unit box);
* ``"cdd"``: pycddlib's double-description method on the same normalised data;
* ``"auto"``: cdd when pycddlib is importable, else qhull.

Flat (lower-dimensional) polytopes are enumerated inside their affine hull, found from the
implicit equalities; 1-D polytopes are closed form.

Examples
--------
>>> import numpy as np, rempc
>>> P = rempc.Polytope.box([0.0, 0.0], [2.0, 1.0])
>>> W = rempc.Zonotope.box([-0.5, -0.25], [0.5, 0.25])
>>> (P - W).bounding_box()
(array([0.5 , 0.25]), array([1.5 , 0.75]))
>>> len(rempc.Polytope.from_vertices(P.vertices()).minimal().h)
4
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rempc._core import Polytope, Zonotope
from rempc._validate import integer
from rempc.errors import (
    ArgumentTypeError,
    DimensionError,
    EliminationTooLargeError,
    InvalidArgumentError,
    SolverError,
    UnboundedError,
)

__all__ = ["Polytope", "Zonotope", "cdd_available"]

_BACKENDS = ("auto", "qhull", "cdd")
# Relative tolerance for merging duplicate vertices / facets produced by qhull or cdd on the
# normalised problem (unit inscribed ball), and for deciding that a polytope is flat.
_MERGE_TOL = 1e-9


def cdd_available() -> bool:
    """Whether pycddlib (the ``cdd`` extra) can be imported.

    Returns
    -------
    bool

    Examples
    --------
    >>> isinstance(cdd_available(), bool)
    True
    """
    try:
        import cdd  # noqa: F401
    except ImportError:
        return False
    return True


def _resolve_backend(backend: str) -> str:
    if backend not in _BACKENDS:
        raise InvalidArgumentError(f"backend: expected one of {_BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "cdd" if cdd_available() else "qhull"
    if backend == "cdd" and not cdd_available():
        raise InvalidArgumentError("backend: 'cdd' requested but pycddlib is not installed")
    return backend


def _as_points(V: Any, what: str) -> np.ndarray:
    try:
        arr = np.asarray(V)
    except Exception as exc:  # ragged sequences and arbitrary objects
        raise DimensionError(
            f"{what}: expected a (k, n) real array, got {type(V).__name__}"
        ) from exc
    if arr.dtype.kind not in "biuf":
        raise DimensionError(f"{what}: expected a (k, n) real array, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise DimensionError(f"{what}: expected (k, n) with k >= 1, n >= 1, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        idx = int(np.flatnonzero(~np.isfinite(arr.ravel()))[0])
        raise DimensionError(f"{what} contains a non-finite entry at index {idx}")
    return arr


def _dedupe(X: np.ndarray, scale: float) -> np.ndarray:
    """Merge near-duplicate rows (equal on a grid of spacing 1e-8 * scale); sort rows
    lexicographically."""
    if len(X) <= 1:
        return X
    scale = max(scale, float(np.finfo(float).tiny))
    grid = np.round(X / (scale * 1e-8))
    order = np.lexsort(grid.T[::-1])
    g = grid[order]
    first = np.ones(len(g), dtype=bool)
    first[1:] = np.any(g[1:] != g[:-1], axis=1)
    return X[order[first]]


# --------------------------------------------------------------------- vertex enumeration


def _interval(H: np.ndarray, h: np.ndarray) -> tuple[float, float]:
    """Closed-form bounds of the 1-D polytope {x : H x <= h} (rows normalised to +-1)."""
    a = H[:, 0]
    pos, neg = a > 0, a < 0
    hi = float(np.min(h[pos] / a[pos])) if pos.any() else np.inf
    lo = float(np.max(h[neg] / a[neg])) if neg.any() else -np.inf
    return lo, hi


def _vertices_full(
    H: np.ndarray, h: np.ndarray, center: np.ndarray, radius: float, backend: str
) -> np.ndarray:
    """Vertices of a full-dimensional bounded polytope with inscribed ball (center, radius)."""
    # x = center + radius * y: the inscribed ball of {y : H y <= g} is the unit ball at 0.
    g = (h - H @ center) / radius
    if backend == "cdd":
        Y = _cdd_vertices(H, g)
    else:
        from scipy.spatial import HalfspaceIntersection

        hs = HalfspaceIntersection(np.hstack([H, -g[:, None]]), np.zeros(H.shape[1]))
        Y = hs.intersections
    return center + radius * Y


def _cdd_vertices(H: np.ndarray, g: np.ndarray) -> np.ndarray:
    import cdd

    mat = cdd.matrix_from_array(
        np.hstack([g[:, None], -H]).tolist(), rep_type=cdd.RepType.INEQUALITY
    )
    gens = np.array(cdd.copy_generators(cdd.polyhedron_from_matrix(mat)).array, dtype=float)
    if gens.size == 0:
        return np.empty((0, H.shape[1]))
    if np.any(gens[:, 0] == 0):
        raise UnboundedError("unbounded: cdd found a ray; the polytope has no vertex description")
    return gens[:, 1:] / gens[:, :1]


def _implicit_equalities(P: Polytope) -> np.ndarray:
    """Rows i with min_{x in P} H_i x = h_i (tight on all of P): the width of P along H_i is
    negligible against its largest width (scale free)."""
    H, h = P.H, P.h
    widths = h + P.support(-H)  # max - min of H_i x over P
    return np.flatnonzero(widths <= _MERGE_TOL * max(float(widths.max()), 0.0))


def _vertices_of(P: Polytope, backend: str) -> np.ndarray:
    n = P.dim
    H, h = P.H, P.h
    if n == 1:
        lo, hi = _interval(H, h)
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise UnboundedError("unbounded: vertices of an unbounded polytope")
        # Distinct unless equal to rounding (relative to the magnitude, not to 1: a segment
        # of length 1e-9 keeps both ends).
        if hi - lo > 8 * np.finfo(float).eps * max(abs(lo), abs(hi)):
            return np.array([[lo], [hi]])
        return np.array([[0.5 * (lo + hi)]])
    center, radius = P.chebyshev_center()  # raises EmptySetError with a certificate
    if not np.isfinite(radius) or not P.is_bounded():
        raise UnboundedError("unbounded: vertices of an unbounded polytope")
    # Full-dimensional unless the inscribed ball is negligible against the distances from its
    # centre to the facets (scale free: no LP, no absolute threshold).
    reach = float(np.max(h - H @ center))
    if reach <= 0.0:
        # every facet passes through the centre: a single point, whatever rounding-level
        # radius the Chebyshev LP reports (it gives 5.6e-17 for the point box at (1, 2))
        return center[None, :].copy()
    if radius > 0 and radius > _MERGE_TOL * reach:
        return _vertices_full(H, h, center, radius, backend)
    # Flat: enumerate inside the affine hull {x : H_E x = h_E}, x = center + N z.
    eq = _implicit_equalities(P)
    _, s, vt = np.linalg.svd(H[eq], full_matrices=True)
    rank = int(np.sum(s > 1e-9 * max(1.0, s.max()))) if len(s) else 0
    basis = vt[rank:].T  # (n, n - rank), orthonormal
    if basis.shape[1] == 0:
        return center[None, :].copy()
    keep = np.setdiff1d(np.arange(len(h)), eq)
    Hz = H[keep] @ basis
    hz = h[keep] - H[keep] @ center
    norms = np.linalg.norm(Hz, axis=1)
    ok = norms > 1e-12
    Pz = Polytope(Hz[ok], hz[ok])
    Z = _vertices_of(Pz, backend)
    return center + Z @ basis.T


def _vertices(self: Polytope, backend: str = "auto") -> np.ndarray:
    """The vertices of a bounded, non-empty P (vertex enumeration).

    pycddlib when importable (``"auto"``/``"cdd"``), else scipy's qhull
    (``HalfspaceIntersection`` from the Chebyshev centre, after shifting and scaling so
    that the ball has unit radius). Flat polytopes are enumerated inside their affine
    hull; 1-D is closed form.

    Parameters
    ----------
    backend : {"auto", "qhull", "cdd"}

    Returns
    -------
    ndarray, shape (k, n)
        Rows in lexicographic order.

    Raises
    ------
    EmptySetError
        P is empty.
    UnboundedError
        P is unbounded.

    Examples
    --------
    >>> import rempc
    >>> rempc.Polytope.box([0.0, 0.0], [1.0, 2.0]).vertices(backend="qhull")
    array([[0., 0.],
           [0., 2.],
           [1., 0.],
           [1., 2.]])
    """
    b = _resolve_backend(backend)
    V = _vertices_of(self, b)
    if len(V) <= 1:
        return V
    # Merge on a grid relative to the polytope's size (not to 1: scale invariance), but no
    # finer than the rounding of coordinates far from the origin.
    spread = float(np.abs(V - V.mean(axis=0)).max())
    return _dedupe(V, max(spread, 1e-6 * float(np.abs(V).max())))


# ---------------------------------------------------------------------- facet enumeration


def _hull_facets(V: np.ndarray, backend: str) -> tuple[np.ndarray, np.ndarray]:
    """Facets (H, h) of conv(V) for full-dimensional V (rows of H unnormalised)."""
    if backend == "cdd":
        import cdd

        gen = np.hstack([np.ones((len(V), 1)), V])
        mat = cdd.matrix_from_array(gen.tolist(), rep_type=cdd.RepType.GENERATOR)
        ineq = cdd.copy_inequalities(cdd.polyhedron_from_matrix(mat))
        arr = np.array(ineq.array, dtype=float).reshape(-1, V.shape[1] + 1)
        rows = [arr]
        if ineq.lin_set:
            rows.append(-arr[sorted(ineq.lin_set)])
        arr = np.vstack(rows)
        return -arr[:, 1:], arr[:, 0]
    from scipy.spatial import ConvexHull

    eqs = ConvexHull(V).equations  # normal @ x + offset <= 0, normals of unit length
    eqs = _dedupe(eqs, 1.0)
    return eqs[:, :-1], -eqs[:, -1]


def _from_vertices(V: Any, backend: str = "auto") -> Polytope:
    """The convex hull of the rows of ``V`` as an H-polytope (facet enumeration).

    Uses pycddlib when importable (``backend="auto"`` or ``"cdd"``), else scipy's qhull
    (``"qhull"``). Point sets that span a lower-dimensional affine hull give the hull's
    facets plus pairs of opposite rows for its equalities; 1-D is closed form.

    Parameters
    ----------
    V : array_like, shape (k, n)
        Points, ``k >= 1``.
    backend : {"auto", "qhull", "cdd"}

    Returns
    -------
    Polytope

    Raises
    ------
    DimensionError
        ``V`` is not a finite (k, n) array with k >= 1.
    InvalidArgumentError
        Unknown backend, or ``"cdd"`` requested but not installed.

    Examples
    --------
    >>> import rempc
    >>> T = rempc.Polytope.from_vertices([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> T.n_facets
    3
    >>> T.contains([[0.2, 0.2], [1.0, 1.0]]).tolist()
    [True, False]
    """
    b = _resolve_backend(backend)
    X = _as_points(V, "V")
    _k, n = X.shape
    mean = X.mean(axis=0)
    D = X - mean
    scale = float(np.abs(D).max())
    if n == 1 or scale == 0.0:
        lo, hi = X.min(axis=0), X.max(axis=0)
        return Polytope.box(lo, hi)
    D = D / scale  # unit spread: tolerances below are relative
    # Vᵀ complete (n × n) whatever k; not U, which full_matrices would make k × k
    _, s, vt = np.linalg.svd(D, full_matrices=len(D) < D.shape[1])
    rank = int(np.sum(s > 1e-10 * s.max()))
    U = vt[:rank].T  # (n, rank) basis of the affine hull's direction space
    Nn = vt[rank:].T  # (n, n - rank) normals of the hull's equalities
    Z = D @ U
    if rank == 1:
        z = Z[:, 0]
        Hz, hz = np.array([[1.0], [-1.0]]), np.array([z.max(), -z.min()])
    else:
        Hz, hz = _hull_facets(Z, b)
    # Rows in x: a^T U^T (x - mean) / scale <= b   and   Nn^T (x - mean) = 0.
    Hx = Hz @ U.T
    hx = hz * scale + Hx @ mean
    if Nn.shape[1]:
        He = Nn.T
        he = He @ mean
        Hx = np.vstack([Hx, He, -He])
        hx = np.concatenate([hx, he, -he])
    return Polytope(Hx, hx)


# ------------------------------------------------------------------------------- plotting


def _plot(
    self: Polytope | Zonotope, ax: Any = None, dims: tuple[int, ...] = (0, 1), **kwargs: Any
) -> Any:
    """Draw the projection of the set onto two coordinates as a filled polygon, or onto three
    as a shaded solid on matplotlib's 3-D axes (matplotlib, imported only here; a zonotope's
    projection is exact, a polytope's is the core's ``project``).

    Parameters
    ----------
    ax : matplotlib Axes, optional
        Current axes by default; for three ``dims`` a 3-D axes
        (``fig.add_subplot(projection="3d")``), created when ``ax`` is omitted.
    dims : (int, int) or (int, int, int)
        Coordinates to project onto.
    **kwargs
        Passed to ``matplotlib.patches.Polygon`` or to ``Poly3DCollection``
        (e.g. ``facecolor``, ``alpha``).

    Returns
    -------
    matplotlib.patches.Polygon or mpl_toolkits.mplot3d.art3d.Poly3DCollection

    Raises
    ------
    InvalidArgumentError
        ``dims`` are not two or three distinct coordinates of the set, or ``ax`` is not a
        3-D axes for three ``dims``.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt, rempc
    >>> fig = plt.figure()
    >>> ax = fig.add_subplot(projection="3d")
    >>> art = rempc.Polytope.box([0.0, 0.0, 0.0], [1.0, 2.0, 3.0]).plot(ax, dims=(0, 1, 2))
    >>> type(art).__name__
    'Poly3DCollection'
    >>> plt.close(fig)
    """
    S = self
    if isinstance(dims, (str, bytes)) or not hasattr(dims, "__iter__"):
        raise ArgumentTypeError(f"dims: expected two or three ints, got {dims!r}")
    dims = tuple(integer(f"dims[{i}]", d, maximum=S.dim - 1) for i, d in enumerate(dims))
    if len(dims) not in (2, 3) or len(set(dims)) != len(dims):
        raise InvalidArgumentError(
            f"dims: expected two or three distinct indices below {S.dim}, got {dims}"
        )
    k = len(dims)
    proj = np.zeros((k, S.dim))
    for r, d in enumerate(dims):
        proj[r, d] = 1.0
    if isinstance(S, Zonotope):
        V = (proj @ S).to_polytope().vertices(backend="qhull")
    elif S.dim == k:
        V = S.vertices(backend="qhull")[:, list(dims)]
    else:
        V = S.project(list(dims)).vertices(backend="qhull")
    kwargs.setdefault("alpha", 0.4)
    if k == 3:
        return _plot3(V, ax, **kwargs)
    import matplotlib.patches as mpatches

    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.gca()
    if len(V) >= 3:
        from scipy.spatial import ConvexHull, QhullError

        try:
            V = V[ConvexHull(V).vertices]
        except QhullError:  # flat projection (a segment): drawn as a degenerate polygon
            V = V[np.lexsort(V.T[::-1])]
    patch = mpatches.Polygon(V, closed=True, **kwargs)
    ax.add_patch(patch)
    ax.update_datalim(V)
    ax.autoscale_view()
    return patch


def _plot3(V: np.ndarray, ax: Any, **kwargs: Any) -> Any:
    """The convex hull of the 3-D points ``V`` as a Poly3DCollection on ``ax``."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from scipy.spatial import ConvexHull, QhullError

    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.figure().add_subplot(projection="3d")
    if not hasattr(ax, "add_collection3d"):
        raise InvalidArgumentError(
            "ax: three dims need a 3-D axes (fig.add_subplot(projection='3d'))"
        )
    try:
        faces = [V[s] for s in ConvexHull(V).simplices]
    except QhullError:  # a flat set: its points as one polygon (or a segment)
        faces = [V]
    kwargs.setdefault("edgecolor", "none")
    coll = Poly3DCollection(faces, **kwargs)
    ax.add_collection3d(coll)
    lo, hi = V.min(axis=0), V.max(axis=0)
    pad = 0.05 * np.maximum(hi - lo, 1e-12 * np.maximum(np.abs(hi), 1.0))
    ax.auto_scale_xyz(
        *[(lo[i] - pad[i], hi[i] + pad[i]) for i in range(3)], had_data=len(ax.collections) > 1
    )
    return coll


# ------------------------------------------------------------------------ projection

_native_project = Polytope.project
_PROJECTION_METHODS = ("auto", "fourier-motzkin", "support-walk", "vertex")


def _project(self: Polytope, dims: Any, method: Any = None) -> Polytope:
    """The projection ``{x[dims] : x in P}`` onto the coordinates ``dims`` (in that order),
    irredundant.

    Parameters
    ----------
    dims : sequence of int
        Distinct coordinates of P.
    method : {"auto", "fourier-motzkin", "support-walk", "vertex"}, optional
        Fourier–Motzkin elimination (native; Chernikov's rules on the histories of the rows,
        redundancy removal once at the end); the
        support-function walk (native; bounded P, two coordinates; one LP per facet and
        vertex); the vertex route (bounded P: its vertices by qhull, projected, their hull
        made minimal and certified by :func:`rempc.certify.projection`). ``"auto"`` (the
        default, also for ``None``) walks for bounded 2-D projections and eliminates
        otherwise; where the elimination refuses by its row bound (a facet-rich source, e.g.
        4-D with 200 facets onto 3-D, refused at the first step) it takes
        the vertex route instead, so ``"auto"`` raises only if that route cannot answer.
        The vertex route is the faster one only where the projection has hundreds of
        facets (6-D sources of 60 and 120 rows in general position onto 3-D, 257 and 499
        facets: 1.4× and 2.6×, docs/benchmarks.md); pass ``"vertex"`` there.

    Returns
    -------
    Polytope

    Raises
    ------
    InvalidArgumentError
        Bad ``dims`` or ``method`` (an ``ArgumentTypeError`` for a wrong type).
    UnboundedError
        ``"support-walk"`` or ``"vertex"`` on an unbounded P.
    EliminationTooLargeError
        ``"fourier-motzkin"`` past its row bound (``"auto"`` on an unbounded P there); a
        :class:`~rempc.SolverError`.
    SolverError
        An LP failure, or a vertex-route result whose certificate fails.

    Examples
    --------
    >>> import rempc
    >>> P = rempc.Polytope([[1.0, 1.0, 1.0], [-1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]],
    ...                    [1.0, 0.0, 0.0, 0.0])
    >>> Q = P.project([0, 2])
    >>> Q.n_facets, Q.contains([[0.5, 0.5], [0.6, 0.6]]).tolist()
    (3, [True, False])
    >>> P.project([0, 2], method="vertex").n_facets
    3
    """
    name = method if isinstance(method, str) else None  # other types: the native's error
    if name is not None and name not in _PROJECTION_METHODS:
        raise InvalidArgumentError(f"method: expected one of {_PROJECTION_METHODS}, got {name!r}")
    if name == "vertex":
        return _vertex_route(self, _checked_dims(dims, self.dim))
    try:
        return _native_project(self, dims, method)
    except EliminationTooLargeError:
        if not (method is None or name == "auto") or not self.is_bounded():
            raise
        return _vertex_route(self, _checked_dims(dims, self.dim))


_native_image = Polytope.image


def _certified(cert: Any, what: str, k: int) -> None:
    """Raise :class:`~rempc.SolverError` unless the vertex route's answer (the hull of ``k``
    points) passes its certificate ``cert``."""
    if not cert.holds():
        raise SolverError(
            f"{what} by the vertex route: the hull of {k} points fails its certificate "
            f"(worst residual {cert.worst:.1e})"
        )


def _image(self: Polytope, M: Any) -> Polytope:
    """``{M x : x in P}`` for any matrix ``M`` of shape (k, n) (``M @ P`` is an alias):
    closed form for a square invertible ``M``, by projection otherwise (a singular or
    non-square map; a flat image carries equality pairs). Where that projection refuses by
    Fourier–Motzkin's row bound (a facet-rich source, see :meth:`Polytope.project`), a
    bounded P takes the vertex route: its vertices mapped by ``M``, hulled, made minimal
    and certified by :func:`rempc.certify.image`.

    Parameters
    ----------
    M : array_like, shape (k, n)

    Returns
    -------
    Polytope

    Raises
    ------
    DimensionError
        ``M`` does not have n columns.
    SolverError
        An LP failure, Fourier–Motzkin's refusal for an unbounded P, or a vertex-route
        result whose certificate fails.

    Examples
    --------
    >>> import numpy as np, rempc
    >>> (np.diag([2.0, 3.0]) @ rempc.Polytope.box([1.0, 1.0], [2.0, 2.0])).bounding_box()
    (array([2., 3.]), array([4., 6.]))
    >>> rempc.Polytope.box([0.0, 0.0], [1.0, 2.0]).image([[1.0, 1.0]]).bounding_box()
    (array([0.]), array([3.]))
    """
    try:
        return _native_image(self, M)
    except EliminationTooLargeError:
        if not self.is_bounded():
            raise
    from rempc import certify

    Mm = np.asarray(M, dtype=float)
    V = self.vertices(backend="qhull") @ Mm.T
    R = Polytope.from_vertices(V, backend="qhull").minimal()
    _certified(certify.image(self, Mm, R), "image", len(V))
    return R


def _rmatmul(self: Polytope, M: Any) -> Any:
    """``M @ P``: :meth:`Polytope.image`."""
    if isinstance(M, (Polytope, Zonotope)):
        return NotImplemented
    return _image(self, M)


def _checked_dims(dims: Any, n: int) -> list[int]:
    """``dims`` as a list of distinct indices below ``n`` (the native rules)."""
    if isinstance(dims, (str, bytes)) or not hasattr(dims, "__iter__"):
        raise ArgumentTypeError(f"dims: expected a sequence of integers, got {dims!r}")
    keep = [integer(f"dims[{k}]", d, maximum=max(n - 1, 0)) for k, d in enumerate(dims)]
    if not keep or len(set(keep)) != len(keep):
        raise InvalidArgumentError(
            f"dims: expected distinct indices below {n}, at least one, got {keep}"
        )
    return keep


def _vertex_route(P: Polytope, keep: list[int]) -> Polytope:
    """The projection of bounded ``P`` onto ``keep`` through its vertices, certified."""
    from rempc import certify

    if P.is_empty():
        return _native_project(P, keep)
    if not P.is_bounded():
        raise UnboundedError("projection by the vertex route: P is unbounded")
    V = P.vertices(backend="qhull")[:, keep]
    R = Polytope.from_vertices(V, backend="qhull").minimal()
    _certified(
        certify.projection(P, keep, R),
        f"projection onto {len(keep)} of {P.dim} coordinates",
        len(V),
    )
    return R


# ----------------------------------------------------------------------- Minkowski sums

_native_minkowski_sum = Polytope.minkowski_sum
# The vertex route of a sum: up to this dimension (in 6-D a facet-rich sum has tens of
# thousands of facets and qhull takes minutes on its vertex sums, docs/benchmarks.md), and up
# to this many points handed to qhull at once.
_SUM_VERTEX_MAX_DIM = 4
_SUM_VERTEX_MAX_POINTS = 50_000


def _minkowski_sum(self: Polytope, Q: Any) -> Polytope:
    """The Minkowski sum ``P ⊕ Q = {p + q : p in P, q in Q}`` of this polytope and a
    polytope or zonotope ``Q`` (``P + Q`` and ``Q + P`` are aliases), irredundant.

    Exact, on the H-representations (the Rust core): in the plane, polygon edges in closed
    form; otherwise the projection of the lifted polytope
    ``{(x, y) : H_P (x - y) <= h_P, H_Q y <= h_Q}`` by Fourier–Motzkin with redundancy
    removal, a zonotope ``Q`` (a box is one) as parallelotopes of ``n`` of its generators
    (rows in closed form), its last fewer than ``n`` generators one segment at a time.
    Where an elimination would exceed Fourier–Motzkin's row bound (facet-rich operands: the
    sum has hundreds of facets or more), bounded operands of dimension at most 4 take the
    vertex route: the vertices of ``P`` (qhull) plus those of ``Q`` (for a zonotope one
    generator at a time), at most 50,000 points hulled at once, made minimal and certified
    by :func:`rempc.certify.minkowski_sum`. Beyond that the refusal stands.

    Parameters
    ----------
    Q : Polytope or Zonotope
        Of the same dimension.

    Returns
    -------
    Polytope

    Raises
    ------
    DimensionError
        The dimensions differ.
    EliminationTooLargeError
        Fourier–Motzkin's refusal where the vertex route cannot answer either (an unbounded
        operand, dimension above 4, or more than 50,000 candidate points).
    SolverError
        An LP failure, or a vertex-route result whose certificate fails.

    Examples
    --------
    >>> import rempc
    >>> P = rempc.Polytope.box([0.0, 0.0], [1.0, 1.0])
    >>> (P + rempc.Zonotope.box([-0.5, -0.5], [0.5, 0.5])).bounding_box()
    (array([-0.5, -0.5]), array([1.5, 1.5]))
    """
    try:
        return _native_minkowski_sum(self, Q)
    except EliminationTooLargeError as refusal:
        bounded = self.is_bounded() and (not isinstance(Q, Polytope) or Q.is_bounded())
        R = _vertex_sum(self, Q) if bounded and self.dim <= _SUM_VERTEX_MAX_DIM else None
        if R is None:
            raise refusal from None
        return R


def _add(self: Polytope, value: Any, /) -> Any:
    """``P + Q``, and ``Q + P`` for a zonotope ``Q`` (the sum commutes):
    :meth:`Polytope.minkowski_sum`."""
    if isinstance(value, (Polytope, Zonotope)):
        return _minkowski_sum(self, value)
    return NotImplemented


def _hull_points(X: np.ndarray) -> np.ndarray | None:
    """The points of ``X`` that are vertices of its hull (all of ``X`` if the hull is flat),
    or None if ``X`` has more points than the vertex route hulls at once."""
    from scipy.spatial import ConvexHull, QhullError

    if len(X) > _SUM_VERTEX_MAX_POINTS:
        return None
    try:
        return X[ConvexHull(X).vertices]
    except QhullError:  # flat: Polytope.from_vertices works in the affine hull
        return X


def _vertex_sum(P: Polytope, Q: Polytope | Zonotope) -> Polytope | None:
    """``P ⊕ Q`` of bounded operands through their vertices, certified; None where that
    needs more points than :data:`_SUM_VERTEX_MAX_POINTS` at once."""
    from rempc import certify

    V = P.vertices(backend="qhull")
    X: np.ndarray | None
    if isinstance(Q, Zonotope):
        X = V + Q.center
        for g in Q.generators.T:
            if np.any(g != 0.0):
                X = _hull_points(np.vstack([X - g, X + g]))
                if X is None:
                    return None
    else:
        VQ = Q.vertices(backend="qhull")
        per = max(1, (_SUM_VERTEX_MAX_POINTS // 2) // len(V))
        X = np.empty((0, P.dim))
        for k in range(0, len(VQ), per):
            sums = (V[:, None, :] + VQ[None, k : k + per, :]).reshape(-1, P.dim)
            X = _hull_points(np.vstack([X, sums]))
            if X is None:
                return None
    R = Polytope.from_vertices(X, backend="qhull").minimal()
    _certified(certify.minkowski_sum(P, Q, R), "Minkowski sum", len(X))
    return R


# ------------------------------------------------------------- the native classes' methods


def _install() -> None:
    """Add the methods implemented here to the native classes (their public names)."""
    methods: tuple[tuple[type, str, Any], ...] = (
        (Polytope, "vertices", _vertices),
        (Polytope, "from_vertices", staticmethod(_from_vertices)),
        (Polytope, "plot", _plot),
        (Polytope, "project", _project),
        (Polytope, "image", _image),
        (Polytope, "__rmatmul__", _rmatmul),
        (Polytope, "minkowski_sum", _minkowski_sum),
        (Polytope, "__add__", _add),
        (Polytope, "__radd__", _add),
        (Zonotope, "plot", _plot),
    )
    for cls, name, attr in methods:
        setattr(cls, name, attr)


_install()
