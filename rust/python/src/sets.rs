//! Bindings of rempc-core's sets, whole-horizon tightening and nilpotent feedback.
//!
//! Every binding converts its arguments, calls one core function and converts the result:
//! the maths, the validation of shapes and finiteness and the tolerances live in
//! `rempc-core`. Array arguments are accepted as anything numpy can turn into a real array
//! (float64 arrays pass through without a copy when their strides allow a nalgebra view;
//! other dtypes, lists and non-contiguous or negatively strided arrays are converted);
//! anything else is a `rempc.DimensionError` naming the argument and the expected shape.
//! LP-based operations release the GIL (`py.detach`).
//!
//! The conversion helpers (`matrix_arg`, `vector_arg`, `matrix_out`, `vector_out`) are
//! `pub(crate)` so that the other binding modules can reuse them.

use nalgebra::{DMatrix, DVector, Dyn, U1};
use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use rempc_core::nilpotent::{self, NilpotentFeedback};
use rempc_core::sets::{Polytope, SetRef, Zonotope};
use rempc_core::tighten::{tighten as core_tighten, Tightening};

use crate::errors::{CoreError, DimensionError, InvalidArgumentError};

// ------------------------------------------------------------------------- conversion helpers

type Arr1<'py> = Bound<'py, PyArray1<f64>>;
type Arr2<'py> = Bound<'py, PyArray2<f64>>;
/// `(lo, hi)` of a bounding box.
type BoxOut<'py> = (Arr1<'py>, Arr1<'py>);

fn describe(obj: &Bound<'_, PyAny>) -> String {
    if let Ok(a) = obj.cast::<numpy::PyUntypedArray>() {
        let dtype = a.dtype().to_string();
        return format!("an array of dtype {dtype} and shape {:?}", a.shape());
    }
    match obj.get_type().name() {
        Ok(n) => format!("an object of type {n}"),
        Err(_) => "an object of unknown type".to_string(),
    }
}

fn dim_err(what: &str, expected: &str, got: String) -> PyErr {
    DimensionError::new_err(format!("{what}: expected {expected}, got {got}"))
}

/// `obj` as a float64 ndarray of any dimension; real dtypes and sequences are converted.
fn f64_array<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    expected: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(a.clone());
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|_| dim_err(what, expected, describe(obj)))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        return Err(dim_err(
            what,
            &format!("a real array {expected}"),
            describe(&arr),
        ));
    }
    let conv = arr.call_method1("astype", ("float64",))?;
    conv.cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| dim_err(what, expected, describe(obj)))
}

/// True when rust-numpy may view the array as a nalgebra matrix: aligned, strides
/// non-negative whole multiples of the element size.
fn viewable<T, D>(a: &Bound<'_, numpy::PyArray<T, D>>) -> bool
where
    T: numpy::Element,
    D: numpy::ndarray::Dimension,
{
    let size = std::mem::size_of::<f64>() as isize;
    a.is_aligned() && a.strides().iter().all(|s| *s >= 0 && s % size == 0)
}

fn readonly_err(what: &str) -> PyErr {
    DimensionError::new_err(format!("{what}: the array is being written elsewhere"))
}

fn matrix_from(a: &Bound<'_, PyArray2<f64>>, what: &str) -> PyResult<DMatrix<f64>> {
    let ro = a.try_readonly().map_err(|_| readonly_err(what))?;
    if viewable(a) {
        if let Some(v) = ro.try_as_matrix::<Dyn, Dyn, Dyn, Dyn>() {
            return Ok(v.clone_owned());
        }
    }
    let v = ro.as_array();
    let (r, c) = v.dim();
    Ok(DMatrix::from_fn(r, c, |i, j| v[[i, j]]))
}

fn vector_from(a: &Bound<'_, PyArray1<f64>>, what: &str) -> PyResult<DVector<f64>> {
    let ro = a.try_readonly().map_err(|_| readonly_err(what))?;
    if viewable(a) {
        if let Some(v) = ro.try_as_matrix::<Dyn, U1, Dyn, Dyn>() {
            return Ok(v.clone_owned());
        }
    }
    let v = ro.as_array();
    Ok(DVector::from_iterator(v.len(), v.iter().copied()))
}

/// A 2-D array argument as an owned nalgebra matrix (shape `(rows, cols)` as in numpy).
pub(crate) fn matrix_arg(
    obj: &Bound<'_, PyAny>,
    what: &str,
    expected: &str,
) -> PyResult<DMatrix<f64>> {
    if let Ok(a) = obj.cast::<PyArray2<f64>>() {
        return matrix_from(a, what); // fast path: a float64 ndarray already
    }
    let a = f64_array(obj, what, expected)?;
    if a.ndim() != 2 {
        return Err(dim_err(what, expected, describe(&a)));
    }
    let a = a
        .cast_into::<PyArray2<f64>>()
        .map_err(|_| dim_err(what, expected, describe(obj)))?;
    matrix_from(&a, what)
}

/// A 1-D array argument as an owned nalgebra vector.
pub(crate) fn vector_arg(
    obj: &Bound<'_, PyAny>,
    what: &str,
    expected: &str,
) -> PyResult<DVector<f64>> {
    if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        return vector_from(a, what);
    }
    let a = f64_array(obj, what, expected)?;
    if a.ndim() != 1 {
        return Err(dim_err(what, expected, describe(&a)));
    }
    let a = a
        .cast_into::<PyArray1<f64>>()
        .map_err(|_| dim_err(what, expected, describe(obj)))?;
    vector_from(&a, what)
}

