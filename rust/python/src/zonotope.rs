//! `rempc._core.Zonotope`: the zonotope binding (`plot` is added by `rempc.sets`).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use rempc_core::sets::Zonotope;

use crate::convert::{
    batch_arg, describe, matrix_arg, matrix_out, vector_arg, vector_out, Arr1, Arr2, BoxOut,
};
use crate::errors::{core, ArgumentTypeError};
use crate::polytope::PyPolytope;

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
            ArgumentTypeError::new_err(format!(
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
    fn bounding_box<'py>(&self, py: Python<'py>) -> PyResult<BoxOut<'py>> {
        let (lo, hi) = core(self.inner.bounding_box())?;
        Ok((vector_out(py, &lo), vector_out(py, &hi)))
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

/// Add the class to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyZonotope>()
}
