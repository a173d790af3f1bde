//! `rempc._core.MpcSolver` and `SteadyTargetSolver`: the horizon problem and the economic
//! target, built once and solved each step (GIL released). Each solve returns a typed
//! result ([`crate::solution`]).

use nalgebra::DMatrix;
use pyo3::prelude::*;

use rempc_core::mpc::{
    MpcSolver, MpcSpec, OffsetCost, QpMethod, SqpSettings, StageCost, SteadyTargetSolver, Terminal,
};

use crate::convert::{matrix_arg, opt_matrix_arg, vector_arg};
use crate::cost::PyResidualCost;
use crate::errors::core;
use crate::solution::{PyMpcSolution, PyTargetSolution};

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
    // the Python constructor's keyword arguments, one Rust argument each
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        C: &Bound<'_, PyAny>,
        D: &Bound<'_, PyAny>,
        normals: &Bound<'_, PyAny>,
        N: usize,
        stage_cost: &str,
        terminal: &str,
        economic: Option<PyRef<'_, PyResidualCost>>,
        Q: Option<&Bound<'_, PyAny>>,
        R: Option<&Bound<'_, PyAny>>,
        QV: Option<&Bound<'_, PyAny>>,
        RV: Option<&Bound<'_, PyAny>>,
        soft_penalty: f64,
        tol: f64,
        max_iter: usize,
        qp_tol: f64,
        qp_max_iter: u32,
        time_limit_s: Option<f64>,
        warm_start: bool,
        qp_method: &str,
    ) -> PyResult<Self> {
        let qp_method: QpMethod = core(qp_method.parse())?;
        let a = matrix_arg(A, "A", "(n, n)")?;
        let b = matrix_arg(B, "B", "(n, m)")?;
        // Q and R are read only for Tracking (the controllers pass them whatever the cost)
        let weights = match (stage_cost == "tracking", Q, R) {
            (true, Some(q), Some(r)) => {
                Some((matrix_arg(q, "Q", "(n, n)")?, matrix_arg(r, "R", "(m, m)")?))
            }
            _ => None,
        };
        let stage_cost = core(StageCost::from_name(stage_cost, weights))?;
        let terminal: Terminal = core(terminal.parse())?;
        let offset_cost = match (
            opt_matrix_arg(QV, "QV", "(k1, n)")?,
            opt_matrix_arg(RV, "RV", "(k2, m)")?,
        ) {
            (None, None) => None,
            (qv, rv) => Some(OffsetCost {
                qv: qv.unwrap_or_else(|| DMatrix::zeros(0, a.nrows())),
                rv: rv.unwrap_or_else(|| DMatrix::zeros(0, b.ncols())),
            }),
        };
        let spec = MpcSpec {
            a,
            b,
            c: matrix_arg(C, "C", "(l, n)")?,
            d: matrix_arg(D, "D", "(l, m)")?,
            normals: matrix_arg(normals, "normals", "(nf, l)")?,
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
        let inner = core(py.detach(|| MpcSolver::new(spec, settings)))?;
        Ok(Self { inner })
    }

    /// Set the offsets of Y_0 … Y_{N−1} (N, nf) and of Y^s (nf,).
    fn set_offsets(
        &mut self,
        stage_offsets: &Bound<'_, PyAny>,
        steady_offsets: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let st = matrix_arg(stage_offsets, "stage_offsets", "(N, nf)")?;
        let ss = vector_arg(steady_offsets, "steady_offsets", "(nf,)")?;
        core(self.inner.set_offsets(&st, &ss))
    }

    /// Solve one step; every solver outcome is the result's ``status``.
    #[pyo3(signature = (x0, p, x_target, u_target, soft=false))]
    fn solve(
        &mut self,
        py: Python<'_>,
        x0: &Bound<'_, PyAny>,
        p: &Bound<'_, PyAny>,
        x_target: &Bound<'_, PyAny>,
        u_target: &Bound<'_, PyAny>,
        soft: bool,
    ) -> PyResult<PyMpcSolution> {
        let x0 = vector_arg(x0, "x0", "(n,)")?;
        let p = vector_arg(p, "p", "(n_params,)")?;
        let xt = vector_arg(x_target, "x_target", "(n,)")?;
        let ut = vector_arg(u_target, "u_target", "(m,)")?;
        let inner = &mut self.inner;
        let sol = core(py.detach(|| inner.solve(&x0, &p, &xt, &ut, soft)))?;
        Ok(PyMpcSolution::from(sol))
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
    // the Python constructor's arguments, one Rust argument each
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        C: &Bound<'_, PyAny>,
        D: &Bound<'_, PyAny>,
        normals: &Bound<'_, PyAny>,
        economic: PyRef<'_, PyResidualCost>,
        tol: f64,
        max_iter: usize,
    ) -> PyResult<Self> {
        let settings = SqpSettings {
            tol,
            max_iter,
            ..SqpSettings::default()
        };
        let inner = core(SteadyTargetSolver::new(
            matrix_arg(A, "A", "(n, n)")?,
            matrix_arg(B, "B", "(n, m)")?,
            matrix_arg(C, "C", "(l, n)")?,
            matrix_arg(D, "D", "(l, m)")?,
            matrix_arg(normals, "normals", "(nf, l)")?,
            economic.inner.clone(),
            settings,
        ))?;
        Ok(Self { inner })
    }

    /// Solve for (x*_s, u*_s); every solver outcome is the result's ``status``.
    #[pyo3(signature = (steady_offsets, p, z_init=None))]
    fn solve(
        &mut self,
        py: Python<'_>,
        steady_offsets: &Bound<'_, PyAny>,
        p: &Bound<'_, PyAny>,
        z_init: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyTargetSolution> {
        let h = vector_arg(steady_offsets, "steady_offsets", "(nf,)")?;
        let p = vector_arg(p, "p", "(n_params,)")?;
        let z = crate::convert::opt_vector_arg(z_init, "z_init", "(n + m,)")?;
        let inner = &mut self.inner;
        let sol = core(py.detach(|| inner.solve(&h, &p, z.as_ref())))?;
        Ok(PyTargetSolution::from(sol))
    }
}

/// Add the solver classes to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMpcSolver>()?;
    m.add_class::<PySteadyTargetSolver>()?;
    Ok(())
}
