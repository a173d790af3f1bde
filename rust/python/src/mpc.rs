//! Bindings of rempc-core's cost and MPC solver: array conversion only.
//!
//! Arrays come in as anything numpy can turn into float64 (`PyArrayLikeDyn` with type
//! change allowed), are checked for their number of dimensions here (a wrong `ndim` is a
//! `DimensionError`, as every other shape error) and copied into nalgebra matrices; the core
//! validates every other shape. Results go out as numpy arrays.

use nalgebra::{DMatrix, DVector};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn, PyUntypedArrayMethods, ToPyArray};
use pyo3::prelude::*;

use pyo3::types::PyDict;
use rempc_core::cost::{QuadraticResidual, ResidualCost};
use rempc_core::mpc::{
    MpcSolver, MpcSpec, OffsetCost, QpMethod, SqpSettings, StageCost, SteadyTargetSolver, Terminal,
};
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

/// The horizon problem of every controller, built once and solved each step.
#[pyclass(name = "MpcSolver", module = "rempc._core")]
pub struct PyMpcSolver {
    inner: MpcSolver,
}

#[pymethods]
impl PyMpcSolver {
    #[new]
    #[pyo3(signature = (A, B, C, D, normals, N, *, stage_cost, terminal, economic=None, Q=None, R=None,
        QV=None, RV=None, soft_penalty=1e4, tol=1e-8, max_iter=50, qp_tol=1e-9, qp_max_iter=100,
        time_limit_s=None, warm_start=true, qp_method="active_set"))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        A: ArrayIn<'_>,
        B: ArrayIn<'_>,
        C: ArrayIn<'_>,
        D: ArrayIn<'_>,
        normals: ArrayIn<'_>,
        N: usize,
        stage_cost: &str,
        terminal: &str,
        economic: Option<PyRef<'_, PyResidualCost>>,
        Q: Option<ArrayIn<'_>>,
        R: Option<ArrayIn<'_>>,
        QV: Option<ArrayIn<'_>>,
        RV: Option<ArrayIn<'_>>,
        soft_penalty: f64,
        tol: f64,
        max_iter: usize,
        qp_tol: f64,
        qp_max_iter: u32,
        time_limit_s: Option<f64>,
        warm_start: bool,
        qp_method: &str,
    ) -> PyResult<Self> {
        let qp_method = match qp_method {
            "active_set" => QpMethod::ActiveSet,
            "clarabel" => QpMethod::Clarabel,
            other => {
                return Err(CoreError(Error::invalid(
                    "qp_method",
                    format!("expected 'active_set' or 'clarabel', got {other:?}"),
                ))
                .into())
            }
        };
        let a = matrix_in("A", &A)?;
        let b = matrix_in("B", &B)?;
        let stage_cost = match stage_cost {
            "economic" => StageCost::Economic,
            "economic_shifted" => StageCost::EconomicShifted,
            "tracking" => {
                let (Some(q), Some(r)) = (Q, R) else {
                    return Err(CoreError(Error::invalid(
                        "Q, R",
                        "stage_cost='tracking' needs Q and R",
                    ))
                    .into());
                };
                StageCost::Tracking {
                    q: matrix_in("Q", &q)?,
                    r: matrix_in("R", &r)?,
                }
            }
            other => {
                return Err(CoreError(Error::invalid(
                    "stage_cost",
                    format!("expected 'economic', 'economic_shifted' or 'tracking', got {other:?}"),
                ))
                .into())
            }
        };
        let terminal = match terminal {
            "free" => Terminal::Free,
            "steady" => Terminal::SteadyState,
            "fixed" => Terminal::Fixed,
            other => {
                return Err(CoreError(Error::invalid(
                    "terminal",
                    format!("expected 'free', 'steady' or 'fixed', got {other:?}"),
                ))
                .into())
            }
        };
        let offset_cost = match (QV, RV) {
            (None, None) => None,
            (qv, rv) => {
                let qv = match qv {
                    Some(x) => matrix_in("QV", &x)?,
                    None => DMatrix::zeros(0, a.nrows()),
                };
                let rv = match rv {
                    Some(x) => matrix_in("RV", &x)?,
                    None => DMatrix::zeros(0, b.ncols()),
                };
                Some(OffsetCost { qv, rv })
            }
        };
        let spec = MpcSpec {
            a,
            b,
            c: matrix_in("C", &C)?,
            d: matrix_in("D", &D)?,
            normals: matrix_in("normals", &normals)?,
            horizon: N,
            stage_cost,
            terminal,
            offset_cost,
            economic: economic.map(|e| e.inner.clone()),
            soft_penalty,
        };
        let settings = SqpSettings {
            tol,
            max_iter,
            qp_tol,
            qp_max_iter,
            time_limit_s: time_limit_s.unwrap_or(f64::INFINITY),
            warm_start,
            qp_method,
        };
        let inner = py
            .detach(|| MpcSolver::new(spec, settings))
            .map_err(CoreError)?;
        Ok(Self { inner })
    }

    /// Set the offsets of Y_0 … Y_{N−1} (N, nf) and of Y^s (nf,).
    fn set_offsets(
        &mut self,
        stage_offsets: ArrayIn<'_>,
        steady_offsets: ArrayIn<'_>,
    ) -> PyResult<()> {
        let st = matrix_in("stage_offsets", &stage_offsets)?;
        let ss = vector_in("steady_offsets", &steady_offsets)?;
        Ok(self.inner.set_offsets(&st, &ss).map_err(CoreError)?)
    }

    /// Solve one step; returns a dict (status as a string, plan arrays, counters).
    #[pyo3(signature = (x0, p, x_target, u_target, soft=false))]
    fn solve<'py>(
        &mut self,
        py: Python<'py>,
        x0: ArrayIn<'py>,
        p: ArrayIn<'py>,
        x_target: ArrayIn<'py>,
        u_target: ArrayIn<'py>,
        soft: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let x0 = vector_in("x0", &x0)?;
        let p = vector_in("p", &p)?;
        let xt = vector_in("x_target", &x_target)?;
        let ut = vector_in("u_target", &u_target)?;
        let inner = &mut self.inner;
        let sol = py
            .detach(|| inner.solve(&x0, &p, &xt, &ut, soft))
            .map_err(CoreError)?;
        let d = PyDict::new(py);
        d.set_item("status", sol.status.as_str())?;
        d.set_item("u", matrix_out(py, &sol.u))?;
        d.set_item("x", matrix_out(py, &sol.x))?;
        d.set_item("y", matrix_out(py, &sol.y))?;
        d.set_item("cost", sol.cost)?;
        d.set_item("iterations", sol.iterations)?;
        d.set_item("qp_iterations", sol.qp_iterations)?;
        d.set_item("solve_time_s", sol.solve_time_s)?;
        d.set_item("max_violation", sol.max_violation)?;
        d.set_item("soft_slack", sol.soft_slack)?;
        Ok(d)
    }

    /// Forget the previous solution: the next solve starts cold.
    fn reset_warm_start(&mut self) {
        self.inner.reset_warm_start();
    }

    /// The horizon N.
    #[getter(N)]
    #[allow(non_snake_case)]
    fn get_N(&self) -> usize {
        self.inner.horizon()
    }
}