/// A 3-D array argument `(k, r, c)` as `k` owned matrices.
pub(crate) fn matrices_arg(
    obj: &Bound<'_, PyAny>,
    what: &str,
    expected: &str,
) -> PyResult<Vec<DMatrix<f64>>> {
    let a = f64_array(obj, what, expected)?;
    if a.ndim() != 3 {
        return Err(dim_err(what, expected, describe(&a)));
    }
    let a = a
        .cast_into::<PyArray3<f64>>()
        .map_err(|_| dim_err(what, expected, describe(obj)))?;
    let ro = a.try_readonly().map_err(|_| {
        DimensionError::new_err(format!("{what}: the array is being written elsewhere"))
    })?;
    let v = ro.as_array();
    let (k, r, c) = v.dim();
    Ok((0..k)
        .map(|s| DMatrix::from_fn(r, c, |i, j| v[[s, i, j]]))
        .collect())
}

/// Either a single direction `(n,)` (`Some(false)`... see callers) or a batch `(k, n)`.
/// Returns the batch and whether the input was a single vector.
fn batch_arg(obj: &Bound<'_, PyAny>, what: &str, n: usize) -> PyResult<(DMatrix<f64>, bool)> {
    let expected = format!("(k, {n}) or ({n},)");
    let a = f64_array(obj, what, &expected)?;
    match a.ndim() {
        1 => {
            let v = vector_arg(a.as_any(), what, &expected)?;
            Ok((DMatrix::from_row_slice(1, v.len(), v.as_slice()), true))
        }
        2 => Ok((matrix_arg(a.as_any(), what, &expected)?, false)),
        _ => Err(dim_err(what, &expected, describe(&a))),
    }
}

/// A matrix out as a C-ordered numpy array.
pub(crate) fn matrix_out<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A vector out as a numpy array.
pub(crate) fn vector_out<'py>(py: Python<'py>, v: &DVector<f64>) -> Bound<'py, PyArray1<f64>> {
    v.as_slice().to_vec().into_pyarray(py)
}

/// Matrices of equal shape out as one `(k, r, c)` array.
fn matrices_out<'py>(
    py: Python<'py>,
    ms: &[DMatrix<f64>],
    r: usize,
    c: usize,
) -> Bound<'py, PyArray3<f64>> {
    Array3::from_shape_fn((ms.len(), r, c), |(s, i, j)| ms[s][(i, j)]).into_pyarray(py)
}

/// A non-negative integer argument (steps, stages): a clear error for negative or huge values
/// instead of an `OverflowError`.
fn count_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<usize> {
    if obj.is_instance_of::<pyo3::types::PyBool>() || !obj.is_instance_of::<pyo3::types::PyInt>() {
        if let Ok(idx) = obj.call_method0("__index__") {
            if !obj.is_instance_of::<pyo3::types::PyBool>() {
                return count_arg(&idx, what);
            }
        }
        return Err(PyTypeError::new_err(format!(
            "{what}: expected an int, got {}",
            describe(obj)
        )));
    }
    match obj.extract::<i64>() {
        Ok(v) if v >= 0 => usize::try_from(v)
            .map_err(|_| InvalidArgumentError::new_err(format!("{what}: {v} is too large"))),
        Ok(v) => Err(InvalidArgumentError::new_err(format!(
            "{what}: must be ≥ 0, got {v}"
        ))),
        Err(_) => Err(InvalidArgumentError::new_err(format!(
            "{what}: out of range"
        ))),
    }
}

