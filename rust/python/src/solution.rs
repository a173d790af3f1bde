//! `rempc._core.MpcSolution`, `TargetSolution` and `StepOutcome`: what a horizon solve, a
//! target solve and a whole controller step return, as immutable typed values (not dicts
//! or bare tuples).
//!
//! The first two can also be built from Python (keyword arguments), so that another solver of
//! the same problem — the CasADi backend, `rempc.backends.casadi` — returns the same type.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyIterator, PyTuple};

use rempc_core::mpc::{MpcSolution, SolveStatus, StepOutcome, StepStatus, TargetSolution};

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

/// A step status as the controllers report it (an injected failure under the name the test
/// seam asked for).
fn status_word(status: StepStatus, injected_as: &str) -> String {
    match status {
        StepStatus::Solver(s) => s.as_str().to_string(),
        StepStatus::Injected => injected_as.to_string(),
        StepStatus::TargetInfeasible => "target_infeasible".to_string(),
        StepStatus::TargetFailed => "numerical_error".to_string(),
    }
}

/// What one ``HorizonStep.step`` did: the statuses, the applied plan (absolute units), the
/// target, the recovered disturbance and the plan's certificate.
///
/// It also unpacks, in the order of its attributes, as the 16-tuple ``HorizonStep.step``
/// returned before it was typed.
#[pyclass(frozen, name = "StepOutcome", module = "rempc._core")]
pub struct PyStepOutcome {
    status: String,
    hard_status: Option<String>,
    inner: StepOutcome,
}

impl PyStepOutcome {
    /// The outcome of a step whose injected failures report `injected_as`.
    pub(crate) fn new(inner: StepOutcome, injected_as: &str) -> Self {
        Self {
            status: status_word(inner.status, injected_as),
            hard_status: inner.hard_status.map(|h| status_word(h, injected_as)),
            inner,
        }
    }
}

#[pymethods]
impl PyStepOutcome {
    /// The step's status: the solver's (``"solved"``, ``"infeasible"``, …),
    /// ``"target_infeasible"``, or the injected failure's.
    #[getter]
    fn status(&self) -> &str {
        &self.status
    }

    /// What was applied: ``"none"``, ``"candidate"``, ``"soft"`` or ``"hold"``.
    #[getter]
    fn fallback(&self) -> &'static str {
        self.inner.fallback.as_str()
    }

    /// The hard solve's status (None when nothing was solved).
    #[getter]
    fn hard_status(&self) -> Option<&str> {
        self.hard_status.as_deref()
    }

    /// Applied plan's inputs, shape (N, m), absolute (a copy).
    #[getter]
    fn u_pred<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.u)
    }

    /// Applied plan's states, shape (N + 1, n), absolute (a copy).
    #[getter]
    fn x_pred<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.x)
    }

    /// Applied plan's outputs, shape (N, l), absolute (a copy).
    #[getter]
    fn y_pred<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.y)
    }

    /// The controller's objective of the applied plan (NaN when the target failed).
    #[getter]
    fn cost(&self) -> f64 {
        self.inner.cost
    }

    /// ``x*_s``, absolute (NaN when the target failed).
    #[getter]
    fn x_target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.x_target)
    }

    /// ``u*_s``, absolute (NaN when the target failed).
    #[getter]
    fn u_target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.inner.u_target)
    }

    /// SQP iterations of the applied solve (0 for a fallback).
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Wall time of the solver calls, s.
    #[getter]
    fn solve_time_s(&self) -> f64 {
        self.inner.solve_time_s
    }

    /// The recovered disturbance, model coordinates (None at the first step).
    #[getter]
    fn w<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.w.as_ref().map(|w| vector_out(py, w))
    }

    /// Whether ``w`` lies in W (None at the first step).
    #[getter]
    #[allow(non_snake_case)]
    fn w_in_W(&self) -> Option<bool> {
        self.inner.w_in_w
    }

    /// The applied plan's certificate ``(dynamics, outputs, terminal)``.
    #[getter]
    fn certificate(&self) -> (f64, f64, f64) {
        let c = &self.inner.certificate;
        (c.dynamics, c.outputs, c.terminal)
    }

    /// ``(qp_iterations, soft_slack, max_violation, clarabel_qps)`` of the last solver call
    /// (None when nothing was solved).
    #[getter]
    fn last_solve(&self) -> Option<(usize, f64, f64, usize)> {
        self.inner.last_solve
    }

    /// Injected failures this step consumed.
    #[getter]
    fn injected(&self) -> usize {
        self.inner.injected
    }

    /// The observer's state estimate after its update, model coordinates (``step_measured``
    /// only; None otherwise).
    #[getter]
    fn x_hat<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .observer
            .as_ref()
            .map(|o| vector_out(py, &o.x_hat))
    }

    /// The observer's disturbance estimate d̂ (``step_measured`` only; None otherwise).
    #[getter]
    fn d_hat<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .observer
            .as_ref()
            .map(|o| vector_out(py, &o.d_hat))
    }

    /// The measurement's innovation ``y − ŷ`` (``step_measured`` only; None otherwise).
    #[getter]
    fn innovation<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .observer
            .as_ref()
            .map(|o| vector_out(py, &o.innovation))
    }

    /// Whether the innovation stayed inside the observer's bound (``step_measured`` only).
    #[getter]
    fn innovation_ok(&self) -> Option<bool> {
        self.inner.observer.as_ref().map(|o| o.innovation_ok)
    }

    fn __len__(&self) -> usize {
        16
    }

    /// The attributes in order, so that the outcome unpacks as the former tuple.
    fn __iter__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyIterator>> {
        let py = slf.py();
        let me = slf.get();
        let items: [Bound<'py, PyAny>; 16] = [
            me.status().into_pyobject(py)?.into_any(),
            me.fallback().into_pyobject(py)?.into_any(),
            me.hard_status().into_pyobject(py)?.into_any(),
            me.u_pred(py).into_any(),
            me.x_pred(py).into_any(),
            me.y_pred(py).into_any(),
            me.cost().into_pyobject(py)?.into_any(),
            me.x_target(py).into_any(),
            me.u_target(py).into_any(),
            me.iterations().into_pyobject(py)?.into_any(),
            me.solve_time_s().into_pyobject(py)?.into_any(),
            me.w(py).into_pyobject(py)?.into_any(),
            me.w_in_W().into_pyobject(py)?.into_any(),
            me.certificate().into_pyobject(py)?.into_any(),
            me.last_solve().into_pyobject(py)?.into_any(),
            me.injected().into_pyobject(py)?.into_any(),
        ];
        PyTuple::new(py, items)?.try_iter()
    }

    fn __repr__(&self) -> String {
        format!(
            "StepOutcome(status={:?}, fallback={:?}, cost={}, iterations={})",
            self.status,
            self.inner.fallback.as_str(),
            self.inner.cost,
            self.inner.iterations
        )
    }
}

/// Add the result classes to `rempc._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMpcSolution>()?;
    m.add_class::<PyTargetSolution>()?;
    m.add_class::<PyStepOutcome>()?;
    Ok(())
}