/// The economic steady-state target: min l s.t. x = Ax + Bu, H(Cx + Du) ≤ steady offsets.
#[pyclass(name = "SteadyTargetSolver", module = "rempc._core")]
pub struct PySteadyTargetSolver {
    inner: SteadyTargetSolver,
}

#[pymethods]
impl PySteadyTargetSolver {
    #[new]
    #[pyo3(signature = (A, B, C, D, normals, economic, *, tol=1e-10, max_iter=100))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        A: ArrayIn<'_>,
        B: ArrayIn<'_>,
        C: ArrayIn<'_>,
        D: ArrayIn<'_>,
        normals: ArrayIn<'_>,
        economic: PyRef<'_, PyResidualCost>,
        tol: f64,
        max_iter: usize,
    ) -> PyResult<Self> {
        let settings = SqpSettings {
            tol,
            max_iter,
            ..SqpSettings::default()
        };
        let inner = SteadyTargetSolver::new(
            matrix_in("A", &A)?,
            matrix_in("B", &B)?,
            matrix_in("C", &C)?,
            matrix_in("D", &D)?,
            matrix_in("normals", &normals)?,
            economic.inner.clone(),
            settings,
        )
        .map_err(CoreError)?;
        Ok(Self { inner })
    }

    /// Solve for (x*_s, u*_s); returns a dict with status, x, u, cost, iterations.
    #[pyo3(signature = (steady_offsets, p, z_init=None))]
    fn solve<'py>(
        &mut self,
        py: Python<'py>,
        steady_offsets: ArrayIn<'py>,
        p: ArrayIn<'py>,
        z_init: Option<ArrayIn<'py>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let h = vector_in("steady_offsets", &steady_offsets)?;
        let p = vector_in("p", &p)?;
        let z = match z_init {
            Some(z) => Some(vector_in("z_init", &z)?),
            None => None,
        };
        let inner = &mut self.inner;
        let sol = py
            .detach(|| inner.solve(&h, &p, z.as_ref()))
            .map_err(CoreError)?;
        let d = PyDict::new(py);
        d.set_item("status", sol.status.as_str())?;
        d.set_item("x", vector_out(py, &sol.x))?;
        d.set_item("u", vector_out(py, &sol.u))?;
        d.set_item("cost", sol.cost)?;
        d.set_item("iterations", sol.iterations)?;
        Ok(d)
    }
}

/// Add this module's classes and functions to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyQuadraticResidual>()?;
    m.add_class::<PyResidualCost>()?;
    m.add_class::<PyMpcSolver>()?;
    m.add_class::<PySteadyTargetSolver>()?;
    Ok(())
}