fn core<T>(r: rempc_core::Result<T>) -> PyResult<T> {
    r.map_err(|e| PyErr::from(CoreError(e)))
}

/// A Polytope or Zonotope argument.
fn set_arg<'a>(obj: &'a Bound<'_, PyAny>, what: &str) -> PyResult<SetRef<'a>> {
    if let Ok(p) = obj.cast::<PyPolytope>() {
        return Ok(SetRef::Polytope(&p.get().inner));
    }
    if let Ok(z) = obj.cast::<PyZonotope>() {
        return Ok(SetRef::Zonotope(&z.get().inner));
    }
    Err(PyTypeError::new_err(format!(
        "{what}: expected a rempc.Polytope or rempc.Zonotope, got {}",
        describe(obj)
    )))
}

fn polytope_arg<'a>(obj: &'a Bound<'_, PyAny>, what: &str) -> PyResult<&'a Polytope> {
    obj.cast::<PyPolytope>()
        .map(|p| &p.get().inner)
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "{what}: expected a rempc.Polytope, got {}",
                describe(obj)
            ))
        })
}

fn python_helper<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("rempc.sets")?.getattr(name)
}

/// `rempc.sets._plot(obj, ax, dims, **kwargs)`: the one matplotlib front end of both set types.
fn plot_via_python(
    obj: &Bound<'_, PyAny>,
    ax: Option<&Bound<'_, PyAny>>,
    dims: (i64, i64),
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyAny>> {
    let py = obj.py();
    let kw = kwargs.cloned().unwrap_or_else(|| PyDict::new(py));
    let args = PyTuple::new(
        py,
        [
            obj.clone(),
            ax.map_or_else(|| py.None().into_bound(py), |a| a.clone()),
            dims.into_pyobject(py)?.into_any(),
        ],
    )?;
    Ok(python_helper(py, "_plot")?.call(args, Some(&kw))?.unbind())
}

// ----------------------------------------------------------------------------------- Polytope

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
    fn wrap(inner: Polytope) -> Self {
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

    /// The convex hull of the rows of ``V`` as an H-polytope (facet enumeration).
    ///
    /// Uses pycddlib when importable (``backend="auto"`` or ``"cdd"``), else scipy's qhull
    /// (``"qhull"``). Point sets that span a lower-dimensional affine hull give the hull's
    /// facets plus pairs of opposite rows for its equalities; 1-D is closed form.
    ///
    /// Parameters
    /// ----------
    /// V : array_like, shape (k, n)
    ///     Points, ``k >= 1``.
    /// backend : {"auto", "qhull", "cdd"}
    ///
    /// Returns
    /// -------
    /// Polytope
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``V`` is not a finite (k, n) array with k >= 1.
    /// InvalidArgumentError
    ///     Unknown backend, or ``"cdd"`` requested but not installed.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> T = rempc.Polytope.from_vertices([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    /// >>> T.n_facets
    /// 3
    /// >>> T.contains([[0.2, 0.2], [1.0, 1.0]]).tolist()
    /// [True, False]
    #[staticmethod]
    #[allow(non_snake_case)]
    #[pyo3(signature = (V, backend = "auto"))]
    fn from_vertices(py: Python<'_>, V: &Bound<'_, PyAny>, backend: &str) -> PyResult<Py<PyAny>> {
        Ok(python_helper(py, "_from_vertices")?
            .call1((V, backend))?
            .unbind())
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

    /// ``{M x : x in P}`` for a square invertible ``M`` (``M @ P`` is an alias).
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``M`` is not (n, n).
    /// InvalidArgumentError
    ///     ``M`` is singular.
    ///
    /// Examples
    /// --------
    /// >>> import numpy as np, rempc
    /// >>> (np.diag([2.0, 3.0]) @ rempc.Polytope.box([1.0, 1.0], [2.0, 2.0])).bounding_box()
    /// (array([2., 3.]), array([4., 6.]))
    #[allow(non_snake_case)]
    fn image(&self, M: &Bound<'_, PyAny>) -> PyResult<Self> {
        let n = self.inner.dim();
        let m = matrix_arg(M, "M", &format!("({n}, {n})"))?;
        Ok(Self::wrap(core(self.inner.image(&m))?))
    }

    fn __rmatmul__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        if other.cast::<PyPolytope>().is_ok() || other.cast::<PyZonotope>().is_ok() {
            return Ok(py.NotImplemented());
        }
        Ok(self.image(other)?.into_pyobject(py)?.into_any().unbind())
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
        tol: Option<f64>,
    ) -> PyResult<Py<PyAny>> {
        let (pts, single) = batch_arg(points, "points", self.inner.dim())?;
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

    /// The vertices of a bounded, non-empty P (vertex enumeration).
    ///
    /// pycddlib when importable (``"auto"``/``"cdd"``), else scipy's qhull
    /// (``HalfspaceIntersection`` from the Chebyshev centre, after shifting and scaling so
    /// that the ball has unit radius). Flat polytopes are enumerated inside their affine
    /// hull; 1-D is closed form.
    ///
    /// Parameters
    /// ----------
    /// backend : {"auto", "qhull", "cdd"}
    ///
    /// Returns
    /// -------
    /// ndarray, shape (k, n)
    ///     Rows in lexicographic order.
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
    /// >>> rempc.Polytope.box([0.0, 0.0], [1.0, 2.0]).vertices(backend="qhull")
    /// array([[0., 0.],
    ///        [0., 2.],
    ///        [1., 0.],
    ///        [1., 2.]])
    #[pyo3(signature = (backend = "auto"))]
    fn vertices(slf: &Bound<'_, Self>, backend: &str) -> PyResult<Py<PyAny>> {
        Ok(python_helper(slf.py(), "_vertices")?
            .call1((slf, backend))?
            .unbind())
    }

    /// Draw the projection of P onto two coordinates as a filled polygon (matplotlib,
    /// imported only here).
    ///
    /// Parameters
    /// ----------
    /// ax : matplotlib Axes, optional
    ///     Current axes by default.
    /// dims : (int, int)
    ///     Coordinates to project onto.
    /// **kwargs
    ///     Passed to ``matplotlib.patches.Polygon`` (e.g. ``facecolor``, ``alpha``).
    ///
    /// Returns
    /// -------
    /// matplotlib.patches.Polygon
    #[pyo3(signature = (ax = None, dims = (0, 1), **kwargs))]
    fn plot(
        slf: &Bound<'_, Self>,
        ax: Option<&Bound<'_, PyAny>>,
        dims: (i64, i64),
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Py<PyAny>> {
        plot_via_python(slf.as_any(), ax, dims, kwargs)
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

// ----------------------------------------------------------------------------------- Zonotope

/// The zonotope ``{c + G xi : ||xi||_inf <= 1}``, an immutable value. Linear images and
/// Minkowski sums are exact and cheap; the support function is closed form
/// ``a @ c + ||G.T @ a||_1``.
///
/// Parameters
/// ----------
/// center : array_like, shape (n,)
/// generators : array_like, shape (n, p)
///     One generator per column (``p`` may be 0).
///
/// Raises
/// ------
/// DimensionError
///     Wrong shapes, non-real dtype or non-finite entries.
///
/// Examples
/// --------
/// >>> import numpy as np, rempc
/// >>> Z = rempc.Zonotope([0.0, 0.0], [[1.0, 1.0], [0.0, 1.0]])
/// >>> Z.support(np.array([[1.0, 0.0], [0.0, 1.0]]))
/// array([2., 1.])
/// >>> (np.diag([2.0, 1.0]) @ Z + Z).bounding_box()
/// (array([-6., -2.]), array([6., 2.]))
#[pyclass(frozen, module = "rempc._core", name = "Zonotope")]
pub struct PyZonotope {
    pub(crate) inner: Zonotope,
}

#[pymethods]
impl PyZonotope {
    /// Numpy defers ``ndarray @ Zonotope`` to ``Zonotope.__rmatmul__``.
    #[classattr]
    fn __array_ufunc__(py: Python<'_>) -> Py<PyAny> {
        py.None()
    }

    #[new]
    fn new_py(center: &Bound<'_, PyAny>, generators: &Bound<'_, PyAny>) -> PyResult<Self> {
        let c = vector_arg(center, "center", "(n,)")?;
        let g = matrix_arg(generators, "generators", &format!("({}, p)", c.len()))?;
        Ok(PyZonotope {
            inner: core(Zonotope::new(c, g))?,
        })
    }

    /// The box ``{x : lo <= x <= hi}`` as a zonotope (centre ``(lo + hi) / 2``, diagonal
    /// generators ``(hi - lo) / 2``).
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
    /// >>> W = rempc.Zonotope.box([-1.0, -2.0], [1.0, 2.0])
    /// >>> W.center, W.generators
    /// (array([0., 0.]), array([[1., 0.],
    ///        [0., 2.]]))
    #[staticmethod]
    #[pyo3(name = "box")]
    fn box_py(lo: &Bound<'_, PyAny>, hi: &Bound<'_, PyAny>) -> PyResult<Self> {
        let lo = vector_arg(lo, "lo", "(n,)")?;
        let hi = vector_arg(hi, "hi", "(n,)")?;
        Ok(PyZonotope {
            inner: core(Zonotope::from_box(&lo, &hi))?,
        })
    }

    /// Centre, shape (n,) (a copy).
    #[getter]
    fn center<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.center())
    }

    /// Generators, shape (n, p), one per column (a copy).
    #[getter]
    fn generators<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, self.inner.generators())
    }

    /// Dimension n.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// Number p of generators.
    #[getter]
    fn n_generators(&self) -> usize {
        self.inner.generators().ncols()
    }

    /// The linear image ``{M z : z in Z}`` for any ``M`` of shape (k, n); ``M @ Z`` is an
    /// alias.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``M`` does not have n columns.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Zonotope.box([-1.0, -1.0], [1.0, 1.0]).map([[1.0, 1.0]]).bounding_box()
    /// (array([-2.]), array([2.]))
    #[allow(non_snake_case)]
    fn map(&self, M: &Bound<'_, PyAny>) -> PyResult<Self> {
        let m = matrix_arg(M, "M", &format!("(k, {})", self.inner.dim()))?;
        Ok(PyZonotope {
            inner: core(self.inner.map(&m))?,
        })
    }

    fn __rmatmul__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        if other.cast::<PyPolytope>().is_ok() || other.cast::<PyZonotope>().is_ok() {
            return Ok(py.NotImplemented());
        }
        Ok(self.map(other)?.into_pyobject(py)?.into_any().unbind())
    }

    /// ``Z ⊕ other`` (centres added, generators concatenated); ``Z + other`` is an alias.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Dimensions differ.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> Z = rempc.Zonotope.box([0.0], [1.0]).minkowski_sum(rempc.Zonotope.box([0.0], [2.0]))
    /// >>> Z.bounding_box(), Z.n_generators
    /// ((array([0.]), array([3.])), 2)
    fn minkowski_sum(&self, other: &Bound<'_, PyAny>) -> PyResult<Self> {
        let o = other.cast::<PyZonotope>().map_err(|_| {
            PyTypeError::new_err(format!(
                "other: expected a rempc.Zonotope, got {}",
                describe(other)
            ))
        })?;
        Ok(PyZonotope {
            inner: core(self.inner.minkowski_sum(&o.get().inner))?,
        })
    }

    fn __add__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        if other.cast::<PyZonotope>().is_err() {
            return Ok(py.NotImplemented());
        }
        Ok(self
            .minkowski_sum(other)?
            .into_pyobject(py)?
            .into_any()
            .unbind())
    }

    /// ``h_Z(a) = a @ c + ||G.T @ a||_1``, batched: (k, n) in, (k,) out; a single (n,)
    /// direction gives a float.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     Directions of the wrong width or non-finite.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Zonotope.box([-1.0, -2.0], [1.0, 2.0]).support([1.0, -1.0])
    /// 3.0
    fn support(&self, py: Python<'_>, directions: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let (dirs, single) = batch_arg(directions, "directions", self.inner.dim())?;
        let vals = core(self.inner.support(&dirs))?;
        Ok(if single {
            vals[0].into_pyobject(py)?.into_any().unbind()
        } else {
            vector_out(py, &vals).into_any().unbind()
        })
    }

    /// The exact H-representation (dimension at most 4).
    ///
    /// Raises
    /// ------
    /// InvalidArgumentError
    ///     Dimension above 4 (the facet count grows combinatorially).
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Zonotope([0.0, 0.0], [[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]).to_polytope().minimal().n_facets
    /// 6
    fn to_polytope(&self, py: Python<'_>) -> PyResult<PyPolytope> {
        let z = &self.inner;
        Ok(PyPolytope::wrap(core(py.detach(|| z.to_polytope()))?))
    }

    /// ``(c - |G| 1, c + |G| 1)``.
    ///
    /// Examples
    /// --------
    /// >>> import rempc
    /// >>> rempc.Zonotope([1.0], [[0.5, 0.25]]).bounding_box()
    /// (array([0.25]), array([1.75]))
    fn bounding_box<'py>(&self, py: Python<'py>) -> BoxOut<'py> {
        let (lo, hi) = self.inner.bounding_box();
        (vector_out(py, &lo), vector_out(py, &hi))
    }

    /// Draw the projection onto two coordinates (exact: a 2-D zonotope), like
    /// ``Polytope.plot``.
    #[pyo3(signature = (ax = None, dims = (0, 1), **kwargs))]
    fn plot(
        slf: &Bound<'_, Self>,
        ax: Option<&Bound<'_, PyAny>>,
        dims: (i64, i64),
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Py<PyAny>> {
        plot_via_python(slf.as_any(), ax, dims, kwargs)
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Arr1<'py>, Arr2<'py>))> {
        let py = slf.py();
        let me = slf.get();
        Ok((
            slf.get_type().into_any(),
            (me.center(py), me.generators(py)),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "Zonotope(dim={}, n_generators={})",
            self.inner.dim(),
            self.n_generators()
        )
    }
}

