//! `rempc._core.QuadraticResidual` and `ResidualCost`: the economic stage cost.

use nalgebra::{DMatrix, DVector};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use rempc_core::cost::{QuadraticResidual, ResidualCost};

use crate::convert::{matrix_arg, matrix_out, vector_arg, vector_out, Arr1, Arr2};
use crate::errors::core;

/// The point `(z, p)` a residual or a cost is evaluated at.
fn point(z: &Bound<'_, PyAny>, p: &Bound<'_, PyAny>) -> PyResult<(DVector<f64>, DVector<f64>)> {
    Ok((
        vector_arg(z, "z", "(nz,)")?,
        vector_arg(p, "p", "(n_params,)")?,
    ))
}

/// The map `ζ ↦ S ζ + s0` of `compose_affine`.
#[allow(non_snake_case)]
fn affine_map(
    S: &Bound<'_, PyAny>,
    s0: &Bound<'_, PyAny>,
) -> PyResult<(DMatrix<f64>, DVector<f64>)> {
    Ok((
        matrix_arg(S, "S", "(nz, k)")?,
        vector_arg(s0, "s0", "(nz,)")?,
    ))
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
        Q: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        c: f64,
        param: Option<usize>,
        weight: f64,
    ) -> PyResult<Self> {
        let (q_mat, q_vec) = (
            matrix_arg(Q, "Q", "(nz, nz)")?,
            vector_arg(q, "q", "(nz,)")?,
        );
        let inner = core(QuadraticResidual::new(q_mat, q_vec, c, param, weight))?;
        Ok(Self { inner })
    }

    /// (a1ᵀz + b1)(a2ᵀz + b2) − p[param], expanded exactly.
    #[staticmethod]
    #[pyo3(signature = (a1, b1, a2, b2, param=None, weight=1.0))]
    fn product(
        a1: &Bound<'_, PyAny>,
        b1: f64,
        a2: &Bound<'_, PyAny>,
        b2: f64,
        param: Option<usize>,
        weight: f64,
    ) -> PyResult<Self> {
        let (a1, a2) = (
            vector_arg(a1, "a1", "(nz,)")?,
            vector_arg(a2, "a2", "(nz,)")?,
        );
        let inner = core(QuadraticResidual::product(&a1, b1, &a2, b2, param, weight))?;
        Ok(Self { inner })
    }

    /// aᵀz + b − p[param].
    #[staticmethod]
    #[pyo3(signature = (a, b, param=None, weight=1.0))]
    fn affine(a: &Bound<'_, PyAny>, b: f64, param: Option<usize>, weight: f64) -> PyResult<Self> {
        let a = vector_arg(a, "a", "(nz,)")?;
        let inner = core(QuadraticResidual::affine(&a, b, param, weight))?;
        Ok(Self { inner })
    }

    /// The residual r'(ζ) = r(S ζ + s0).
    #[allow(non_snake_case)]
    fn compose_affine(&self, S: &Bound<'_, PyAny>, s0: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (s, s0) = affine_map(S, s0)?;
        let inner = core(self.inner.compose_affine(&s, &s0))?;
        Ok(Self { inner })
    }

    /// The residual value r(z, p) (unweighted, not squared).
    fn value(&self, z: &Bound<'_, PyAny>, p: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (z, p) = point(z, p)?;
        core(self.inner.residual(&z, &p))
    }

    /// The symmetrised quadratic term Q.
    #[getter(Q)]
    #[allow(non_snake_case)]
    fn get_Q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, self.inner.q_mat())
    }

    /// The linear term q.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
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

    /// Pickling through the constructor: ``QuadraticResidual(Q, q, c, param, weight)``.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        (Arr2<'py>, Arr1<'py>, f64, Option<usize>, f64),
    )> {
        let py = slf.py();
        let me = slf.get();
        Ok((
            slf.get_type().into_any(),
            (me.get_Q(py), me.q(py), me.c(), me.param(), me.weight()),
        ))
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
            inner: core(ResidualCost::new(rs, n_params))?,
        })
    }

    /// l(z, p) = Σ w r².
    fn value(&self, z: &Bound<'_, PyAny>, p: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (z, p) = point(z, p)?;
        core(self.inner.value(&z, &p))
    }

    /// The unweighted residuals r_i(z, p), shape (len,).
    fn residuals<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
        p: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (z, p) = point(z, p)?;
        let r = core(self.inner.residuals(&z, &p))?;
        Ok(vector_out(py, &r))
    }

    /// The Jacobian ∂r_i/∂z_k, shape (len, dim).
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
        p: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (z, p) = point(z, p)?;
        let j = core(self.inner.jacobian(&z, &p))?;
        Ok(matrix_out(py, &j))
    }

    /// The cost l'(ζ, p) = l(S ζ + s0, p).
    #[allow(non_snake_case)]
    fn compose_affine(&self, S: &Bound<'_, PyAny>, s0: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (s, s0) = affine_map(S, s0)?;
        let inner = core(self.inner.compose_affine(&s, &s0))?;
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

    /// Pickling through the constructor: ``ResidualCost(terms, n_params)``.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Vec<PyQuadraticResidual>, usize))> {
        let me = slf.get();
        Ok((slf.get_type().into_any(), (me.terms(), me.n_params())))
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

/// Add the cost classes to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyQuadraticResidual>()?;
    m.add_class::<PyResidualCost>()?;
    Ok(())
}
