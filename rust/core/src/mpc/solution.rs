//! The outcome of a solve: the statuses, the one table that maps clarabel's onto them, and
//! the result types of the horizon problem and of the steady target.

use clarabel::solver::SolverStatus as ClarabelStatus;
use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// The outcome of a solve (not an error: every outcome is reported this way).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveStatus {
    /// Converged to the stated tolerance.
    Solved,
    /// The SQP (or a QP) hit its iteration limit; the plan is the last feasible iterate.
    MaxIterations,
    /// The problem (a QP of it) is infeasible.
    Infeasible,
    /// The wall-clock limit was reached.
    TimeLimit,
    /// The QP solver or the line search failed numerically.
    NumericalError,
}

impl SolveStatus {
    /// Every status, in the order of the enum.
    pub const ALL: [SolveStatus; 5] = [
        SolveStatus::Solved,
        SolveStatus::MaxIterations,
        SolveStatus::Infeasible,
        SolveStatus::TimeLimit,
        SolveStatus::NumericalError,
    ];

    /// The status as a lower-case word (`"solved"`, `"max_iterations"`, `"infeasible"`,
    /// `"time_limit"`, `"numerical_error"`), as the Python bindings report it.
    pub fn as_str(&self) -> &'static str {
        match self {
            SolveStatus::Solved => "solved",
            SolveStatus::MaxIterations => "max_iterations",
            SolveStatus::Infeasible => "infeasible",
            SolveStatus::TimeLimit => "time_limit",
            SolveStatus::NumericalError => "numerical_error",
        }
    }
}

impl std::str::FromStr for SolveStatus {
    type Err = Error;

    /// The inverse of [`SolveStatus::as_str`].
    fn from_str(word: &str) -> Result<Self> {
        SolveStatus::ALL
            .into_iter()
            .find(|s| s.as_str() == word)
            .ok_or_else(|| {
                let words: Vec<_> = SolveStatus::ALL.iter().map(|s| s.as_str()).collect();
                Error::invalid("status", format!("expected one of {words:?}, got {word:?}"))
            })
    }
}

/// The one table from clarabel's statuses to [`SolveStatus`].
pub fn map_clarabel_status(status: ClarabelStatus) -> SolveStatus {
    match status {
        ClarabelStatus::Solved | ClarabelStatus::AlmostSolved => SolveStatus::Solved,
        ClarabelStatus::PrimalInfeasible
        | ClarabelStatus::DualInfeasible
        | ClarabelStatus::AlmostPrimalInfeasible
        | ClarabelStatus::AlmostDualInfeasible => SolveStatus::Infeasible,
        ClarabelStatus::MaxIterations => SolveStatus::MaxIterations,
        ClarabelStatus::MaxTime => SolveStatus::TimeLimit,
        ClarabelStatus::NumericalError
        | ClarabelStatus::InsufficientProgress
        | ClarabelStatus::Unsolved
        | ClarabelStatus::CallbackTerminated => SolveStatus::NumericalError,
    }
}

/// The result of one [`super::MpcSolver::solve`].
#[derive(Clone, Debug)]
pub struct MpcSolution {
    /// The outcome.
    pub status: SolveStatus,
    /// Planned inputs, `N × m` (rows = stages).
    pub u: DMatrix<f64>,
    /// Planned states, `(N+1) × n` (`x_0 = x̂ … x_N`).
    pub x: DMatrix<f64>,
    /// Planned outputs `y_j = C x_j + D u_j`, `N × l`.
    pub y: DMatrix<f64>,
    /// The controller's own objective at the solution: stage costs + `V_O` (+ `ρ Σ s` when soft).
    pub cost: f64,
    /// SQP iterations (1 for Tracking).
    pub iterations: usize,
    /// Total interior-point iterations.
    pub qp_iterations: usize,
    /// Wall clock of `solve()` in seconds.
    pub solve_time_s: f64,
    /// Worst violation of the hard constraints (dynamics, outputs, terminal) by the returned plan, ≥ 0.
    pub max_violation: f64,
    /// `Σ max(s, 0)` when soft (0 otherwise).
    pub soft_slack: f64,
    /// QPs of this solve that clarabel solved (0 when every QP was the reduced active-set
    /// method's; see [`super::QpMethod`]).
    pub clarabel_qps: usize,
}

impl MpcSolution {
    /// A plan built elsewhere (another solver of the same problem) has consistent shapes:
    /// `u` has `N ≥ 1` rows, `x` has `N + 1` and `y` has `N`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] naming the inconsistent plan.
    pub fn check_shapes(&self) -> Result<()> {
        let nn = self.u.nrows();
        if nn == 0 {
            return Err(Error::dim("u", "(N, m) with N ≥ 1", "(0, m)"));
        }
        crate::check::shape("x", &self.x, nn + 1, self.x.ncols())?;
        crate::check::shape("y", &self.y, nn, self.y.ncols())
    }
}

/// The economic steady-state target.
#[derive(Clone, Debug)]
pub struct TargetSolution {
    /// The outcome.
    pub status: SolveStatus,
    /// `x*_s` (n).
    pub x: DVector<f64>,
    /// `u*_s` (m).
    pub u: DVector<f64>,
    /// `l(x*_s, u*_s, p)`.
    pub cost: f64,
    /// SQP iterations.
    pub iterations: usize,
}