// ------------------------------------------------------------------------- nilpotent feedback

/// A nilpotent disturbance feedback: ``L_0 = I``, ``L_{j+1} = A L_j + B M_j`` and
/// ``L_{N_np} = 0`` (checked to working precision). ``M_j = K_j L_j`` is the correction
/// applied to the inputs ``j`` steps after a disturbance. Usually built by
/// ``rempc.nilpotent_feedback``.
///
/// Parameters
/// ----------
/// A : array_like, shape (n, n)
/// B : array_like, shape (n, m)
/// L : array_like, shape (N_np + 1, n, n)
/// M : array_like, shape (N_np, m, n)
///
/// Raises
/// ------
/// DimensionError
///     Shapes do not match.
/// InvalidArgumentError
///     The recursion or ``L_{N_np} = 0`` does not hold.
///
/// Examples
/// --------
/// >>> import numpy as np, rempc
/// >>> F = rempc.NilpotentFeedback([[2.0]], [[1.0]], np.array([[[1.0]], [[0.0]]]), np.array([[[-2.0]]]))
/// >>> F.N_np, F.M
/// (1, array([[[-2.]]]))
#[pyclass(frozen, module = "rempc._core", name = "NilpotentFeedback")]
pub struct PyNilpotentFeedback {
    pub(crate) inner: NilpotentFeedback,
}

