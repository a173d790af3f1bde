//! `rempc._core.Polytope`: the H-polytope binding. Vertex and facet enumeration and plotting
//! (qhull, pycddlib, matplotlib) are Python's: `rempc.sets` adds `vertices`,
//! `from_vertices` and `plot` to this class.

use nalgebra::{DMatrix, DVector};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

use rempc_core::sets::Polytope;

use crate::convert::{
    batch_arg, choice_arg, indices_arg, matrix_arg, matrix_out, polytope_arg, real_arg, set_arg,
    vector_arg, vector_out, Arr1, Arr2, BoxOut,
};
use crate::errors::core;
use crate::zonotope::PyZonotope;

/// The H-polytope ``{x : H x <= h}``, an immutable value.
///
/// Rows are stored normalised to unit 2-norm (``h`` scaled alike). A zero row is dropped
/// when ``0 <= h_i`` and otherwise makes the polytope empty (``is_empty()`` is then true).
/// Every tolerance is relative to the magnitude of the terms compared, never absolute, so a
/// box of half-width 1e-8 behaves like the unit box; see ``rempc-core``'s
/// ``Tolerances``.
///
/// Parameters
/// ----------
/// H : array_like, shape (m, n)
///     Facet normals.
/// h : array_like, shape (m,)
///     Facet offsets.
///
/// Raises
/// ------
/// DimensionError
///     Wrong shapes, non-real dtype or non-finite entries.
///
/// Examples
/// --------
/// >>> import numpy as np, rempc
/// >>> P = rempc.Polytope([[2.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]], [4.0, 1.0, 0.0, 0.0])
/// >>> P.dim, P.n_facets
/// (2, 4)
/// >>> P.h
/// array([2., 1., 0., 0.])
/// >>> float(P.support(np.array([1.0, 1.0])))
/// 3.0
#[pyclass(frozen, module = "rempc._core", name = "Polytope")]
pub struct PyPolytope {
    pub(crate) inner: Polytope,
}

impl PyPolytope {
    pub(crate) fn wrap(inner: Polytope) -> Self {
        PyPolytope { inner }
    }
}

#[pymethods]
impl PyPolytope {
    /// Numpy defers ``ndarray @ Polytope`` to ``Polytope.__rmatmul__``.
    #[classattr]
    fn __array_ufunc__(py: Python<'_>) -> Py<PyAny> {
        py.None()
    }

    #[new]
    #[allow(non_snake_case)]
    #[pyo3(signature = (H, h))]
    fn new_py(H: &Bound<'_, PyAny>, h: &Bound<'_, PyAny>) -> PyResult<Self> {
        let hm = matrix_arg(H, "H", "(m, n)")?;
        let hv = vector_arg(h, "h", "(m,)")?;
        Ok(Self::wrap(core(Polytope::new(hm, hv))?))
    }

    /// The axis-aligned box ``{x : lo <= x <= hi}``.
    ///
    /// Parameters
    /// ----------
    /// lo, hi : array_like, shape (n,)
    ///     Bounds, ``lo <= hi``.
    ///
    /// Returns
    /// -------
    /// Polytope
    ///     ``2 n`` facets: ``+e_i`` rows then ``-e_i`` rows.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Shapes differ or entries are not finite.
    /// InvalidArgumentError
    ///     ``lo > hi`` somewhere.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> B = rempc.Polytope.box([0.0, -1.0], [2.0, 1.0])
    /// >>> B.bounding_box()
    /// (array([ 0., -1.]), array([2., 1.]))
    #[staticmethod]
    #[pyo3(name = "box")]
    fn box_py(lo: &Bound<'_, PyAny>, hi: &Bound<'_, PyAny>) -> PyResult<Self> {
        let lo = vector_arg(lo, "lo", "(n,)")?;
        let hi = vector_arg(hi, "hi", "(n,)")?;
        Ok(Self::wrap(core(Polytope::from_box(&lo, &hi))?))
    }

