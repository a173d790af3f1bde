//! Bindings of rempc-core's cost and MPC solver: array conversion only.
//!
//! Arrays come in as anything numpy can turn into float64 (`PyArrayLikeDyn` with type
//! change allowed), are checked for their number of dimensions here (a wrong `ndim` is a
//! `DimensionError`, as every other shape error) and copied into nalgebra matrices; the core
//! validates every other shape. Results go out as numpy arrays.

use nalgebra::{DMatrix, DVector};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn, PyUntypedArrayMethods, ToPyArray};
use pyo3::prelude::*;

use rempc_core::cost::{QuadraticResidual, ResidualCost};
use rempc_core::Error;

use crate::errors::CoreError;

type ArrayIn<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// A 2-D array as an owned nalgebra matrix; any other `ndim` is a dimension error.
pub(crate) fn matrix_in(what: &str, a: &ArrayIn<'_>) -> Result<DMatrix<f64>, CoreError> {
    if a.ndim() != 2 {
        return Err(Error::dim(what, "a 2-D array", format!("{}-D array", a.ndim())).into());
    }
    let v = a.as_array();
    let (r, c) = (v.shape()[0], v.shape()[1]);
    Ok(DMatrix::from_fn(r, c, |i, j| v[[i, j]]))
}

/// A 1-D array as an owned nalgebra vector; any other `ndim` is a dimension error.
pub(crate) fn vector_in(what: &str, a: &ArrayIn<'_>) -> Result<DVector<f64>, CoreError> {
    if a.ndim() != 1 {
        return Err(Error::dim(what, "a 1-D array", format!("{}-D array", a.ndim())).into());
    }
    let v = a.as_array();
    Ok(DVector::from_iterator(v.len(), v.iter().copied()))
}

fn vector_out<'py>(py: Python<'py>, v: &DVector<f64>) -> Bound<'py, PyAny> {
    v.as_slice().to_vec().into_pyarray(py).into_any()
}

fn matrix_out<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyAny> {
    m.to_pyarray(py).into_any()
}

/// One quadratic residual r(z, p) = zᵀQz + qᵀz + c − p[param] with a weight.
#[pyclass(frozen, name = "QuadraticResidual", module = "rempc._core")]
#[derive(Clone)]
pub struct PyQuadraticResidual {
    pub(crate) inner: QuadraticResidual,
}

#[pymethods]
impl PyQuadraticResidual {
    #[new]
    #[pyo3(signature = (Q, q, c, param=None, weight=1.0))]
    #[allow(non_snake_case)]
    fn new(
        Q: ArrayIn<'_>,
        q: ArrayIn<'_>,
        c: f64,
        param: Option<usize>,
        weight: f64,
    ) -> PyResult<Self> {
        let inner =
            QuadraticResidual::new(matrix_in("Q", &Q)?, vector_in("q", &q)?, c, param, weight)
                .map_err(CoreError)?;
        Ok(Self { inner })
    }

    /// (a1ᵀz + b1)(a2ᵀz + b2) − p[param], expanded exactly.
    #[staticmethod]
    #[pyo3(signature = (a1, b1, a2, b2, param=None, weight=1.0))]
    fn product(
        a1: ArrayIn<'_>,
        b1: f64,
        a2: ArrayIn<'_>,
        b2: f64,
        param: Option<usize>,
        weight: f64,
    ) -> PyResult<Self> {
        let inner = QuadraticResidual::product(
            &vector_in("a1", &a1)?,
            b1,
            &vector_in("a2", &a2)?,
            b2,
            param,
            weight,
        )
        .map_err(CoreError)?;
        Ok(Self { inner })
    }

    /// aᵀz + b − p[param].
    #[staticmethod]
    #[pyo3(signature = (a, b, param=None, weight=1.0))]
    fn affine(a: ArrayIn<'_>, b: f64, param: Option<usize>, weight: f64) -> PyResult<Self> {
        let inner =
            QuadraticResidual::affine(&vector_in("a", &a)?, b, param, weight).map_err(CoreError)?;
        Ok(Self { inner })
    }

    /// The residual r'(ζ) = r(S ζ + s0).
    #[allow(non_snake_case)]
    fn compose_affine(&self, S: ArrayIn<'_>, s0: ArrayIn<'_>) -> PyResult<Self> {
        let inner = self
            .inner
            .compose_affine(&matrix_in("S", &S)?, &vector_in("s0", &s0)?)
            .map_err(CoreError)?;
        Ok(Self { inner })
    }