#[pymethods]
impl PyNilpotentFeedback {
    #[new]
    #[allow(non_snake_case)]
    fn new_py(
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        L: &Bound<'_, PyAny>,
        M: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let a = matrix_arg(A, "A", "(n, n)")?;
        let b = matrix_arg(B, "B", "(n, m)")?;
        let l = matrices_arg(L, "L", "(N_np + 1, n, n)")?;
        let m = matrices_arg(M, "M", "(N_np, m, n)")?;
        Ok(PyNilpotentFeedback {
            inner: core(NilpotentFeedback::new(&a, &b, l, m))?,
        })
    }

    /// ``L_0 ... L_{N_np}``, shape (N_np + 1, n, n); ``L[N_np]`` is zero.
    #[getter(L)]
    fn l_mats<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let l = &self.inner.l;
        let (r, c) = l.first().map_or((0, 0), |m| m.shape());
        matrices_out(py, l, r, c)
    }

    /// ``M_0 ... M_{N_np - 1}``, shape (N_np, m, n).
    #[getter(M)]
    fn m_mats<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let m = &self.inner.m;
        let n = self.inner.l.first().map_or(0, |l| l.nrows());
        let (r, c) = m.first().map_or((0, n), |m| m.shape());
        matrices_out(py, m, r, c)
    }

    /// Number of steps N_np after which a disturbance has no effect.
    #[getter(N_np)]
    fn n_np(&self) -> usize {
        self.inner.steps()
    }

    fn __repr__(&self) -> String {
        format!("NilpotentFeedback(N_np={})", self.inner.steps())
    }
}

