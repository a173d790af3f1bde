//! `rempc._core.MpcSolution` and `TargetSolution`: what a horizon solve and a target solve
//! return, as immutable typed values (not dicts).
//!
//! Both can also be built from Python (keyword arguments), so that another solver of the
//! same problem — the CasADi reference — returns the same type.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use rempc_core::mpc::{MpcSolution, SolveStatus, TargetSolution};

use crate::convert::{matrix_arg, matrix_out, vector_arg, vector_out};
use crate::errors::core;

/// The result of one ``MpcSolver.solve``: the outcome, the plan and the solver's counters.
///
/// Parameters
/// ----------
/// status : {"solved", "max_iterations", "infeasible", "time_limit", "numerical_error"}
/// u : array_like, shape (N, m)
///     Planned inputs.
/// x : array_like, shape (N + 1, n)
///     Planned states, ``x[0]`` the initial state.
/// y : array_like, shape (N, l)
///     Planned outputs ``C x_j + D u_j``.
/// cost : float
///     The controller's own objective of the plan.
/// iterations : int
///     SQP (or NLP) iterations.
/// max_violation : float
///     Worst violation of the hard constraints by the plan.
/// qp_iterations : int
/// solve_time_s : float
/// soft_slack : float
///     ``Σ s`` of the soft problem (0 otherwise).
/// clarabel_qps : int
///     QPs of the solve that clarabel solved (the reduced active-set answer rejected or
///     abandoned, or no reduced form).
///
/// Raises
/// ------
/// InvalidArgumentError
///     Unknown status.
/// DimensionError
///     Inconsistent plan shapes.
#[pyclass(frozen, module = "rempc._core", name = "MpcSolution")]
pub struct PyMpcSolution {
    inner: MpcSolution,
}

impl From<MpcSolution> for PyMpcSolution {
    fn from(inner: MpcSolution) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl PyMpcSolution {
    #[new]
    #[pyo3(signature = (*, status, u, x, y, cost, iterations, max_violation, qp_iterations=0,
        solve_time_s=0.0, soft_slack=0.0, clarabel_qps=0))]
    // the Python constructor's keyword arguments, one Rust argument each
    #[allow(clippy::too_many_arguments)]
    fn new(
        status: &str,
        u: &Bound<'_, PyAny>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        cost: f64,
        iterations: usize,
        max_violation: f64,
        qp_iterations: usize,
        solve_time_s: f64,
        soft_slack: f64,
        clarabel_qps: usize,
    ) -> PyResult<Self> {
        let inner = MpcSolution {
            status: core(status.parse())?,
            u: matrix_arg(u, "u", "(N, m)")?,
            x: matrix_arg(x, "x", "(N + 1, n)")?,
            y: matrix_arg(y, "y", "(N, l)")?,
            cost,
            iterations,
            qp_iterations,
            solve_time_s,
            max_violation,
            soft_slack,
            clarabel_qps,
        };
        core(inner.check_shapes())?;
        Ok(Self { inner })
    }

    /// The outcome: ``"solved"``, ``"max_iterations"``, ``"infeasible"``, ``"time_limit"``
    /// or ``"numerical_error"``.
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.as_str()
    }

    /// Planned inputs, shape (N, m) (a copy).
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.u)
    }

    /// Planned states, shape (N + 1, n), ``x[0]`` the initial state (a copy).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.x)
    }

    /// Planned outputs ``y_j = C x_j + D u_j``, shape (N, l) (a copy).
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.y)
    }

    /// The controller's own objective of the plan: stage costs, offset cost and (soft)
    /// the slack penalty.
    #[getter]
    fn cost(&self) -> f64 {
        self.inner.cost
    }

    /// SQP iterations (1 for the Tracking QP).
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Iterations of every QP of the solve.
    #[getter]
    fn qp_iterations(&self) -> usize {
        self.inner.qp_iterations
    }

    /// QPs of the solve that clarabel solved.
    #[getter]
    fn clarabel_qps(&self) -> usize {
        self.inner.clarabel_qps
    }

    /// Wall clock of the solve, seconds.
    #[getter]
    fn solve_time_s(&self) -> f64 {
        self.inner.solve_time_s
    }

    /// Worst violation of the hard constraints (dynamics, outputs, terminal) by the plan.
    #[getter]
    fn max_violation(&self) -> f64 {
        self.inner.max_violation
    }

    /// ``Σ s`` of the soft problem's output slacks (0 for the hard problem).
    #[getter]
    fn soft_slack(&self) -> f64 {
        self.inner.soft_slack
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "MpcSolution(status={:?}, N={}, cost={}, iterations={}, max_violation={:e})",
            s.status.as_str(),
            s.u.nrows(),
            s.cost,
            s.iterations,
            s.max_violation
        )
    }
}

/// The result of one ``SteadyTargetSolver.solve``: the economic steady state
/// ``(x*_s, u*_s)``.
///
/// Parameters
/// ----------
/// status : {"solved", "max_iterations", "infeasible", "time_limit", "numerical_error"}
/// x : array_like, shape (n,)
/// u : array_like, shape (m,)
/// cost : float
///     ``l(x*_s, u*_s, p)``.
/// iterations : int
///
/// Raises
/// ------
/// InvalidArgumentError
///     Unknown status.
#[pyclass(frozen, module = "rempc._core", name = "TargetSolution")]
pub struct PyTargetSolution {
    inner: TargetSolution,
}

impl From<TargetSolution> for PyTargetSolution {
    fn from(inner: TargetSolution) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl PyTargetSolution {
    #[new]
    #[pyo3(signature = (*, status, x, u, cost, iterations))]
    fn new(
        status: &str,
        x: &Bound<'_, PyAny>,
        u: &Bound<'_, PyAny>,
        cost: f64,
        iterations: usize,
    ) -> PyResult<Self> {
        let status: SolveStatus = core(status.parse())?;
        Ok(Self {
            inner: TargetSolution {
                status,
                x: vector_arg(x, "x", "(n,)")?,
                u: vector_arg(u, "u", "(m,)")?,
                cost,
                iterations,
            },
        })
    }

    /// The outcome (as for ``MpcSolution.status``; ``"infeasible"``: ``Z_s`` is empty).
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.as_str()
    }

    /// ``x*_s``, shape (n,) (a copy).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.x)
    }

    /// ``u*_s``, shape (m,) (a copy).
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.u)
    }

    /// ``l(x*_s, u*_s, p)``.
    #[getter]
    fn cost(&self) -> f64 {
        self.inner.cost
    }

    /// SQP (or NLP) iterations.
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "TargetSolution(status={:?}, cost={}, iterations={})",
            s.status.as_str(),
            s.cost,
            s.iterations
        )
    }
}

/// Add the result classes to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMpcSolution>()?;
    m.add_class::<PyTargetSolution>()?;
    Ok(())
}