    /// Facet normals, shape (m, n), rows of unit 2-norm (a copy).
    #[getter(H)]
    fn normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, self.inner.normals())
    }

    /// Facet offsets, shape (m,) (a copy).
    #[getter(h)]
    fn offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.offsets())
    }

    /// Dimension n of the ambient space.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// Number m of rows (facets, not necessarily irredundant: see ``minimal()``).
    #[getter]
    fn n_facets(&self) -> usize {
        self.inner.n_facets()
    }

    /// Support function ``h_P(a) = max {a @ x : x in P}``, batched.
    ///
    /// Solved as an LP and polished to the exact value at the optimal vertex.
    ///
    /// Parameters
    /// ----------
    /// directions : array_like, shape (k, n) or (n,)
    /// return_maximizer : bool
    ///     Also return the maximisers.
    ///
    /// Returns
    /// -------
    /// values : ndarray, shape (k,), or float for a single direction
    ///     ``+inf`` where P is unbounded, ``-inf`` everywhere if P is empty.
    /// maximizers : ndarray, shape (k, n), or shape (n,) or None for a single direction
    ///     Only with ``return_maximizer``; rows of NaN (or None) where no maximiser exists.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Directions of the wrong width or non-finite.
    /// SolverError
    ///     The LP solver failed.
    ///
    /// Examples
    /// --------
    /// >>> import numpy as np, rempc
    /// >>> B = rempc.Polytope.box([-1.0, -2.0], [1.0, 2.0])
    /// >>> B.support(np.array([[1.0, 0.0], [1.0, 1.0]]))
    /// array([1., 3.])
    /// >>> value, x = B.support(np.array([1.0, 1.0]), return_maximizer=True)
    /// >>> value, x
    /// (3.0, array([1., 2.]))
    #[pyo3(signature = (directions, return_maximizer = false))]
    fn support(
        &self,
        py: Python<'_>,
        directions: &Bound<'_, PyAny>,
        return_maximizer: bool,
    ) -> PyResult<Py<PyAny>> {
        let (dirs, single) = batch_arg(directions, "directions", self.inner.dim())?;
        let p = &self.inner;
        if !return_maximizer {
            let vals = core(py.detach(|| p.support(&dirs)))?;
            return Ok(if single {
                vals[0].into_pyobject(py)?.into_any().unbind()
            } else {
                vector_out(py, &vals).into_any().unbind()
            });
        }
        let n = p.dim();
        let rows: Vec<DVector<f64>> = (0..dirs.nrows()).map(|i| dirs.row(i).transpose()).collect();
        let res: Vec<(f64, Option<DVector<f64>>)> =
            core(py.detach(|| rows.iter().map(|a| p.support_with_maximizer(a)).collect()))?;
        if single {
            let (v, x) = &res[0];
            let x = x.as_ref().map(|x| vector_out(py, x));
            return Ok((*v, x).into_pyobject(py)?.into_any().unbind());
        }
        let vals = DVector::from_iterator(res.len(), res.iter().map(|r| r.0));
        let xs = DMatrix::from_fn(res.len(), n, |i, j| {
            res[i].1.as_ref().map_or(f64::NAN, |x| x[j])
        });
        Ok((vector_out(py, &vals), matrix_out(py, &xs))
            .into_pyobject(py)?
            .into_any()
            .unbind())
    }

    /// ``(h_P(a), x*)`` for one direction ``a`` of shape (n,); ``x*`` is None when P is
    /// empty or unbounded in that direction.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``direction`` has the wrong shape or non-finite entries.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Polytope.box([0.0], [2.0]).support_with_maximizer([-1.0])
    /// (-0.0, array([0.]))
    fn support_with_maximizer<'py>(
        &self,
        py: Python<'py>,
        direction: &Bound<'py, PyAny>,
    ) -> PyResult<(f64, Option<Bound<'py, PyArray1<f64>>>)> {
        let a = vector_arg(direction, "direction", &format!("({},)", self.inner.dim()))?;
        let p = &self.inner;
        let (v, x) = core(py.detach(|| p.support_with_maximizer(&a)))?;
        Ok((v, x.map(|x| vector_out(py, &x))))
    }

    /// ``P ⊖ Q = {z : z + q in P for all q in Q}``, exact: ``h_i - h_Q(H_i)`` per facet,
    /// also when ``0`` is not in ``Q``. ``P - Q`` is an alias.
    ///
    /// Parameters
    /// ----------
    /// Q : Polytope or Zonotope
    ///
    /// Returns
    /// -------
    /// Polytope
    ///     Same normals as P; possibly empty (check ``is_empty()``).
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Dimensions differ.
    /// UnboundedError
    ///     Q is unbounded along a normal of P.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> P = rempc.Polytope.box([0.0], [2.0])
    /// >>> Q = rempc.Polytope.box([1.0], [1.0])
    /// >>> (P - Q).bounding_box()
    /// (array([-1.]), array([1.]))
    #[allow(non_snake_case)]
    fn pontryagin_difference(&self, py: Python<'_>, Q: &Bound<'_, PyAny>) -> PyResult<Self> {
        let q = set_arg(Q, "Q")?;
        let p = &self.inner;
        Ok(Self::wrap(core(py.detach(|| p.pontryagin_difference(&q)))?))
    }

    fn __sub__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        if other.cast::<PyPolytope>().is_err() && other.cast::<PyZonotope>().is_err() {
            return Ok(py.NotImplemented());
        }
        Ok(self
            .pontryagin_difference(py, other)?
            .into_pyobject(py)?
            .into_any()
            .unbind())
    }

    /// ``P ∩ Q`` (rows stacked, not reduced: see ``minimal()``). ``P & Q`` is an alias.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Dimensions differ.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> I = rempc.Polytope.box([0.0], [2.0]).intersect(rempc.Polytope.box([1.0], [3.0]))
    /// >>> I.n_facets, I.bounding_box()
    /// (4, (array([1.]), array([2.])))
    fn intersect(&self, other: &Bound<'_, PyAny>) -> PyResult<Self> {
        let q = polytope_arg(other, "other")?;
        Ok(Self::wrap(core(self.inner.intersect(q))?))
    }

    fn __and__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        if other.cast::<PyPolytope>().is_err() {
            return Ok(py.NotImplemented());
        }
        Ok(self
            .intersect(other)?
            .into_pyobject(py)?
            .into_any()
            .unbind())
    }

    /// ``{x : M x + t in P}``, i.e. rows ``H M`` and offsets ``h - H t``.
    ///
    /// Parameters
    /// ----------
    /// M : array_like, shape (n, k)
    /// t : array_like, shape (n,), optional
    ///     Zero by default.
    ///
    /// Returns
    /// -------
    /// Polytope
    ///     In R^k.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Shapes do not match P.
    ///
    /// Examples
    /// --------
    /// >>> import numpy as np, rempc
    /// >>> P = rempc.Polytope.box([-1.0], [1.0])
    /// >>> P.preimage(np.array([[2.0]]), np.array([1.0])).bounding_box()
    /// (array([-1.]), array([0.]))
    #[allow(non_snake_case)]
    #[pyo3(signature = (M, t = None))]
    fn preimage(&self, M: &Bound<'_, PyAny>, t: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let n = self.inner.dim();
        let m = matrix_arg(M, "M", &format!("({n}, k)"))?;
        let t = match t {
            Some(t) if !t.is_none() => vector_arg(t, "t", &format!("({n},)"))?,
            _ => DVector::zeros(n),
        };
        Ok(Self::wrap(core(self.inner.preimage(&m, &t))?))
    }

    /// ``{M x : x in P}`` for any matrix ``M`` of shape (k, n) (``M @ P`` is an alias):
    /// closed form for a square invertible ``M``, by projection otherwise (a singular or
    /// non-square map; a flat image carries equality pairs).
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``M`` does not have n columns.
    ///
    /// Examples
    /// --------
    /// >>> import numpy as np, rempc
    /// >>> (np.diag([2.0, 3.0]) @ rempc.Polytope.box([1.0, 1.0], [2.0, 2.0])).bounding_box()
    /// (array([2., 3.]), array([4., 6.]))
    /// >>> rempc.Polytope.box([0.0, 0.0], [1.0, 2.0]).image([[1.0, 1.0]]).bounding_box()
    /// (array([0.]), array([3.]))
    #[allow(non_snake_case)]
    fn image(&self, py: Python<'_>, M: &Bound<'_, PyAny>) -> PyResult<Self> {
        let n = self.inner.dim();
        let m = matrix_arg(M, "M", &format!("(k, {n})"))?;
        let p = &self.inner;
        Ok(Self::wrap(core(py.detach(|| p.image(&m)))?))
    }

    /// The projection ``{x[dims] : x in P}`` onto the coordinates ``dims`` (in that order),
    /// irredundant.
    ///
    /// Parameters
    /// ----------
    /// dims : sequence of int
    ///     Distinct coordinates of P.
    /// method : {"auto", "fourier-motzkin", "support-walk"}, optional
    ///     Fourier–Motzkin elimination with redundancy removal after every step, or the
    ///     support-function walk (bounded P, two coordinates; one LP per facet and vertex).
    ///     ``"auto"`` (the default, also for ``None``) walks for bounded 2-D projections,
    ///     eliminates otherwise. (``rempc.sets`` replaces this method by one that adds
    ///     ``"vertex"`` and, for ``"auto"``, that route past Fourier–Motzkin's row bound.)
    ///
    /// Returns
    /// -------
    /// Polytope
    ///
    /// Raises
    /// ------
    /// InvalidArgumentError
    ///     Bad ``dims`` or ``method`` (an ``ArgumentTypeError`` for a wrong type).
    /// UnboundedError
    ///     ``"support-walk"`` on an unbounded P.
    /// SolverError
    ///     An LP failure, or an elimination step past Fourier–Motzkin's row bound
    ///     ("row bound exceeded …").
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> P = rempc.Polytope([[1.0, 1.0, 1.0], [-1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]],
    /// ...                    [1.0, 0.0, 0.0, 0.0])
    /// >>> Q = P.project([0, 2])
    /// >>> Q.n_facets, Q.contains([[0.5, 0.5], [0.6, 0.6]]).tolist()
    /// (3, [True, False])
    #[pyo3(signature = (dims, method = None))]
    fn project(
        &self,
        py: Python<'_>,
        dims: &Bound<'_, PyAny>,
        method: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        use rempc_core::sets::ProjectionMethod as M;
        let dims = indices_arg(dims, "dims")?;
        let m = match method {
            None => M::Auto,
            Some(m) => match choice_arg(m, "method", &["auto", "fourier-motzkin", "support-walk"])?
            {
                0 => M::Auto,
                1 => M::FourierMotzkin,
                _ => M::SupportWalk,
            },
        };
        let p = &self.inner;
        Ok(Self::wrap(core(py.detach(|| p.project_with(&dims, m)))?))
    }

    /// The Minkowski sum ``P ⊕ Q = {p + q}``, exact and irredundant: a polytope ``Q`` by
    /// projecting the lifted polytope, a zonotope (or box) ``Q`` the same way as
    /// parallelotopes of ``n`` of its generators, the last fewer than ``n`` one segment at a
    /// time (the planar closed form in 2-D). ``P + Q`` is an alias.
    ///
    /// Parameters
    /// ----------
    /// Q : Polytope or Zonotope
    ///
    /// Returns
    /// -------
    /// Polytope
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Dimensions differ.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> S = rempc.Polytope.box([0.0, 0.0], [1.0, 1.0]).minkowski_sum(
    /// ...     rempc.Zonotope([0.0, 0.0], [[1.0], [1.0]]))
    /// >>> S.n_facets, float(S.support([1.0, 1.0]))
    /// (6, 4.0)
    #[allow(non_snake_case)]
    fn minkowski_sum(&self, py: Python<'_>, Q: &Bound<'_, PyAny>) -> PyResult<Self> {
        let q = set_arg(Q, "Q")?;
        let p = &self.inner;
        Ok(Self::wrap(core(py.detach(|| p.minkowski_sum_set(q)))?))
    }

    fn __add__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        if other.cast::<PyPolytope>().is_err() && other.cast::<PyZonotope>().is_err() {
            return Ok(py.NotImplemented());
        }
        Ok(self
            .minkowski_sum(py, other)?
            .into_pyobject(py)?
            .into_any()
            .unbind())
    }

    /// The convex hull of bounded polytopes and/or point sets as an irredundant
    /// H-polytope, without vertex enumeration (projection of the lifted perspective
    /// formulation; the support-function walk in 2-D; Andrew's monotone chain for planar
    /// points). Empty polytopes are ignored; a flat hull carries equality pairs.
    ///
    /// Parameters
    /// ----------
    /// parts : sequence of Polytope or array_like of shape (k, n)
    ///     Polytopes, point arrays (rows are points), or a mix.
    ///
    /// Returns
    /// -------
    /// Polytope
    ///
    /// Raises
    /// ------
    /// InvalidArgumentError
    ///     No parts.
    /// DimensionError
    ///     Dimensions differ.
    /// UnboundedError
    ///     A part is unbounded.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> H = rempc.Polytope.convex_hull([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.2, 0.2]]])
    /// >>> H.n_facets
    /// 3
    /// >>> B = rempc.Polytope.box([2.0, 2.0], [3.0, 3.0])
    /// >>> rempc.Polytope.convex_hull([B, [[0.0, 0.0]]]).n_facets
    /// 4
    #[staticmethod]
    fn convex_hull(py: Python<'_>, parts: &Bound<'_, PyAny>) -> PyResult<Self> {
        let mut owned: Vec<Polytope> = Vec::new();
        let mut refs: Vec<Py<PyPolytope>> = Vec::new();
        let items =
            crate::convert::items_arg(parts, "parts", "a sequence of Polytopes or point arrays")?;
        for (i, item) in items.into_iter().enumerate() {
            if let Ok(p) = item.cast::<PyPolytope>() {
                refs.push(p.clone().unbind());
            } else {
                let v = matrix_arg(&item, &format!("parts[{i}]"), "(k, n)")?;
                owned.push(core(Polytope::convex_hull_of_points(&v))?);
            }
        }
        let mut all: Vec<&Polytope> = owned.iter().collect();
        let bound: Vec<Bound<'_, PyPolytope>> = refs.iter().map(|r| r.bind(py).clone()).collect();
        for b in &bound {
            all.push(&b.get().inner);
        }
        if all.len() == 1 && refs.is_empty() {
            return Ok(Self::wrap(owned.remove(0)));
        }
        Ok(Self::wrap(core(py.detach(|| Polytope::convex_hull(&all)))?))
    }

    fn __rmatmul__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        if other.cast::<PyPolytope>().is_ok() || other.cast::<PyZonotope>().is_ok() {
            return Ok(py.NotImplemented());
        }
        Ok(self
            .image(py, other)?
            .into_pyobject(py)?
            .into_any()
            .unbind())
    }

    /// ``P + t = {x + t : x in P}``.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``t`` is not (n,) or not finite.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Polytope.box([0.0], [1.0]).translate([2.0]).bounding_box()
    /// (array([2.]), array([3.]))
    fn translate(&self, t: &Bound<'_, PyAny>) -> PyResult<Self> {
        let t = vector_arg(t, "t", &format!("({},)", self.inner.dim()))?;
        Ok(Self::wrap(core(self.inner.translate(&t))?))
    }

    /// The irredundant H-representation (rows in their original order).
    ///
    /// A row is redundant when the LP maximum of ``H_i x`` over the other rows is at most
    /// ``h_i + tol * s`` (``Tolerances.redundancy``, 1e-9; ``s`` the magnitude of the terms
    /// compared, with the Chebyshev radius as a floor). Duplicates keep
    /// their first occurrence.
    ///
    /// Raises
    /// ------
    /// EmptySetError
    ///     P is empty (with a Farkas certificate): an empty set has no irredundant form.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> P = rempc.Polytope([[1.0], [1.0], [-1.0]], [1.0, 2.0, 0.0])
    /// >>> P.minimal().h, P.minimal_indices()
    /// (array([1., 0.]), [0, 2])
    fn minimal(&self, py: Python<'_>) -> PyResult<Self> {
        let p = &self.inner;
        Ok(Self::wrap(core(py.detach(|| p.minimal()))?))
    }

    /// Indices of the rows that ``minimal()`` keeps, ascending.
    ///
    /// Raises
    /// ------
    /// EmptySetError
    ///     P is empty.
    fn minimal_indices(&self, py: Python<'_>) -> PyResult<Vec<usize>> {
        let p = &self.inner;
        core(py.detach(|| p.minimal_indices()))
    }

    /// Centre and radius of the largest 2-norm ball inside P.
    ///
    /// Returns
    /// -------
    /// center : ndarray, shape (n,)
    /// radius : float
    ///     ``inf`` when P contains arbitrarily large balls; 0 for a flat P.
    ///
    /// Raises
    /// ------
    /// EmptySetError
    ///     P is empty (``.certificate`` holds the Farkas multipliers).
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Polytope.box([0.0, 0.0], [4.0, 2.0]).chebyshev_center()[1]
    /// 1.0
    fn chebyshev_center<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let p = &self.inner;
        let (c, r) = core(py.detach(|| p.chebyshev_center()))?;
        Ok((vector_out(py, &c), r))
    }

    /// Whether P has no point (an LP; see ``emptiness_certificate()``).
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Polytope([[1.0], [-1.0]], [0.0, -1.0]).is_empty()
    /// True
    fn is_empty(&self, py: Python<'_>) -> PyResult<bool> {
        let p = &self.inner;
        core(py.detach(|| p.is_empty()))
    }

    /// Farkas multipliers ``y >= 0`` with ``y @ H = 0`` and ``y @ h < 0`` when P is empty,
    /// else None.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> P = rempc.Polytope([[1.0], [-1.0]], [0.0, -1.0])
    /// >>> y = P.emptiness_certificate()
    /// >>> bool(abs(y @ P.H).max() < 1e-12 and y @ P.h < 0)
    /// True
    fn emptiness_certificate<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let p = &self.inner;
        Ok(core(py.detach(|| p.emptiness_certificate()))?.map(|y| vector_out(py, &y)))
    }

    /// Whether P is bounded (an empty P is bounded).
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Polytope([[1.0, 0.0]], [1.0]).is_bounded()
    /// False
    fn is_bounded(&self, py: Python<'_>) -> PyResult<bool> {
        let p = &self.inner;
        core(py.detach(|| p.is_bounded()))
    }

    /// Membership ``H_i x <= h_i + tol * max(|h_i|, sum_j |H_ij x_j|)`` for every row, batched
    /// (relative to the terms compared: a row through the origin is tested exactly there).
    ///
    /// Parameters
    /// ----------
    /// points : array_like, shape (k, n) or (n,)
    /// tol : float, optional
    ///     Relative slack; ``Tolerances.containment`` (1e-9) by default.
    ///
    /// Returns
    /// -------
    /// ndarray of bool, shape (k,), or bool for a single point
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Points of the wrong width or non-finite.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> B = rempc.Polytope.box([0.0, 0.0], [1.0, 1.0])
    /// >>> B.contains([[0.5, 0.5], [1.5, 0.5]]).tolist(), B.contains([1.0, 1.0])
    /// ([True, False], True)
    #[pyo3(signature = (points, tol = None))]
    fn contains(
        &self,
        py: Python<'_>,
        points: &Bound<'_, PyAny>,
        tol: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let (pts, single) = batch_arg(points, "points", self.inner.dim())?;
        let tol = match tol {
            Some(t) if !t.is_none() => Some(real_arg(t, "tol")?),
            _ => None,
        };
        let inside = core(self.inner.contains(&pts, tol))?;
        Ok(if single {
            inside[0].into_pyobject(py)?.to_owned().into_any().unbind()
        } else {
            inside.into_pyarray(py).into_any().unbind()
        })
    }

    /// Whether ``other`` (Polytope or Zonotope) is a subset of P, by support functions.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Polytope.box([0.0], [2.0]).contains_set(rempc.Zonotope.box([0.5], [1.0]))
    /// True
    fn contains_set(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        let q = set_arg(other, "other")?;
        let p = &self.inner;
        core(py.detach(|| p.contains_set(&q)))
    }

    /// The tightest box ``(lo, hi)`` containing P (2 n support-function LPs).
    ///
    /// Raises
    /// ------
    /// EmptySetError
    ///     P is empty.
    /// UnboundedError
    ///     P is unbounded.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Polytope([[1.0, 1.0], [-1.0, 0.0], [0.0, -1.0]], [4.0, -1.0, -1.0]).bounding_box()
    /// (array([1., 1.]), array([3., 3.]))
    fn bounding_box<'py>(&self, py: Python<'py>) -> PyResult<BoxOut<'py>> {
        let p = &self.inner;
        let (lo, hi) = core(py.detach(|| p.bounding_box()))?;
        Ok((vector_out(py, &lo), vector_out(py, &hi)))
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Arr2<'py>, Arr1<'py>))> {
        let py = slf.py();
        let me = slf.get();
        Ok((slf.get_type().into_any(), (me.normals(py), me.offsets(py))))
    }

    fn __repr__(&self) -> String {
        format!(
            "Polytope(dim={}, n_facets={})",
            self.inner.dim(),
            self.inner.n_facets()
        )
    }
}

/// Add the class to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPolytope>()
}