/// A constant gain K with ``A + B K`` nilpotent (pole placement at 0), as a
/// NilpotentFeedback. Prefer ``rempc.nilpotent_feedback(A, B, "deadbeat")``.
///
/// Raises
/// ------
/// DimensionError
///     Shapes do not match.
/// InvalidArgumentError
///     ``(A, B)`` is not controllable.
#[pyfunction]
#[allow(non_snake_case)]
fn deadbeat_feedback(
    py: Python<'_>,
    A: &Bound<'_, PyAny>,
    B: &Bound<'_, PyAny>,
) -> PyResult<PyNilpotentFeedback> {
    let a = matrix_arg(A, "A", "(n, n)")?;
    let b = matrix_arg(B, "B", &format!("({}, m)", a.nrows()))?;
    Ok(PyNilpotentFeedback {
        inner: core(py.detach(|| nilpotent::deadbeat(&a, &b)))?,
    })
}

/// The LP-optimal nilpotent feedback of length ``N_np`` (least weighted total tightening of
/// ``Y`` by ``W``). Prefer ``rempc.nilpotent_feedback(A, B, "optimal", ...)``.
///
/// Raises
/// ------
/// DimensionError
///     Shapes do not match.
/// InvalidArgumentError
///     No nilpotent feedback of length ``N_np`` exists.
/// SolverError
///     The LP solver failed.
#[pyfunction]
#[allow(non_snake_case, clippy::too_many_arguments)]
#[pyo3(signature = (A, B, C, D, Y, W, N_np, weights = None))]
fn optimal_feedback(
    py: Python<'_>,
    A: &Bound<'_, PyAny>,
    B: &Bound<'_, PyAny>,
    C: &Bound<'_, PyAny>,
    D: &Bound<'_, PyAny>,
    Y: &Bound<'_, PyAny>,
    W: &Bound<'_, PyAny>,
    N_np: &Bound<'_, PyAny>,
    weights: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyNilpotentFeedback> {
    let n_np = count_arg(N_np, "N_np")?;
    let a = matrix_arg(A, "A", "(n, n)")?;
    let n = a.nrows();
    let b = matrix_arg(B, "B", &format!("({n}, m)"))?;
    let c = matrix_arg(C, "C", &format!("(l, {n})"))?;
    let d = matrix_arg(D, "D", &format!("({}, {})", c.nrows(), b.ncols()))?;
    let y = polytope_arg(Y, "Y")?;
    let w = set_arg(W, "W")?;
    let wts = match weights {
        Some(o) if !o.is_none() => Some(vector_arg(o, "weights", &format!("({},)", y.n_facets()))?),
        _ => None,
    };
    let f = core(py.detach(|| nilpotent::optimal(&a, &b, &c, &d, y, w, n_np, wts.as_ref())))?;
    Ok(PyNilpotentFeedback { inner: f })
}

// ---------------------------------------------------------------------------------- tightening

/// The tightened output sets ``Y_0 ... Y_N`` and ``Y^s`` (same normals as ``Y``).
///
/// Returned by ``rempc.tighten``.
#[pyclass(frozen, module = "rempc._core", name = "Tightening")]
pub struct PyTightening {
    inner: Tightening,
    y: Py<PyPolytope>,
}

#[pymethods]
impl PyTightening {
    /// Offsets of ``Y_0 ... Y_N``, shape (N + 1, n_facets); row 0 is ``Y.h``.
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.offsets)
    }

    /// Offsets of the steady-state set ``Y^s = Y_N ⊖ B_eps``, shape (n_facets,).
    #[getter]
    fn steady<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.steady)
    }

    /// The horizon N (number of tightening steps).
    #[getter(N)]
    fn horizon(&self) -> usize {
        self.inner.offsets.nrows().saturating_sub(1)
    }

    /// The untightened set ``Y``.
    #[getter(Y)]
    fn y_set(&self, py: Python<'_>) -> Py<PyPolytope> {
        self.y.clone_ref(py)
    }

    /// ``Y_j`` as a Polytope, ``0 <= j <= N``.
    ///
    /// Raises
    /// ------
    /// InvalidArgumentError
    ///     ``j > N``.
    fn stage(&self, py: Python<'_>, j: &Bound<'_, PyAny>) -> PyResult<PyPolytope> {
        let j = count_arg(j, "j")?;
        let y = self.y.bind(py).get();
        Ok(PyPolytope::wrap(core(self.inner.stage(&y.inner, j))?))
    }

    /// ``Y^s`` as a Polytope.
    fn steady_set(&self, py: Python<'_>) -> PyResult<PyPolytope> {
        let y = self.y.bind(py).get();
        Ok(PyPolytope::wrap(core(Polytope::new(
            y.inner.normals().clone(),
            self.inner.steady.clone(),
        ))?))
    }

    fn __repr__(&self) -> String {
        format!(
            "Tightening(N={}, n_facets={})",
            self.horizon(),
            self.inner.steady.len()
        )
    }
}