    /// The residual value r(z, p) (unweighted, not squared).
    fn value(&self, z: ArrayIn<'_>, p: ArrayIn<'_>) -> PyResult<f64> {
        Ok(self
            .inner
            .residual(&vector_in("z", &z)?, &vector_in("p", &p)?)
            .map_err(CoreError)?)
    }

    /// The symmetrised quadratic term Q.
    #[getter(Q)]
    #[allow(non_snake_case)]
    fn get_Q<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        matrix_out(py, self.inner.q_mat())
    }

    /// The linear term q.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        vector_out(py, self.inner.q_vec())
    }

    /// The constant c.
    #[getter]
    fn c(&self) -> f64 {
        self.inner.c()
    }

    /// The parameter index subtracted, or None.
    #[getter]
    fn param(&self) -> Option<usize> {
        self.inner.param()
    }

    /// The weight of r² in a ResidualCost.
    #[getter]
    fn weight(&self) -> f64 {
        self.inner.weight()
    }

    /// The dimension of z.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    fn __repr__(&self) -> String {
        format!(
            "QuadraticResidual(dim={}, c={}, param={:?}, weight={})",
            self.inner.dim(),
            self.inner.c(),
            self.inner.param(),
            self.inner.weight()
        )
    }
}

/// A stage cost l(z, p) = Σ_i w_i r_i(z, p)².
#[pyclass(frozen, name = "ResidualCost", module = "rempc._core")]
#[derive(Clone)]
pub struct PyResidualCost {
    pub(crate) inner: ResidualCost,
}

#[pymethods]
impl PyResidualCost {
    #[new]
    fn new(residuals: Vec<PyRef<'_, PyQuadraticResidual>>, n_params: usize) -> PyResult<Self> {
        let rs = residuals.iter().map(|r| r.inner.clone()).collect();
        Ok(Self {
            inner: ResidualCost::new(rs, n_params).map_err(CoreError)?,
        })
    }

    /// l(z, p) = Σ w r².
    fn value(&self, z: ArrayIn<'_>, p: ArrayIn<'_>) -> PyResult<f64> {
        Ok(self
            .inner
            .value(&vector_in("z", &z)?, &vector_in("p", &p)?)
            .map_err(CoreError)?)
    }

    /// The unweighted residuals r_i(z, p), shape (len,).
    fn residuals<'py>(
        &self,
        py: Python<'py>,
        z: ArrayIn<'py>,
        p: ArrayIn<'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let r = self
            .inner
            .residuals(&vector_in("z", &z)?, &vector_in("p", &p)?)
            .map_err(CoreError)?;
        Ok(vector_out(py, &r))
    }

    /// The Jacobian ∂r_i/∂z_k, shape (len, dim).
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        z: ArrayIn<'py>,
        p: ArrayIn<'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let j = self
            .inner
            .jacobian(&vector_in("z", &z)?, &vector_in("p", &p)?)
            .map_err(CoreError)?;
        Ok(matrix_out(py, &j))
    }

    /// The cost l'(ζ, p) = l(S ζ + s0, p).
    #[allow(non_snake_case)]
    fn compose_affine(&self, S: ArrayIn<'_>, s0: ArrayIn<'_>) -> PyResult<Self> {
        let inner = self
            .inner
            .compose_affine(&matrix_in("S", &S)?, &vector_in("s0", &s0)?)
            .map_err(CoreError)?;
        Ok(Self { inner })
    }

    /// The residuals, in order.
    #[getter]
    fn terms(&self) -> Vec<PyQuadraticResidual> {
        self.inner
            .residual_terms()
            .iter()
            .map(|r| PyQuadraticResidual { inner: r.clone() })
            .collect()
    }

    /// The dimension of z.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// The number of economic parameters.
    #[getter]
    fn n_params(&self) -> usize {
        self.inner.n_params()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "ResidualCost(len={}, dim={}, n_params={})",
            self.inner.len(),
            self.inner.dim(),
            self.inner.n_params()
        )
    }
}

/// Add this module's classes and functions to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyQuadraticResidual>()?;
    m.add_class::<PyResidualCost>()?;
    Ok(())
}