/// Whole-horizon constraint tightening (paper eq. 4–5), in one call:
/// ``Y_0 = Y``, ``Y_{j+1} = Y_j ⊖ (C L_j + D M_j) W`` for ``j < N``, and
/// ``Y^s = Y_N ⊖ B_eps`` (the inf-ball: offsets shrink by ``eps ||H_i||_1``).
///
/// Parameters
/// ----------
/// Y : Polytope
///     Output constraint set in R^l.
/// W : Polytope or Zonotope
///     Disturbance set on the state space R^n.
/// C : array_like, shape (l, n)
/// D : array_like, shape (l, m)
/// feedback : NilpotentFeedback
/// N : int
///     Horizon.
/// eps : float
///     Radius of the steady-state margin.
///
/// Returns
/// -------
/// Tightening
///     ``.offsets`` (N + 1, n_facets), ``.steady``, ``.stage(j)``.
///
/// Raises
/// ------
/// DimensionError
///     Shapes do not match.
/// EmptySetError
///     A tightened set is empty: ``.stage``, ``.facet`` and ``.certificate`` say where and
///     why (Farkas multipliers).
///
/// Examples
/// --------
/// >>> import numpy as np, rempc
/// >>> A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
/// >>> F = rempc.nilpotent_feedback(A, B, "deadbeat")
/// >>> Y = rempc.Polytope.box([-5.0, -5.0, -2.0], [5.0, 5.0, 2.0])
/// >>> C, D = np.vstack([np.eye(2), np.zeros((1, 2))]), np.array([[0.0], [0.0], [1.0]])
/// >>> W = rempc.Zonotope.box([-0.1, -0.1], [0.1, 0.1])
/// >>> T = rempc.tighten(Y, W, C, D, F, N=4)
/// >>> T.offsets.shape, bool(np.all(np.diff(T.offsets, axis=0) <= 0))
/// ((5, 6), True)
#[pyfunction]
#[allow(non_snake_case, clippy::too_many_arguments)]
#[pyo3(name = "tighten", signature = (Y, W, C, D, feedback, N, eps = 0.0))]
fn tighten_py<'py>(
    py: Python<'py>,
    Y: &Bound<'py, PyAny>,
    W: &Bound<'py, PyAny>,
    C: &Bound<'py, PyAny>,
    D: &Bound<'py, PyAny>,
    feedback: &Bound<'py, PyAny>,
    N: &Bound<'py, PyAny>,
    eps: f64,
) -> PyResult<PyTightening> {
    let n_steps = count_arg(N, "N")?;
    let yb = Y.cast::<PyPolytope>().map_err(|_| {
        PyTypeError::new_err(format!("Y: expected a rempc.Polytope, got {}", describe(Y)))
    })?;
    let w = set_arg(W, "W")?;
    let f = feedback.cast::<PyNilpotentFeedback>().map_err(|_| {
        PyTypeError::new_err(format!(
            "feedback: expected a rempc.NilpotentFeedback, got {}",
            describe(feedback)
        ))
    })?;
    let c = matrix_arg(C, "C", "(l, n)")?;
    let d = matrix_arg(D, "D", "(l, m)")?;
    let y = &yb.get().inner;
    let fb = &f.get().inner;
    let t = core(py.detach(|| core_tighten(y, w, &c, &d, fb, n_steps, eps)))?;
    Ok(PyTightening {
        inner: t,
        y: yb.clone().unbind(),
    })
}

/// Add this module's classes and functions to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPolytope>()?;
    m.add_class::<PyZonotope>()?;
    m.add_class::<PyNilpotentFeedback>()?;
    m.add_class::<PyTightening>()?;
    m.add_function(wrap_pyfunction!(tighten_py, m)?)?;
    m.add_function(wrap_pyfunction!(deadbeat_feedback, m)?)?;
    m.add_function(wrap_pyfunction!(optimal_feedback, m)?)?;
    Ok(())
}
