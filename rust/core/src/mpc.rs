//! The MPC horizon problem: built once, updated and solved each step (Gauss–Newton SQP, clarabel).
//!
//! # The horizon problem (controllers.md §4)
//!
//! Decision variables, stage-interleaved for a banded KKT system:
//! `v = [u_0, x_1, u_1, x_2, …, u_{N−1}, x_N, t_x, t_u, s]` where `x_0 = x̂` is fixed,
//! `t_x ∈ R^{k1}`, `t_u ∈ R^{k2}` are the slacks of the 1-norm offset cost and `s ≥ 0` the
//! output-constraint slacks of the soft problem. Constraints:
//!
//! ```text
//!   x_{j+1} = A x_j + B u_j                      j = 0 … N−1
//!   H (C x_j + D u_j) ≤ h_j (+ s_j when soft)    j = 0 … N−1
//!   SteadyState:  (A − I) x_N + B u_{N−1} = 0,  H (C x_N + D u_{N−1}) ≤ h_s (+ s_N when soft)
//!   Fixed:        x_N = x*_s
//!   offset:       −t_x ≤ Q_V (x_N − x*_s) ≤ t_x,   −t_u ≤ R_V (u_{N−1} − u*_s) ≤ t_u
//! ```
//!
//! The objective is `Σ_j ℓ_j(ζ_j) + 1ᵀt_x + 1ᵀt_u + ρ 1ᵀs`, with `ζ_j` an affine function of
//! `v`: `ζ_j = z_j` (Economic), `ζ_j = z_j − z_a + z*_s` (EconomicShifted, `z_a = (x_N, u_{N−1})`),
//! `ζ_j = z_j − z_a` with `ℓ = ‖·‖²_{diag(Q,R)}` (Tracking).
//!
//! # Gauss–Newton SQP
//!
//! With `ℓ(ζ) = Σ_i w_i r_i(ζ)²` and `J_i = ∇r_i`, the model at the iterate `v_k` is
//! `f(v_k) + ∇f(v_k)ᵀd + ½ dᵀ(G + μI)d`, `∇f = 2Σ w_i r_i J_i + c_lin`, `G = 2Σ w_i J_iJ_iᵀ ⪰ 0`,
//! and `μ = 1e-9` a proximal regularisation (it makes each QP strictly convex and vanishes at a
//! fixed point `d = 0`, so it does not move the solution). The QP is posed in the absolute
//! variable `w = v_k + d`: `min ½wᵀPw + (∇f − Pv_k)ᵀw` subject to the (linear) constraints, so
//! that only `P`'s values and `q` change between iterations, never the constraint data.
//! The first QP (from the shifted previous plan, which may be infeasible for the new `x̂`) is
//! accepted whole; from then on every iterate is feasible and the step is globalised by Armijo
//! backtracking on the true objective (convex combinations of feasible points stay feasible).
//! Stop when the relative decrease is `≤ tol` and either `‖d‖∞ ≤ tol (1 + ‖v‖∞)` or the
//! predicted decrease `−∇fᵀd ≤ tol (1 + |f|)` (first-order stationarity: a cost blind to some
//! variable leaves a flat direction along which the QP step is only noise).
//!
//! Inexact SQP with a model certificate: after a full step to the QP solution `w`, compare the
//! true gradient `∇f(w)` with the QP model's `∇f(v_k) + (G + μI)(w − v_k)`. The QP's
//! multipliers make `w` a KKT point of the model with the real (linear) constraints, so the
//! gap is exactly the real problem's stationarity residual: when `‖D(∇f(w) − g_model)‖∞ ≤
//! max(tol, qp_tol)·(1 + ‖D∇f(w)‖∞)` (`D` the variable scaling) after a QP solved at `qp_tol`,
//! the SQP stops without a confirming QP. QPs whose model is still inaccurate (relative gap
//! above [`TIGHTEN_MISMATCH`], e.g. the first one from the shifted plan) run at the looser
//! [`INTERMEDIATE_QP_TOL`]; the step-based stop above only ends the SQP after a tight QP.
//!
//! Tracking is a pure QP: solved once.
//!
//! With the reduced active-set QPs a warm step allocates nothing but the returned plan
//! (`u`, `x`, `y`): every buffer, the stage Hessians' eigen-decompositions (cyclic Jacobi in
//! place) included, lives in the solver (tests/mpc_alloc.rs).
//!
//! # The QP solver
//!
//! With [`QpMethod::ActiveSet`] (the default) each QP is solved in reduced form: the
//! equality rows eliminated by a null-space basis built once, the small dense QP left solved
//! by an active-set method warm-started from the previous QP's active set
//! (the private module `reduced`); an answer is accepted only if it satisfies every original row to
//! [`ACTIVE_SET_FEAS_TOL`] relative to the row's own terms, otherwise (and for the soft
//! problem, whose reduced form is too large for dense algebra) clarabel solves the QP.
//! [`QpMethod::Clarabel`] uses clarabel for every QP. The exact answers of the active-set
//! method count as "tight" QPs for the stopping tests below.
//!
//! The clarabel problem is built once per solver (sparsity of `P` = the union of every
//! Gauss–Newton coupling, i.e. a dense block over the variables of each `ζ_j`, plus the diagonal);
//! each step updates `b` (x̂, targets, offsets), and each SQP iteration `P`'s values and `q`.
//! Presolve and zero-dropping are off so that data updates are always accepted.

// dense index loops over small matrices read better than iterator chains here
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus as ClarabelStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

use crate::check;
use crate::cost::ResidualCost;
use crate::error::{Error, Result};
use crate::qp::kernels::sym_upper_mul_acc;
use crate::qp::reduced::ReducedQp;
pub use crate::tolerances::{
    ACTIVE_SET_FEAS_TOL, GN_REGULARISATION, INTERMEDIATE_QP_TOL, TIGHTEN_MISMATCH,
};
use crate::tolerances::{FEATURE_RANK_TOL, JACOBI_OFF_DIAGONAL_TOL, VARIABLE_SCALE_RANGE};

/// The stage cost of the horizon problem.
#[derive(Clone, Debug)]
pub enum StageCost {
    /// `Σ_j l(z_j, p)`: CT-EMPC / CT-EMPC-D.
    Economic,
    /// `Σ_j l(z_j − z_a + z*_s, p)`: the shifted cost `l_t` of CT-TEMPC / TEMPC (`z_a = (x_N, u_{N−1})`).
    EconomicShifted,
    /// `Σ_j ‖x_j − x_a‖²_Q + ‖u_j − u_a‖²_R`: CT-TMPC (a pure QP, no SQP iterations).
    Tracking {
        /// State weight `Q` (n × n, symmetric positive semidefinite).
        q: DMatrix<f64>,
        /// Input weight `R` (m × m, symmetric positive semidefinite).
        r: DMatrix<f64>,
    },
}

/// The terminal condition of the horizon problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Terminal {
    /// No terminal constraint (CT-EMPC).
    Free,
    /// `x_N = A x_N + B u_{N−1}` and `C x_N + D u_{N−1} ∈ Y^s` (TEMPC-type).
    SteadyState,
    /// `x_N = x*_s` (CT-EMPC-D).
    Fixed,
}

/// The 1-norm offset cost `V_O = ‖Q_V (x_a − x*_s)‖₁ + ‖R_V (u_a − u*_s)‖₁` (by slack variables).
#[derive(Clone, Debug)]
pub struct OffsetCost {
    /// `Q_V` (k1 × n).
    pub qv: DMatrix<f64>,
    /// `R_V` (k2 × m).
    pub rv: DMatrix<f64>,
}

/// Everything that defines a horizon problem except the per-step data.
#[derive(Clone, Debug)]
pub struct MpcSpec {
    /// `A` (n × n).
    pub a: DMatrix<f64>,
    /// `B` (n × m).
    pub b: DMatrix<f64>,
    /// `C` (l × n).
    pub c: DMatrix<f64>,
    /// `D` (l × m).
    pub d: DMatrix<f64>,
    /// Facet normals `H` of the output sets (nf × l); offsets are set by [`MpcSolver::set_offsets`].
    pub normals: DMatrix<f64>,
    /// Horizon `N ≥ 1`.
    pub horizon: usize,
    /// The stage cost.
    pub stage_cost: StageCost,
    /// The terminal condition.
    pub terminal: Terminal,
    /// The offset cost, if any (`z_a = (x_N, u_{N−1})` whatever the terminal condition).
    pub offset_cost: Option<OffsetCost>,
    /// The economic cost, required for the economic stage costs (dimension n + m).
    pub economic: Option<ResidualCost>,
    /// Exact L1 penalty `ρ > 0` on the output slacks of the soft problem, e.g. 1e4.
    pub soft_penalty: f64,
}

/// Tolerances and limits of the SQP and of each QP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SqpSettings {
    /// Stop when `‖Δz‖∞ ≤ tol (1 + ‖z‖∞)` and the relative cost decrease is `≤ tol`.
    pub tol: f64,
    /// Maximum number of SQP iterations.
    pub max_iter: usize,
    /// clarabel's `tol_gap_abs`, `tol_gap_rel` and `tol_feas`.
    pub qp_tol: f64,
    /// clarabel's iteration limit per QP.
    pub qp_max_iter: u32,
    /// Wall-clock limit of one solve in seconds (`f64::INFINITY` = none).
    pub time_limit_s: f64,
    /// Start the SQP from the shifted previous solution.
    pub warm_start: bool,
    /// How each QP is solved (see [`QpMethod`]).
    pub qp_method: QpMethod,
}

/// The QP solver inside the SQP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpMethod {
    /// The equality rows eliminated by a null-space basis and the small dense QP left solved
    /// by an active-set method warm-started from the previous active set; every answer is
    /// checked against the original constraints and clarabel takes over when the dense
    /// solve fails or the reduced problem is too large (e.g. the soft problem).
    ActiveSet,
    /// clarabel's interior point on the sparse problem, always.
    Clarabel,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            max_iter: 50,
            qp_tol: 1e-9,
            qp_max_iter: 100,
            time_limit_s: f64::INFINITY,
            warm_start: true,
            qp_method: QpMethod::ActiveSet,
        }
    }
}

impl SqpSettings {
    fn validate(&self) -> Result<()> {
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(Error::invalid(
                "tol",
                format!("must be finite and > 0, got {}", self.tol),
            ));
        }
        if !(self.qp_tol.is_finite() && self.qp_tol > 0.0) {
            return Err(Error::invalid(
                "qp_tol",
                format!("must be finite and > 0, got {}", self.qp_tol),
            ));
        }
        if self.max_iter == 0 {
            return Err(Error::invalid("max_iter", "must be ≥ 1"));
        }
        if self.qp_max_iter == 0 {
            return Err(Error::invalid("qp_max_iter", "must be ≥ 1"));
        }
        if self.time_limit_s.is_nan() || self.time_limit_s <= 0.0 {
            return Err(Error::invalid(
                "time_limit_s",
                format!("must be > 0, got {}", self.time_limit_s),
            ));
        }
        Ok(())
    }

    fn clarabel(&self) -> DefaultSettings<f64> {
        DefaultSettings::<f64> {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            max_iter: self.qp_max_iter,
            time_limit: self.time_limit_s,
            tol_gap_abs: self.qp_tol,
            tol_gap_rel: self.qp_tol,
            tol_feas: self.qp_tol,
            ..Default::default()
        }
    }
}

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

/// The result of one [`MpcSolver::solve`].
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
    /// `Σ s` when soft (0 otherwise).
    pub soft_slack: f64,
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

// ------------------------------------------------------------------------------------------------
// The generic engine: one clarabel problem, affine stage arguments, Gauss–Newton assembly.

/// `ζ = Σ coef · v[globals[pos]] + konst`, component by component.
#[derive(Clone, Debug)]
struct StageMap {
    globals: Vec<usize>,
    terms: Vec<Vec<(usize, f64)>>,
    konst: Vec<f64>,
    /// Upper pairs (a ≤ b in local positions, packed b(b+1)/2 + a) → index into P's values.
    pair_idx: Vec<usize>,
}

impl StageMap {
    /// Build from `(component, global, coef)` triples, merging repeated variables.
    fn new(nz: usize, raw: &[(usize, usize, f64)]) -> Self {
        let mut globals: Vec<usize> = raw.iter().map(|t| t.1).collect();
        globals.sort_unstable();
        globals.dedup();
        let mut terms = vec![Vec::<(usize, f64)>::new(); nz];
        for &(k, g, coef) in raw {
            let pos = globals.partition_point(|&x| x < g);
            match terms[k].iter_mut().find(|t| t.0 == pos) {
                Some(t) => t.1 += coef,
                None => terms[k].push((pos, coef)),
            }
        }
        for t in terms.iter_mut() {
            t.retain(|x| x.1 != 0.0);
        }
        Self {
            globals,
            terms,
            konst: vec![0.0; nz],
            pair_idx: Vec::new(),
        }
    }

    fn zeta(&self, v: &[f64], out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            let mut s = self.konst[k];
            for &(pos, coef) in &self.terms[k] {
                s += coef * v[self.globals[pos]];
            }
            *o = s;
        }
    }

    /// `out[pos] = Σ_k g[k] ∂ζ_k/∂v[globals[pos]]`.
    fn pull_back(&self, g: &[f64], out: &mut [f64]) {
        out[..self.globals.len()].iter_mut().for_each(|x| *x = 0.0);
        for (k, terms) in self.terms.iter().enumerate() {
            for &(pos, coef) in terms {
                out[pos] += coef * g[k];
            }
        }
    }
}

/// Upper-triangular CSC pattern builder with a (row, col) → value-index lookup.
struct Pattern {
    colptr: Vec<usize>,
    rowval: Vec<usize>,
}

impl Pattern {
    fn new(nv: usize, mut entries: Vec<(usize, usize)>) -> Self {
        for e in entries.iter_mut() {
            if e.0 > e.1 {
                *e = (e.1, e.0);
            }
        }
        entries.sort_unstable_by_key(|&(r, c)| (c, r));
        entries.dedup();
        let mut colptr = vec![0; nv + 1];
        for &(_, c) in &entries {
            colptr[c + 1] += 1;
        }
        for c in 0..nv {
            colptr[c + 1] += colptr[c];
        }
        Self {
            colptr,
            rowval: entries.iter().map(|e| e.0).collect(),
        }
    }

    fn index(&self, r: usize, c: usize) -> usize {
        let (r, c) = if r > c { (c, r) } else { (r, c) };
        let col = &self.rowval[self.colptr[c]..self.colptr[c + 1]];
        // every queried entry was inserted when the pattern was built
        self.colptr[c] + col.partition_point(|&x| x < r)
    }
}

/// Triplet list for the constraint matrix.
#[derive(Default)]
struct Triplets {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
}

impl Triplets {
    fn push(&mut self, i: usize, j: usize, v: f64) {
        if v != 0.0 {
            self.i.push(i);
            self.j.push(j);
            self.v.push(v);
        }
    }
    /// Add the block `scale · M` at (row0, col0).
    fn block(&mut self, row0: usize, col0: usize, m: &DMatrix<f64>, scale: f64) {
        for c in 0..m.ncols() {
            for r in 0..m.nrows() {
                self.push(row0 + r, col0 + c, scale * m[(r, c)]);
            }
        }
    }
}

/// `P += scale · Mᵀ H M` (upper entries) for a stage map `M = ∂ζ/∂v_local`, where `H` is
/// supported on `act × act` (`h` is the `|act| × |act|` block).
fn add_local(p_nz: &mut [f64], st: &StageMap, act: &[usize], h: &DMatrix<f64>, scale: f64) {
    for (i1, &k1) in act.iter().enumerate() {
        for (i2, &k2) in act.iter().enumerate() {
            let hk = h[(i1, i2)];
            if hk == 0.0 {
                continue;
            }
            for &(pa, ca) in &st.terms[k1] {
                for &(pb, cb) in &st.terms[k2] {
                    if pa <= pb {
                        p_nz[st.pair_idx[pb * (pb + 1) / 2 + pa]] += scale * hk * ca * cb;
                    }
                }
            }
        }
    }
}

/// The components of `ζ` the stage Hessian can touch: those of `W`'s nonzero rows (Tracking),
/// or every component some weighted residual depends on (its gradient `2 Q_i ζ + q_i` and its
/// curvature `Q_i` vanish elsewhere, so the Hessian is exactly zero outside `act × act`).
/// Building `P`'s pattern on this support only keeps structural zeros out of the KKT factor.
fn active_components(
    nz: usize,
    econ: Option<&ResidualCost>,
    track_w: Option<&DMatrix<f64>>,
) -> Vec<usize> {
    (0..nz)
        .filter(|&k| {
            if let Some(w) = track_w {
                return (0..nz).any(|j| w[(k, j)] != 0.0 || w[(j, k)] != 0.0);
            }
            econ.is_some_and(|c| {
                c.residual_terms().iter().any(|r| {
                    r.weight() != 0.0
                        && (r.q_vec()[k] != 0.0
                            || (0..nz)
                                .any(|j| r.q_mat()[(k, j)] != 0.0 || r.q_mat()[(j, k)] != 0.0))
                })
            })
        })
        .collect()
}

struct SqpOutcome {
    status: SolveStatus,
    iterations: usize,
    qp_iterations: usize,
}

/// One clarabel problem with Gauss–Newton (or fixed quadratic) stage costs.
struct Engine {
    nv: usize,
    stages: Vec<StageMap>,
    econ: Option<ResidualCost>,
    /// Fixed quadratic stage weight (Tracking): ℓ(ζ) = ζᵀWζ.
    track_w: Option<DMatrix<f64>>,
    lin: Vec<f64>,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    p_nz: Vec<f64>,
    p_const: Vec<f64>,
    diag_idx: Vec<usize>,
    mu: f64,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    a_nz: Vec<f64>,
    n_eq: usize,
    n_ineq: usize,
    b: Vec<f64>,
    /// Column scaling `D` of the QP: clarabel sees `ṽ = D⁻¹ v`, `A D ṽ + s = b`
    /// (see [`Engine::set_scaling`]).
    col_scale: Vec<f64>,
    /// Scratch for the scaled P values, q and b handed to clarabel.
    p_scaled: Vec<f64>,
    q_scaled: Vec<f64>,
    b_scaled: Vec<f64>,
    solver: DefaultSolver<f64>,
    // scratch
    q: Vec<f64>,
    grad: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
    trial: Vec<f64>,
    zeta: Vec<f64>,
    gz: Vec<f64>,
    gloc: Vec<f64>,
    /// The last QP model's gradient at its own solution, `∇f(v) + P (w − v)`.
    g_model: Vec<f64>,
    /// The QP tolerance clarabel currently holds (intermediate QPs run looser).
    qp_tol_now: f64,
    /// Components of ζ the stage Hessian lives on (see [`active_components`]).
    act: Vec<usize>,
    /// The stage Hessian on `act × act`.
    hz: DMatrix<f64>,
    /// Tracking weight restricted to `act × act`.
    track_w_act: DMatrix<f64>,
    /// The reduced dense form of the QP (None: clarabel only).
    reduced: Option<ReducedQp>,
    /// Per stage, the factor `F_s` (rank × |act|, row-major, `hrank[s]` rows) of the stage
    /// Hessian of the last [`Engine::assemble_gn`], and whether `p_nz` is exactly
    /// `p_const + μ I + Σ_s M_sᵀF_sᵀF_sM_s` (every other writer of `p_nz`,
    /// [`Engine::reset_p_to_base`] and [`Engine::set_diagonal_qp`], clears it).
    hfac: Vec<f64>,
    hrank: Vec<usize>,
    lowrank_valid: bool,
    /// Scratch of the stage Hessian's eigen-decomposition (|act|² twice, |act|).
    eig_a: DMatrix<f64>,
    eig_v: DMatrix<f64>,
    eig_w: Vec<f64>,
    /// The last QP was solved by the dense active-set method (exactly, not to a tolerance).
    last_qp_exact: bool,
    /// `p_nz` holds the fixed P (+ μ I) for the current scaling (Tracking).
    fixed_p_set: bool,
    /// Rows of `A` without a single nonzero.
    a_row_empty: Vec<bool>,
    /// Scratch of one entry per constraint row (row values, row magnitudes).
    gz_rows: Vec<f64>,
    row_mag: Vec<f64>,
    /// clarabel's copy of P is older than `p_nz` (the dense path solved since).
    clarabel_p_stale: bool,
}

impl Engine {
    /// Build the clarabel problem. `stages`' pair indices are filled here.
    #[allow(clippy::too_many_arguments)]
    fn new(
        nv: usize,
        mut stages: Vec<StageMap>,
        econ: Option<ResidualCost>,
        track_w: Option<DMatrix<f64>>,
        lin: Vec<f64>,
        trip: Triplets,
        n_eq: usize,
        n_ineq: usize,
        settings: &SqpSettings,
    ) -> Result<Self> {
        let nz_stage = stages.first().map_or(0, |s| s.konst.len());
        let act = active_components(nz_stage, econ.as_ref(), track_w.as_ref());
        // P's pattern: the diagonal plus, per stage, every pair of variables two active
        // components of ζ reach (the Hessian is dense on act × act at worst)
        let mut entries: Vec<(usize, usize)> = (0..nv).map(|i| (i, i)).collect();
        let reach = |k1: usize, k2: usize| match track_w.as_ref() {
            // a fixed weight reaches only its own nonzeros
            Some(w) => w[(k1, k2)] != 0.0 || w[(k2, k1)] != 0.0,
            None => true,
        };
        let stage_pairs = |st: &StageMap| {
            let mut pairs = Vec::new();
            for &k1 in &act {
                for &k2 in act.iter().filter(|&&k2| reach(k1, k2)) {
                    for &(pa, _) in &st.terms[k1] {
                        for &(pb, _) in &st.terms[k2] {
                            if pa <= pb {
                                pairs.push((pa, pb));
                            }
                        }
                    }
                }
            }
            pairs
        };
        for st in &stages {
            for (pa, pb) in stage_pairs(st) {
                entries.push((st.globals[pa], st.globals[pb]));
            }
        }
        let pat = Pattern::new(nv, entries);
        for st in stages.iter_mut() {
            let g = st.globals.len();
            // pairs no active component reaches are never written
            let mut idx = vec![usize::MAX; g * (g + 1) / 2];
            for (pa, pb) in stage_pairs(st) {
                idx[pb * (pb + 1) / 2 + pa] = pat.index(st.globals[pa], st.globals[pb]);
            }
            st.pair_idx = idx;
        }
        let diag_idx: Vec<usize> = (0..nv).map(|i| pat.index(i, i)).collect();
        let nnz = pat.rowval.len();
        let nzmax = stages.iter().map(|s| s.konst.len()).max().unwrap_or(0);
        let gmax = stages.iter().map(|s| s.globals.len()).max().unwrap_or(0);
        let m = n_eq + n_ineq;
        let a = CscMatrix::new_from_triplets(m, nv, trip.i, trip.j, trip.v);
        let n_stages = stages.len();
        let n_act = act.len();
        let track_w_act = match track_w.as_ref() {
            Some(w) => DMatrix::from_fn(act.len(), act.len(), |i, j| w[(act[i], act[j])]),
            None => DMatrix::zeros(0, 0),
        };
        let mut eng = Self {
            nv,
            stages,
            econ,
            track_w,
            lin,
            p_colptr: pat.colptr.clone(),
            p_rowval: pat.rowval.clone(),
            p_nz: vec![0.0; nnz],
            p_const: vec![0.0; nnz],
            diag_idx,
            mu: GN_REGULARISATION,
            a_colptr: a.colptr.clone(),
            a_rowval: a.rowval.clone(),
            a_nz: a.nzval.clone(),
            n_eq,
            n_ineq,
            b: vec![0.0; m],
            col_scale: vec![1.0; nv],
            p_scaled: vec![0.0; nnz],
            q_scaled: vec![0.0; nv],
            b_scaled: vec![0.0; m],
            // placeholder, replaced below once P's initial values are known
            solver: Self::dummy_solver(settings)?,
            q: vec![0.0; nv],
            grad: vec![0.0; nv],
            v: vec![0.0; nv],
            w: vec![0.0; nv],
            trial: vec![0.0; nv],
            zeta: vec![0.0; nzmax],
            gz: vec![0.0; nzmax],
            gloc: vec![0.0; gmax],
            g_model: vec![0.0; nv],
            qp_tol_now: settings.qp_tol,
            hz: DMatrix::zeros(act.len(), act.len()),
            track_w_act,
            act,
            reduced: None,
            gz_rows: vec![0.0; m],
            row_mag: vec![0.0; m],
            a_row_empty: {
                let mut empty = vec![true; m];
                for (&r, &v) in a.rowval.iter().zip(&a.nzval) {
                    if v != 0.0 {
                        empty[r] = false;
                    }
                }
                empty
            },
            fixed_p_set: false,
            last_qp_exact: false,
            hfac: vec![0.0; n_stages * n_act * n_act],
            hrank: vec![0; n_stages],
            lowrank_valid: false,
            eig_a: DMatrix::zeros(n_act, n_act),
            eig_v: DMatrix::zeros(n_act, n_act),
            eig_w: vec![0.0; n_act],
            clarabel_p_stale: false,
        };
        // constant P (Tracking: 2 Mᵀ W M per stage) and the initial values used for equilibration
        if eng.track_w.is_some() {
            for s in 0..eng.stages.len() {
                add_local(
                    &mut eng.p_nz,
                    &eng.stages[s],
                    &eng.act,
                    &eng.track_w_act,
                    2.0,
                );
            }
            eng.p_const.copy_from_slice(&eng.p_nz);
        } else {
            let v0 = vec![0.0; nv];
            let p0 = vec![0.0; eng.econ.as_ref().map_or(0, |c| c.n_params())];
            eng.assemble_gn(&v0, &p0);
        }
        eng.build_solver(settings)?;
        Ok(eng)
    }

    /// (Re)build the clarabel solver for the current column scaling (P's initial values are
    /// the current ones). Rows are not scaled: the constraint residuals clarabel drives to
    /// its tolerance stay in the model's own units, so `max_violation` does not grow by the
    /// variable scales (row scaling on top of clarabel's own equilibration gave 1e-6 rad/s
    /// terminal-equality residuals in ω_t on the genset instance).
    fn build_solver(&mut self, settings: &SqpSettings) -> Result<()> {
        let (nv, m) = (self.nv, self.b.len());
        let mut a_scaled = self.a_nz.clone();
        for c in 0..nv {
            for k in self.a_colptr[c]..self.a_colptr[c + 1] {
                a_scaled[k] *= self.col_scale[c];
            }
        }
        let a = CscMatrix::new(
            m,
            nv,
            self.a_colptr.clone(),
            self.a_rowval.clone(),
            a_scaled,
        );
        self.scale_data();
        let p = CscMatrix::new(
            nv,
            nv,
            self.p_colptr.clone(),
            self.p_rowval.clone(),
            self.p_scaled.clone(),
        );
        let cones: Vec<_> = [
            SupportedConeT::ZeroConeT(self.n_eq),
            SupportedConeT::NonnegativeConeT(self.n_ineq),
        ]
        .into_iter()
        .filter(|c| match c {
            SupportedConeT::ZeroConeT(k) | SupportedConeT::NonnegativeConeT(k) => *k > 0,
            _ => true,
        })
        .collect();
        self.solver = DefaultSolver::new(
            &p,
            &self.q_scaled,
            &a,
            &self.b_scaled,
            &cones,
            settings.clarabel(),
        )
        .map_err(|e| Error::Solver {
            context: "building the horizon QP".into(),
            status: e.to_string(),
        })?;
        self.clarabel_p_stale = false;
        self.fixed_p_set = false;
        self.build_reduced(settings.qp_method);
        Ok(())
    }

    /// (Re)build the reduced dense form of the QP for the current scaling (none for
    /// [`QpMethod::Clarabel`], or when it would be too large) and declare its stages.
    fn build_reduced(&mut self, method: QpMethod) {
        self.reduced = match method {
            QpMethod::ActiveSet => ReducedQp::new(
                &self.p_colptr,
                &self.p_rowval,
                self.nv,
                self.n_eq,
                self.n_ineq,
                &self.a_colptr,
                &self.a_rowval,
                &self.a_nz,
                &self.col_scale,
            ),
            QpMethod::Clarabel => None,
        };
        self.declare_stages();
    }

    /// Hand the reduced QP the stage structure of P (see [`ReducedQp::set_stages`]): in
    /// the scaled variables `∂ζ_k/∂ṽ_g = coef · D_g`, so `B_s[i, :] = Σ coef D_g Z[g, :]`
    /// over the terms of the active component `act[i]`.
    fn declare_stages(&mut self) {
        let Some(red) = self.reduced.as_mut() else {
            return;
        };
        if self.econ.is_none() || self.act.is_empty() {
            return;
        }
        let z = red.basis();
        let nz = z.ncols();
        let stage_b: Vec<DMatrix<f64>> = self
            .stages
            .iter()
            .map(|st| {
                let mut bt = DMatrix::zeros(nz, self.act.len());
                for (i, &k) in self.act.iter().enumerate() {
                    for &(pos, coef) in &st.terms[k] {
                        let g = st.globals[pos];
                        let cd = coef * self.col_scale[g];
                        for j in 0..nz {
                            bt[(j, i)] += cd * z[(g, j)];
                        }
                    }
                }
                bt
            })
            .collect();
        // P̃_const = D p_const D
        let p_const: Vec<f64> = (0..self.nv)
            .flat_map(|c| (self.p_colptr[c]..self.p_colptr[c + 1]).map(move |k| (c, k)))
            .map(|(c, k)| self.p_const[k] * self.col_scale[self.p_rowval[k]] * self.col_scale[c])
            .collect();
        red.set_stages(stage_b, &p_const, self.mu);
    }

    /// Use the column scaling `D = diag(scale)` (every entry finite and > 0); rebuilds the
    /// solver only when some entry changes by more than a factor 2, so repeated calls with
    /// similar data cost nothing.
    fn set_scaling(&mut self, scale: &[f64], settings: &SqpSettings) -> Result<()> {
        let changed = scale
            .iter()
            .zip(&self.col_scale)
            .any(|(&a, &b)| a > 2.0 * b || b > 2.0 * a);
        if changed {
            self.col_scale.copy_from_slice(scale);
            self.build_solver(settings)?;
        }
        Ok(())
    }

    /// P̃ = D P D, q̃ = D q from the current P values and q (b is not scaled).
    fn scale_data(&mut self) {
        let d = &self.col_scale;
        for c in 0..self.nv {
            for k in self.p_colptr[c]..self.p_colptr[c + 1] {
                self.p_scaled[k] = self.p_nz[k] * d[self.p_rowval[k]] * d[c];
            }
        }
        for ((qs, q), di) in self.q_scaled.iter_mut().zip(&self.q).zip(d) {
            *qs = q * di;
        }
        self.b_scaled.copy_from_slice(&self.b);
    }

    fn dummy_solver(settings: &SqpSettings) -> Result<DefaultSolver<f64>> {
        let p = CscMatrix::new(1, 1, vec![0, 1], vec![0], vec![1.0]);
        let a = CscMatrix::new(1, 1, vec![0, 1], vec![0], vec![1.0]);
        DefaultSolver::new(
            &p,
            &[0.0],
            &a,
            &[1.0],
            &[SupportedConeT::NonnegativeConeT(1)],
            settings.clarabel(),
        )
        .map_err(|e| Error::Solver {
            context: "building the horizon QP".into(),
            status: e.to_string(),
        })
    }

    fn update_settings(&mut self, settings: &SqpSettings) {
        // only tolerances and limits change: always an allowed update
        let _ = self.solver.update_settings(settings.clarabel());
        self.qp_tol_now = settings.qp_tol;
        match settings.qp_method {
            QpMethod::Clarabel => self.reduced = None,
            QpMethod::ActiveSet if self.reduced.is_none() => {
                self.build_reduced(QpMethod::ActiveSet)
            }
            QpMethod::ActiveSet => {}
        }
    }

    /// Hand clarabel the QP tolerance `tol` (a no-op when it already holds it).
    fn set_qp_tol(&mut self, settings: &SqpSettings, tol: f64) {
        if self.qp_tol_now != tol {
            let s = SqpSettings {
                qp_tol: tol,
                ..*settings
            };
            let _ = self.solver.update_settings(s.clarabel());
            self.qp_tol_now = tol;
        }
    }

    /// Relative mismatch between the true gradient `∇f(v)` (in `grad`, just assembled) and the
    /// previous QP model's prediction `g_model`, in the scaled variables clarabel works in:
    /// `‖D (∇f − g_model)‖∞ / (1 + ‖D ∇f‖∞)`.
    fn model_mismatch(&self) -> f64 {
        let mut err: f64 = 0.0;
        let mut big: f64 = 0.0;
        for ((g, gm), d) in self.grad.iter().zip(&self.g_model).zip(&self.col_scale) {
            err = err.max((d * (g - gm)).abs());
            big = big.max((d * g).abs());
        }
        err / (1.0 + big)
    }

    /// ζ_sᵀ W ζ_s summed, and the gradient of that into `grad` (Tracking), at `v`.
    fn tracking_value(&mut self, v: &[f64]) -> f64 {
        let Some(w) = self.track_w.as_ref() else {
            return 0.0;
        };
        let mut total = 0.0;
        for st in &self.stages {
            let nz = st.konst.len();
            st.zeta(v, &mut self.zeta[..nz]);
            for k1 in 0..nz {
                for k2 in 0..nz {
                    total += self.zeta[k1] * w[(k1, k2)] * self.zeta[k2];
                }
            }
        }
        total
    }

    /// Σ_s ℓ(ζ_s(v), p) + lin·v.
    fn objective(&mut self, v: &[f64], p: &[f64]) -> f64 {
        let mut f: f64 = self.lin.iter().zip(v).map(|(a, b)| a * b).sum();
        if let Some(cost) = self.econ.as_ref() {
            for st in &self.stages {
                let nz = st.konst.len();
                st.zeta(v, &mut self.zeta[..nz]);
                f += cost.value_slice(&self.zeta[..nz], p);
            }
        } else {
            f += self.tracking_value(v);
        }
        f
    }

    /// Economic part only (no linear slack terms).
    fn stage_cost_value(&mut self, v: &[f64], p: &[f64]) -> f64 {
        let lin: f64 = self.lin.iter().zip(v).map(|(a, b)| a * b).sum();
        self.objective(v, p) - lin
    }

    /// `p_nz = p_const + μ I` (in the scaled variables): the part of P every stage cost
    /// shares. Clears the stage factors (they no longer describe `p_nz`).
    fn reset_p_to_base(&mut self) {
        self.lowrank_valid = false;
        self.p_nz.copy_from_slice(&self.p_const);
        for (&d, &sc) in self.diag_idx.iter().zip(&self.col_scale) {
            self.p_nz[d] += self.mu / (sc * sc);
        }
    }

    /// `P = diag(d)` (the auxiliary QPs of the target: minimum-norm start, tie-break); `q`
    /// is zeroed. Clears the stage factors (they no longer describe `p_nz`).
    fn set_diagonal_qp(&mut self, d: impl Fn(usize) -> f64) {
        self.lowrank_valid = false;
        self.p_nz.iter_mut().for_each(|x| *x = 0.0);
        for (k, &dg) in self.diag_idx.iter().enumerate() {
            self.p_nz[dg] = d(k);
        }
        self.q.iter_mut().for_each(|x| *x = 0.0);
    }

    /// P values = p_const + μ I + the convexified Hessian at v; grad = ∇f(v).
    ///
    /// Per stage, in ζ-space: `H = 2 Σ_i w_i (∇r_i ∇r_iᵀ + 2 r_i Q_i)` (the exact Hessian of
    /// `ℓ`), projected onto the PSD cone by clipping negative eigenvalues. With affine residuals
    /// this is exactly Gauss–Newton; for products of affine outputs it keeps the positive
    /// curvature of `r_i Q_i`, which plain Gauss–Newton drops (and without which the iteration
    /// crawls along the curved level sets of `ω_e τ_eng`).
    fn assemble_gn(&mut self, v: &[f64], p: &[f64]) {
        self.reset_p_to_base();
        self.grad.copy_from_slice(&self.lin);
        let Some(cost) = self.econ.as_ref() else {
            return;
        };
        // more weighted residuals than active components: factor H_s by its eigenvectors too
        let curved = cost
            .residual_terms()
            .iter()
            .any(|r| r.q_mat().iter().any(|x| *x != 0.0))
            || cost
                .residual_terms()
                .iter()
                .filter(|r| r.weight() != 0.0)
                .count()
                > self.act.len();
        for (si, st) in self.stages.iter().enumerate() {
            let nz = st.konst.len();
            st.zeta(v, &mut self.zeta[..nz]);
            self.hz.fill(0.0);
            for r in cost.residual_terms() {
                let w = r.weight();
                if w == 0.0 {
                    continue;
                }
                let ri = r.eval_slice(&self.zeta[..nz], p);
                r.gradient_into(&self.zeta[..nz], &mut self.gz[..nz]);
                st.pull_back(&self.gz[..nz], &mut self.gloc);
                for (pos, &gl) in st.globals.iter().enumerate() {
                    self.grad[gl] += 2.0 * w * ri * self.gloc[pos];
                }
                let qm = r.q_mat();
                for (i2, &k2) in self.act.iter().enumerate() {
                    for (i1, &k1) in self.act.iter().enumerate() {
                        self.hz[(i1, i2)] +=
                            2.0 * w * (self.gz[k1] * self.gz[k2] + 2.0 * ri * qm[(k1, k2)]);
                    }
                }
            }
            // the factor F_s (rows) with H_s = F_sᵀF_s, for the reduced QP's Hessian
            let na = self.act.len();
            let fac = &mut self.hfac[si * na * na..(si + 1) * na * na];
            let mut rank = 0;
            if curved {
                self.eig_a.copy_from(&self.hz);
                jacobi_eigen(&mut self.eig_a, &mut self.eig_v, &mut self.eig_w);
                if self.eig_w.iter().any(|&l| l < 0.0) {
                    // H_s = V diag(max(λ, 0)) Vᵀ
                    for c in 0..na {
                        for r in 0..na {
                            let mut acc = 0.0;
                            for (i, &l) in self.eig_w.iter().enumerate() {
                                if l > 0.0 {
                                    acc += self.eig_v[(r, i)] * l * self.eig_v[(c, i)];
                                }
                            }
                            self.hz[(r, c)] = acc;
                        }
                    }
                }
                for (i, &l) in self.eig_w.iter().enumerate() {
                    if l > 0.0 {
                        let sl = l.sqrt();
                        for k in 0..na {
                            fac[rank * na + k] = sl * self.eig_v[(k, i)];
                        }
                        rank += 1;
                    }
                }
            } else {
                // affine residuals: H_s = 2 Σ w_i ∇r_i ∇r_iᵀ exactly
                for r in cost.residual_terms() {
                    let w = r.weight();
                    if w == 0.0 {
                        continue;
                    }
                    r.gradient_into(&self.zeta[..nz], &mut self.gz[..nz]);
                    let sw = (2.0 * w).sqrt();
                    for (i, &k) in self.act.iter().enumerate() {
                        fac[rank * na + i] = sw * self.gz[k];
                    }
                    rank += 1;
                    if rank == na {
                        break;
                    }
                }
            }
            self.hrank[si] = rank;
            add_local(&mut self.p_nz, st, &self.act, &self.hz, 1.0);
        }
        self.lowrank_valid = true;
    }

    /// out = P v (P symmetric, stored upper).
    fn p_times(&self, v: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        sym_upper_mul_acc(&self.p_colptr, &self.p_rowval, &self.p_nz, v, out);
    }

    /// Whether `w` satisfies every row of `A w + s = b, s ∈ cones` to rounding level:
    /// `|r_i|` (equalities) or `r_i` (inequalities) `≤ tol · (|b_i| + Σ_j |a_ij w_j|)`, the
    /// size of the terms the row sums (a per-row relative test: rows of very different
    /// magnitudes, ω_t ~ 1e4 rad/s beside ṁ_f ~ 1e-2 kg/s, are each held to their own scale).
    fn rows_hold(&mut self, tol: f64) -> bool {
        let (ax, mag) = (&mut self.gz_rows, &mut self.row_mag);
        ax.iter_mut().for_each(|x| *x = 0.0);
        mag.iter_mut().for_each(|x| *x = 0.0);
        for c in 0..self.nv {
            let wc = self.w[c];
            for k in self.a_colptr[c]..self.a_colptr[c + 1] {
                let t = self.a_nz[k] * wc;
                ax[self.a_rowval[k]] += t;
                mag[self.a_rowval[k]] += t.abs();
            }
        }
        let empty = &self.a_row_empty;
        (0..self.b.len()).all(|i| {
            if empty[i] {
                // no variable in the row: data only (checked by the reduced QP's constant rows)
                return true;
            }
            let r = ax[i] - self.b[i];
            let r = if i < self.n_eq { r.abs() } else { r };
            r <= tol * (self.b[i].abs() + mag[i])
        })
    }

    /// Worst violation of `A v + s = b, s ∈ cones`.
    fn violation(&self, v: &[f64], av: &mut [f64]) -> f64 {
        av.iter_mut().for_each(|x| *x = 0.0);
        for c in 0..self.nv {
            for k in self.a_colptr[c]..self.a_colptr[c + 1] {
                av[self.a_rowval[k]] += self.a_nz[k] * v[c];
            }
        }
        let mut worst: f64 = 0.0;
        for (i, (ai, bi)) in av.iter().zip(&self.b).enumerate() {
            let r = ai - bi;
            worst = worst.max(if i < self.n_eq { r.abs() } else { r.max(0.0) });
        }
        worst
    }

    /// Solve the QP with the current P values (`p_nz`) and `q`. The solution lands in `w`.
    ///
    /// The reduced dense active-set method first (when built, see [`QpMethod`]); its answer
    /// is accepted only if every original row holds to [`ACTIVE_SET_FEAS_TOL`] relative to
    /// its own terms ([`Engine::rows_hold`]), otherwise clarabel solves the same QP.
    fn solve_qp(&mut self, update_p: bool) -> (SolveStatus, usize) {
        self.scale_data();
        self.last_qp_exact = false;
        if let Some(red) = self.reduced.as_mut() {
            let lowrank = self
                .lowrank_valid
                .then_some((self.hfac.as_slice(), self.hrank.as_slice()));
            let got = red.solve(&self.p_scaled, &self.q_scaled, &self.b, update_p, lowrank);
            if let Some((ws, iters)) = got {
                for ((w, x), d) in self.w.iter_mut().zip(ws).zip(&self.col_scale) {
                    *w = x * d;
                }
                if update_p {
                    self.clarabel_p_stale = true;
                }
                if self.w.iter().all(|x| x.is_finite()) && self.rows_hold(ACTIVE_SET_FEAS_TOL) {
                    self.last_qp_exact = true;
                    return (SolveStatus::Solved, iters);
                }
            }
        }
        if (update_p || self.clarabel_p_stale) && self.solver.update_P(&self.p_scaled).is_err() {
            return (SolveStatus::NumericalError, 0);
        }
        self.clarabel_p_stale = false;
        if self.solver.update_q(&self.q_scaled).is_err()
            || self.solver.update_b(&self.b_scaled).is_err()
        {
            return (SolveStatus::NumericalError, 0);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        let status = map_clarabel_status(sol.status);
        if status == SolveStatus::Solved {
            for ((w, x), d) in self.w.iter_mut().zip(&sol.x).zip(&self.col_scale) {
                *w = x * d;
            }
            if self.w.iter().any(|x| !x.is_finite()) {
                return (SolveStatus::NumericalError, sol.iterations as usize);
            }
        }
        (status, sol.iterations as usize)
    }

    /// The pure QP (fixed P): q = lin + Σ_s 2 Mᵀ W konst_s. Result in `v`.
    fn solve_fixed_qp(&mut self) -> SqpOutcome {
        self.q.copy_from_slice(&self.lin);
        if let Some(w) = self.track_w.as_ref() {
            for st in &self.stages {
                let nz = st.konst.len();
                // gz = 2 W konst
                for k1 in 0..nz {
                    let mut s = 0.0;
                    for k2 in 0..nz {
                        s += w[(k1, k2)] * st.konst[k2];
                    }
                    self.gz[k1] = 2.0 * s;
                }
                st.pull_back(&self.gz[..nz], &mut self.gloc);
                for (pos, &g) in st.globals.iter().enumerate() {
                    self.q[g] += self.gloc[pos];
                }
            }
        }
        // P = p_const + μ I (scaled): the proximal term keeps the reduced Hessian positive
        // definite when Q, R are only semidefinite or the offset slacks have no curvature;
        // it is set once per variable scaling
        let update_p = !self.fixed_p_set;
        if update_p {
            self.reset_p_to_base();
            self.fixed_p_set = true;
        }
        let (status, qp_it) = self.solve_qp(update_p);
        if status == SolveStatus::Solved {
            self.v.copy_from_slice(&self.w);
        }
        SqpOutcome {
            status,
            iterations: 1,
            qp_iterations: qp_it,
        }
    }

    /// Gauss–Newton SQP from `self.v`. On return `self.v` is the last accepted iterate.
    ///
    /// Inexact SQP (see the module docs): a QP whose Hessian was taken far from the solution
    /// runs at the loose tolerance [`INTERMEDIATE_QP_TOL`]; once the previous model predicted
    /// the gradient at the new point to [`TIGHTEN_MISMATCH`], the next QP runs at `qp_tol`.
    /// After a full step to the solution `w` of a tight QP, the QP's multipliers `y` satisfy
    /// `g_model(w) + Aᵀy ≈ 0` with the constraints and complementarity of the real problem
    /// (the constraints are linear and the same), so the real problem's stationarity residual
    /// is `∇f(w) − g_model(w)`: when that is `≤ tol` (relative, scaled variables) the iterate
    /// is a KKT point to tolerance and no confirming QP is solved.
    fn sqp(
        &mut self,
        p: &[f64],
        settings: &SqpSettings,
        start_feasible: bool,
        clock: &Instant,
    ) -> SqpOutcome {
        let mut qp_total = 0usize;
        let mut feasible = start_feasible;
        let v0 = std::mem::take(&mut self.v);
        let mut f = self.objective(&v0, p);
        self.v = v0;
        // whether g_model holds the last QP's prediction at the current v (full step taken)
        let mut have_model = false;
        // whether that QP was solved at the tight tolerance
        let mut model_tight = false;
        // set when a loose step could not decrease f: the rest runs tight
        let mut force_tight = false;
        let loose = INTERMEDIATE_QP_TOL.max(settings.qp_tol);
        let certify_tol = settings.tol.max(settings.qp_tol);
        for it in 1..=settings.max_iter {
            let v = std::mem::take(&mut self.v);
            self.assemble_gn(&v, p);
            self.v = v;
            let mismatch = if have_model {
                self.model_mismatch()
            } else {
                f64::INFINITY
            };
            if model_tight && mismatch <= certify_tol {
                return SqpOutcome {
                    status: SolveStatus::Solved,
                    iterations: it - 1,
                    qp_iterations: qp_total,
                };
            }
            // tight once the model is accurate (this QP is expected to be the last one)
            let tight = force_tight || mismatch <= TIGHTEN_MISMATCH;
            self.set_qp_tol(settings, if tight { settings.qp_tol } else { loose });
            // q = ∇f − P v
            let v = std::mem::take(&mut self.v);
            let mut pv = std::mem::take(&mut self.trial);
            self.p_times(&v, &mut pv);
            for i in 0..self.nv {
                self.q[i] = self.grad[i] - pv[i];
            }
            self.trial = pv;
            self.v = v;
            let (status, qp_it) = self.solve_qp(true);
            qp_total += qp_it;
            // an answer of the dense active-set method is exact (to rounding), i.e. tight
            let tight = tight || self.last_qp_exact;
            if status != SolveStatus::Solved {
                // a failure after a feasible iterate keeps that iterate (status says why)
                return SqpOutcome {
                    status,
                    iterations: it,
                    qp_iterations: qp_total,
                };
            }
            // d = w − v; directional derivative ∇fᵀd; the model's gradient at w
            let mut dnorm: f64 = 0.0;
            let mut vnorm: f64 = 0.0;
            let mut slope = 0.0;
            let mut d = std::mem::take(&mut self.g_model);
            for i in 0..self.nv {
                d[i] = self.w[i] - self.v[i];
                dnorm = dnorm.max(d[i].abs());
                vnorm = vnorm.max(self.v[i].abs());
                slope += self.grad[i] * d[i];
            }
            let mut pd = std::mem::take(&mut self.trial);
            self.p_times(&d, &mut pd);
            for i in 0..self.nv {
                d[i] = self.grad[i] + pd[i];
            }
            self.trial = pd;
            self.g_model = d;
            model_tight = tight;
            let f_old = f;
            if !feasible {
                std::mem::swap(&mut self.v, &mut self.w);
                let v = std::mem::take(&mut self.v);
                f = self.objective(&v, p);
                self.v = v;
                feasible = true;
                have_model = true;
                if it == settings.max_iter {
                    return SqpOutcome {
                        status: SolveStatus::MaxIterations,
                        iterations: it,
                        qp_iterations: qp_total,
                    };
                }
                continue;
            }
            // Armijo backtracking on the true objective
            let mut alpha = 1.0;
            let mut accepted = false;
            let mut trial = std::mem::take(&mut self.trial);
            let mut f_new = f;
            for _ in 0..30 {
                for i in 0..self.nv {
                    trial[i] = self.v[i] + alpha * (self.w[i] - self.v[i]);
                }
                f_new = self.objective(&trial, p);
                if f_new <= f + 1e-4 * alpha * slope {
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            let small_step = dnorm <= settings.tol * (1.0 + vnorm);
            if !accepted {
                self.trial = trial;
                // no decrease possible: converged to QP accuracy, or stuck
                let converged = dnorm <= settings.tol.sqrt() * (1.0 + vnorm)
                    || -slope <= settings.tol * (1.0 + f.abs());
                if converged && !tight {
                    // a loose QP's step is only as good as its tolerance: retry tight
                    have_model = false;
                    model_tight = false;
                    force_tight = true;
                    continue;
                }
                let status = if converged {
                    SolveStatus::Solved
                } else {
                    SolveStatus::NumericalError
                };
                return SqpOutcome {
                    status,
                    iterations: it,
                    qp_iterations: qp_total,
                };
            }
            std::mem::swap(&mut self.v, &mut trial);
            self.trial = trial;
            f = f_new;
            have_model = alpha == 1.0;
            let small_decrease = (f_old - f) <= settings.tol * (1.0 + f_old.abs());
            // the predicted decrease −∇fᵀd measures stationarity where a flat direction of ℓ
            // (a cost blind to some variable) leaves the step itself at QP-noise level
            let stationary = -slope <= settings.tol * (1.0 + f_old.abs());
            if tight && (small_step || stationary) && small_decrease {
                return SqpOutcome {
                    status: SolveStatus::Solved,
                    iterations: it,
                    qp_iterations: qp_total,
                };
            }
            if clock.elapsed().as_secs_f64() > settings.time_limit_s {
                return SqpOutcome {
                    status: SolveStatus::TimeLimit,
                    iterations: it,
                    qp_iterations: qp_total,
                };
            }
        }
        SqpOutcome {
            status: SolveStatus::MaxIterations,
            iterations: settings.max_iter,
            qp_iterations: qp_total,
        }
    }
}

/// Eigen-decomposition of the small symmetric `a` by cyclic Jacobi rotations, in place and
/// allocation-free: on return `w` holds the eigenvalues, the columns of `v` the eigenvectors
/// (`a` is overwritten). Sweeps until the off-diagonal mass is at rounding level relative to
/// the whole matrix (quadratic convergence: a handful of sweeps for |act| ≤ 10).
fn jacobi_eigen(a: &mut DMatrix<f64>, v: &mut DMatrix<f64>, w: &mut [f64]) {
    let n = a.nrows();
    v.fill_with_identity();
    for _sweep in 0..64 {
        let mut off = 0.0;
        let mut diag = 0.0;
        for q in 0..n {
            diag += a[(q, q)] * a[(q, q)];
            for p in 0..q {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off <= JACOBI_OFF_DIAGONAL_TOL * (diag + off) || off == 0.0 {
            break;
        }
        for q in 1..n {
            for p in 0..q {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[(k, p)], v[(k, q)]);
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    for (i, wi) in w.iter_mut().enumerate() {
        *wi = a[(i, i)];
    }
}

#[cfg(test)]
mod jacobi_tests {
    use super::jacobi_eigen;
    use nalgebra::DMatrix;

    #[test]
    fn jacobi_matches_nalgebra_and_reconstructs() {
        for seed in 0..20u64 {
            let n = 1 + (seed as usize % 9);
            let b = DMatrix::from_fn(n, n, |i, j| {
                (((i * 31 + j * 17 + seed as usize * 7) % 23) as f64 - 11.0) / 5.0
            });
            let a = &b + b.transpose();
            let (mut work, mut v, mut w) = (a.clone(), DMatrix::zeros(n, n), vec![0.0; n]);
            jacobi_eigen(&mut work, &mut v, &mut w);
            let rec = &v
                * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w.clone()))
                * v.transpose();
            assert!((rec - &a).abs().max() <= 1e-12 * (1.0 + a.abs().max()));
            let mut mine = w.clone();
            mine.sort_by(f64::total_cmp);
            let mut theirs: Vec<f64> = a.symmetric_eigenvalues().iter().copied().collect();
            theirs.sort_by(f64::total_cmp);
            for (x, y) in mine.iter().zip(&theirs) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()));
            }
        }
    }
}

// ------------------------------------------------------------------------------------------------
// MpcSolver

/// Variable layout of the horizon problem.
#[derive(Clone, Copy, Debug)]
struct Layout {
    n: usize,
    m: usize,
    horizon: usize,
    k1: usize,
    k2: usize,
    n_soft: usize,
}

impl Layout {
    fn u(&self, j: usize) -> usize {
        j * (self.m + self.n)
    }
    /// x_j for j ≥ 1.
    fn x(&self, j: usize) -> usize {
        (j - 1) * (self.m + self.n) + self.m
    }
    fn n_plan(&self) -> usize {
        self.horizon * (self.m + self.n)
    }
    fn tx(&self) -> usize {
        self.n_plan()
    }
    fn tu(&self) -> usize {
        self.n_plan() + self.k1
    }
    fn s(&self) -> usize {
        self.n_plan() + self.k1 + self.k2
    }
    fn nv(&self) -> usize {
        self.s() + self.n_soft
    }
}

/// Row offsets of the constraint blocks.
#[derive(Clone, Copy, Debug)]
struct Rows {
    term_eq: usize,
    stage: usize,
    steady: usize,
    offset: usize,
}

/// The horizon problem of every controller, built once and solved each step.
pub struct MpcSolver {
    spec: MpcSpec,
    settings: SqpSettings,
    lay: Layout,
    lay_soft: Layout,
    rows: Rows,
    rows_soft: Rows,
    hard: Engine,
    soft: Engine,
    hc: DMatrix<f64>,
    stage_off: DMatrix<f64>,
    steady_off: DVector<f64>,
    offsets_set: bool,
    /// Previous plan `[u_0, x_1, …, u_{N−1}, x_N]` for the warm start.
    prev: Option<Vec<f64>>,
    scratch_rows: Vec<f64>,
}

impl MpcSolver {
    /// Validate the spec and build the sparse problem (hard and soft variants) once.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] / [`Error::NonFinite`] for malformed matrices;
    /// [`Error::InvalidArgument`] for `N = 0`, a missing or mis-sized economic cost, a
    /// non-PSD `Q`/`R`, a non-positive soft penalty or bad settings; [`Error::Solver`] if
    /// clarabel rejects the problem.
    pub fn new(spec: MpcSpec, settings: SqpSettings) -> Result<Self> {
        settings.validate()?;
        let n = spec.a.nrows();
        let m = spec.b.ncols();
        let l = spec.c.nrows();
        let nf = spec.normals.nrows();
        if n == 0 || m == 0 {
            return Err(Error::invalid(
                "A, B",
                "need at least one state and one input",
            ));
        }
        check::matrix("A", &spec.a, n, n)?;
        check::matrix("B", &spec.b, n, m)?;
        check::matrix("C", &spec.c, l, n)?;
        check::matrix("D", &spec.d, l, m)?;
        check::matrix("normals", &spec.normals, nf, l)?;
        if spec.horizon == 0 {
            return Err(Error::invalid("horizon", "N must be ≥ 1"));
        }
        if !(spec.soft_penalty.is_finite() && spec.soft_penalty > 0.0) {
            return Err(Error::invalid(
                "soft_penalty",
                format!("must be finite and > 0, got {}", spec.soft_penalty),
            ));
        }
        let (k1, k2) = match &spec.offset_cost {
            Some(oc) => {
                check::matrix("QV", &oc.qv, oc.qv.nrows(), n)?;
                check::matrix("RV", &oc.rv, oc.rv.nrows(), m)?;
                (oc.qv.nrows(), oc.rv.nrows())
            }
            None => (0, 0),
        };
        let mut spec = spec;
        match &mut spec.stage_cost {
            StageCost::Economic | StageCost::EconomicShifted => match &spec.economic {
                None => {
                    return Err(Error::invalid(
                        "economic",
                        "an economic stage cost needs a ResidualCost",
                    ))
                }
                Some(c) if c.dim() != n + m => {
                    return Err(Error::dim(
                        "economic",
                        format!("dimension n + m = {}", n + m),
                        c.dim().to_string(),
                    ))
                }
                Some(_) => {}
            },
            StageCost::Tracking { q, r } => {
                check::matrix("Q", q, n, n)?;
                check::matrix("R", r, m, m)?;
                *q = check::psd("Q", q)?;
                *r = check::psd("R", r)?;
            }
        }
        let horizon = spec.horizon;
        let steady = spec.terminal == Terminal::SteadyState;
        let lay = Layout {
            n,
            m,
            horizon,
            k1,
            k2,
            n_soft: 0,
        };
        let lay_soft = Layout {
            n_soft: nf * (horizon + usize::from(steady)),
            ..lay
        };
        let hc = &spec.normals * &spec.c;
        let (hard, rows) = Self::build(&spec, &lay, &hc, &settings)?;
        let (soft, rows_soft) = Self::build(&spec, &lay_soft, &hc, &settings)?;
        Ok(Self {
            stage_off: DMatrix::zeros(horizon, nf),
            steady_off: DVector::zeros(nf),
            offsets_set: nf == 0,
            spec,
            settings,
            lay,
            lay_soft,
            rows,
            rows_soft,
            hard,
            soft,
            hc,
            prev: None,
            scratch_rows: vec![0.0; l.max(1)],
        })
    }

    fn build(
        spec: &MpcSpec,
        lay: &Layout,
        hc: &DMatrix<f64>,
        settings: &SqpSettings,
    ) -> Result<(Engine, Rows)> {
        let (n, m, nn) = (lay.n, lay.m, lay.horizon);
        let nf = spec.normals.nrows();
        let hd = &spec.normals * &spec.d;
        let steady = spec.terminal == Terminal::SteadyState;
        let soft = lay.n_soft > 0;
        let eye = DMatrix::<f64>::identity(n, n);
        let mut t = Triplets::default();
        // equalities: dynamics
        for j in 0..nn {
            let r0 = j * n;
            t.block(r0, lay.x(j + 1), &eye, 1.0);
            t.block(r0, lay.u(j), &spec.b, -1.0);
            if j > 0 {
                t.block(r0, lay.x(j), &spec.a, -1.0);
            }
        }
        let term_eq = nn * n;
        let n_eq = match spec.terminal {
            Terminal::Free => term_eq,
            Terminal::SteadyState => {
                t.block(term_eq, lay.x(nn), &(&spec.a - &eye), 1.0);
                t.block(term_eq, lay.u(nn - 1), &spec.b, 1.0);
                term_eq + n
            }
            Terminal::Fixed => {
                t.block(term_eq, lay.x(nn), &eye, 1.0);
                term_eq + n
            }
        };
        // inequalities: stage outputs
        let stage = n_eq;
        for j in 0..nn {
            let r0 = stage + j * nf;
            t.block(r0, lay.u(j), &hd, 1.0);
            if j > 0 {
                t.block(r0, lay.x(j), hc, 1.0);
            }
            if soft {
                for i in 0..nf {
                    t.push(r0 + i, lay.s() + j * nf + i, -1.0);
                }
            }
        }
        let steady_row = stage + nn * nf;
        let offset = if steady {
            t.block(steady_row, lay.x(nn), hc, 1.0);
            t.block(steady_row, lay.u(nn - 1), &hd, 1.0);
            if soft {
                for i in 0..nf {
                    t.push(steady_row + i, lay.s() + nn * nf + i, -1.0);
                }
            }
            steady_row + nf
        } else {
            steady_row
        };
        let mut lin = vec![0.0; lay.nv()];
        if let Some(oc) = &spec.offset_cost {
            let (k1, k2) = (lay.k1, lay.k2);
            t.block(offset, lay.x(nn), &oc.qv, 1.0);
            t.block(offset + k1, lay.x(nn), &oc.qv, -1.0);
            t.block(offset + 2 * k1, lay.u(nn - 1), &oc.rv, 1.0);
            t.block(offset + 2 * k1 + k2, lay.u(nn - 1), &oc.rv, -1.0);
            for i in 0..k1 {
                t.push(offset + i, lay.tx() + i, -1.0);
                t.push(offset + k1 + i, lay.tx() + i, -1.0);
                lin[lay.tx() + i] = 1.0;
            }
            for i in 0..k2 {
                t.push(offset + 2 * k1 + i, lay.tu() + i, -1.0);
                t.push(offset + 2 * k1 + k2 + i, lay.tu() + i, -1.0);
                lin[lay.tu() + i] = 1.0;
            }
        }
        let soft_row = offset + 2 * (lay.k1 + lay.k2);
        for i in 0..lay.n_soft {
            t.push(soft_row + i, lay.s() + i, -1.0);
            lin[lay.s() + i] = spec.soft_penalty;
        }
        let n_ineq = soft_row + lay.n_soft - n_eq;
        let rows = Rows {
            term_eq,
            stage,
            steady: steady_row,
            offset,
        };

        // stage maps
        let nz = n + m;
        let with_za = !matches!(spec.stage_cost, StageCost::Economic);
        let mut stages = Vec::with_capacity(nn);
        for j in 0..nn {
            let mut raw = Vec::new();
            for k in 0..n {
                if j > 0 {
                    raw.push((k, lay.x(j) + k, 1.0));
                }
                if with_za {
                    raw.push((k, lay.x(nn) + k, -1.0));
                }
            }
            for k in 0..m {
                raw.push((n + k, lay.u(j) + k, 1.0));
                if with_za {
                    raw.push((n + k, lay.u(nn - 1) + k, -1.0));
                }
            }
            stages.push(StageMap::new(nz, &raw));
        }
        let (econ, track_w) = match &spec.stage_cost {
            StageCost::Tracking { q, r } => {
                let mut w = DMatrix::zeros(nz, nz);
                w.view_mut((0, 0), (n, n)).copy_from(q);
                w.view_mut((n, n), (m, m)).copy_from(r);
                (None, Some(w))
            }
            _ => (spec.economic.clone(), None),
        };
        let eng = Engine::new(
            lay.nv(),
            stages,
            econ,
            track_w,
            lin,
            t,
            n_eq,
            n_ineq,
            settings,
        )?;
        Ok((eng, rows))
    }

    /// Set the tightened output offsets: `stage` (N × nf) for `Y_0 … Y_{N−1}`, `steady` (nf) for `Y^s`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong shapes, [`Error::NonFinite`] for NaN/∞ entries.
    pub fn set_offsets(&mut self, stage: &DMatrix<f64>, steady: &DVector<f64>) -> Result<()> {
        let nf = self.spec.normals.nrows();
        check::matrix("stage_offsets", stage, self.spec.horizon, nf)?;
        check::vector("steady_offsets", steady.as_slice(), nf)?;
        self.stage_off.copy_from(stage);
        self.steady_off.copy_from(steady);
        self.offsets_set = true;
        let (xs, us) = self.variable_scales();
        for (eng, lay) in [
            (&mut self.hard, &self.lay),
            (&mut self.soft, &self.lay_soft),
        ] {
            let mut col = vec![1.0; lay.nv()];
            for j in 0..lay.horizon {
                col[lay.u(j)..lay.u(j) + lay.m].copy_from_slice(&us);
                col[lay.x(j + 1)..lay.x(j + 1) + lay.n].copy_from_slice(&xs);
            }
            eng.set_scaling(&col, &self.settings)?;
        }
        Ok(())
    }

    /// Typical magnitudes of each state and input: the largest bound an output row that
    /// involves only that variable puts on it (over all stages and `Y^s`), 1 when no row
    /// bounds it alone. The QP is posed in `v / scale` so that ω_t (~1e3) and t_δ (~0.1)
    /// are both O(1) and clarabel's relative tolerances mean the same for every variable.
    fn variable_scales(&self) -> (Vec<f64>, Vec<f64>) {
        let (n, m) = (self.lay.n, self.lay.m);
        let hd = &self.spec.normals * &self.spec.d;
        let mut xs = vec![0.0f64; n];
        let mut us = vec![0.0f64; m];
        for f in 0..self.spec.normals.nrows() {
            let nzx: Vec<usize> = (0..n).filter(|&k| self.hc[(f, k)] != 0.0).collect();
            let nzu: Vec<usize> = (0..m).filter(|&k| hd[(f, k)] != 0.0).collect();
            let (slot, coef) = match (nzx.as_slice(), nzu.as_slice()) {
                ([k], []) => (&mut xs[*k], self.hc[(f, *k)]),
                ([], [k]) => (&mut us[*k], hd[(f, *k)]),
                _ => continue,
            };
            let worst = (0..self.lay.horizon)
                .map(|j| self.stage_off[(j, f)])
                .chain(std::iter::once(self.steady_off[f]))
                .fold(0.0f64, |a, h| a.max((h / coef).abs()));
            *slot = slot.max(worst);
        }
        let clean = |v: &mut Vec<f64>| {
            v.iter_mut().for_each(|x| {
                *x = if x.is_finite() && *x > 0.0 {
                    x.clamp(VARIABLE_SCALE_RANGE.0, VARIABLE_SCALE_RANGE.1)
                } else {
                    1.0
                }
            })
        };
        clean(&mut xs);
        clean(&mut us);
        (xs, us)
    }

    /// Replace the tolerances and limits (the problem structure is kept).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for non-positive tolerances or limits.
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<()> {
        settings.validate()?;
        self.settings = settings;
        self.hard.update_settings(&settings);
        self.soft.update_settings(&settings);
        Ok(())
    }

    /// The current settings.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Forget the previous solution: the next solve starts cold.
    pub fn reset_warm_start(&mut self) {
        self.prev = None;
    }

    /// The horizon `N`.
    pub fn horizon(&self) -> usize {
        self.spec.horizon
    }

    /// Solve one step. `x0` (n), `p` (n_params), targets `x*_s` (n), `u*_s` (m).
    ///
    /// # Errors
    /// Only for bad dimensions / non-finite input, or offsets never set (when `nf > 0`):
    /// every solver outcome is a [`SolveStatus`].
    pub fn solve(
        &mut self,
        x0: &DVector<f64>,
        p: &DVector<f64>,
        x_target: &DVector<f64>,
        u_target: &DVector<f64>,
        soft: bool,
    ) -> Result<MpcSolution> {
        let clock = Instant::now();
        let (n, m) = (self.lay.n, self.lay.m);
        let n_params = self.spec.economic.as_ref().map_or(0, |c| c.n_params());
        check::vector("x0", x0.as_slice(), n)?;
        if self.spec.economic.is_some() {
            check::vector("p", p.as_slice(), n_params)?;
        } else {
            // Tracking without an economic cost: p is not used
            check::finite("p", p.as_slice())?;
        }
        check::vector("x_target", x_target.as_slice(), n)?;
        check::vector("u_target", u_target.as_slice(), m)?;
        if !self.offsets_set {
            return Err(Error::invalid("offsets", "call set_offsets before solve"));
        }
        let (lay, rows) = if soft {
            (self.lay_soft, self.rows_soft)
        } else {
            (self.lay, self.rows)
        };
        let shifted = matches!(self.spec.stage_cost, StageCost::EconomicShifted);
        let is_tracking = matches!(self.spec.stage_cost, StageCost::Tracking { .. });
        {
            let spec = &self.spec;
            let hc = &self.hc;
            let eng = if soft { &mut self.soft } else { &mut self.hard };
            Self::fill_b(
                spec,
                hc,
                &self.stage_off,
                &self.steady_off,
                &lay,
                &rows,
                eng,
                x0,
                x_target,
                u_target,
            );
            for (j, st) in eng.stages.iter_mut().enumerate() {
                for k in 0..n {
                    st.konst[k] =
                        if j == 0 { x0[k] } else { 0.0 } + if shifted { x_target[k] } else { 0.0 };
                }
                for k in 0..m {
                    st.konst[n + k] = if shifted { u_target[k] } else { 0.0 };
                }
            }
            // initial point
            let np = lay.n_plan();
            match (&self.prev, self.settings.warm_start) {
                (Some(prev), true) => {
                    let sz = m + n;
                    let nn = lay.horizon;
                    for j in 0..nn {
                        let src = (j + 1).min(nn - 1);
                        eng.v[j * sz..(j + 1) * sz]
                            .copy_from_slice(&prev[src * sz..(src + 1) * sz]);
                    }
                }
                _ => {
                    // a cold start carries nothing over, not even the active set
                    if let Some(red) = eng.reduced.as_mut() {
                        red.clear_guess();
                    }
                    for j in 0..lay.horizon {
                        eng.v[lay.u(j)..lay.u(j) + m].copy_from_slice(u_target.as_slice());
                        eng.v[lay.x(j + 1)..lay.x(j + 1) + n].copy_from_slice(x_target.as_slice());
                    }
                }
            }
            eng.v[np..].iter_mut().for_each(|x| *x = 0.0);
        }
        let settings = self.settings;
        let eng = if soft { &mut self.soft } else { &mut self.hard };
        let out = if is_tracking {
            eng.solve_fixed_qp()
        } else {
            eng.sqp(p.as_slice(), &settings, false, &clock)
        };
        let usable = matches!(
            out.status,
            SolveStatus::Solved | SolveStatus::MaxIterations | SolveStatus::TimeLimit
        );
        // extract the plan (v is handed back to the engine below: no copy per step)
        let v = std::mem::take(&mut eng.v);
        let nn = lay.horizon;
        let l = self.spec.c.nrows();
        let mut u = DMatrix::zeros(nn, m);
        let mut x = DMatrix::zeros(nn + 1, n);
        let mut y = DMatrix::zeros(nn, l);
        for k in 0..n {
            x[(0, k)] = x0[k];
        }
        for j in 0..nn {
            for k in 0..m {
                u[(j, k)] = v[lay.u(j) + k];
            }
            for k in 0..n {
                x[(j + 1, k)] = v[lay.x(j + 1) + k];
            }
        }
        for j in 0..nn {
            for i in 0..l {
                let mut s = 0.0;
                for k in 0..n {
                    s += self.spec.c[(i, k)] * x[(j, k)];
                }
                for k in 0..m {
                    s += self.spec.d[(i, k)] * u[(j, k)];
                }
                y[(j, i)] = s;
            }
        }
        let soft_slack: f64 = if soft {
            v[lay.s()..lay.nv()].iter().sum()
        } else {
            0.0
        };
        let p_slice = if p.len() == n_params {
            p.as_slice()
        } else {
            &[]
        };
        let mut cost = eng.stage_cost_value(&v, p_slice);
        if let Some(oc) = &self.spec.offset_cost {
            for i in 0..oc.qv.nrows() {
                let r: f64 = (0..n)
                    .map(|k| oc.qv[(i, k)] * (x[(nn, k)] - x_target[k]))
                    .sum();
                cost += r.abs();
            }
            for i in 0..oc.rv.nrows() {
                let r: f64 = (0..m)
                    .map(|k| oc.rv[(i, k)] * (u[(nn - 1, k)] - u_target[k]))
                    .sum();
                cost += r.abs();
            }
        }
        if soft {
            cost += self.spec.soft_penalty * soft_slack;
        }
        if usable {
            let plan = &v[..lay.n_plan()];
            match self.prev.as_mut() {
                Some(prev) if prev.len() == plan.len() => prev.copy_from_slice(plan),
                _ => self.prev = Some(plan.to_vec()),
            }
        }
        if soft {
            self.soft.v = v;
        } else {
            self.hard.v = v;
        }
        let max_violation = self.plan_violation(&x, &u, x_target);
        Ok(MpcSolution {
            status: out.status,
            u,
            x,
            y,
            cost,
            iterations: out.iterations,
            qp_iterations: out.qp_iterations,
            solve_time_s: clock.elapsed().as_secs_f64(),
            max_violation,
            soft_slack,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn fill_b(
        spec: &MpcSpec,
        hc: &DMatrix<f64>,
        stage_off: &DMatrix<f64>,
        steady_off: &DVector<f64>,
        lay: &Layout,
        rows: &Rows,
        eng: &mut Engine,
        x0: &DVector<f64>,
        x_target: &DVector<f64>,
        u_target: &DVector<f64>,
    ) {
        let (n, nn) = (lay.n, lay.horizon);
        let nf = spec.normals.nrows();
        let b = &mut eng.b;
        b.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += spec.a[(i, k)] * x0[k];
            }
            b[i] = s;
        }
        if spec.terminal == Terminal::Fixed {
            b[rows.term_eq..rows.term_eq + n].copy_from_slice(x_target.as_slice());
        }
        for j in 0..nn {
            for i in 0..nf {
                let mut h = stage_off[(j, i)];
                if j == 0 {
                    for k in 0..n {
                        h -= hc[(i, k)] * x0[k];
                    }
                }
                b[rows.stage + j * nf + i] = h;
            }
        }
        if spec.terminal == Terminal::SteadyState {
            b[rows.steady..rows.steady + nf].copy_from_slice(steady_off.as_slice());
        }
        if let Some(oc) = &spec.offset_cost {
            let (k1, k2) = (lay.k1, lay.k2);
            for i in 0..k1 {
                let s: f64 = (0..n).map(|k| oc.qv[(i, k)] * x_target[k]).sum();
                b[rows.offset + i] = s;
                b[rows.offset + k1 + i] = -s;
            }
            for i in 0..k2 {
                let s: f64 = (0..lay.m).map(|k| oc.rv[(i, k)] * u_target[k]).sum();
                b[rows.offset + 2 * k1 + i] = s;
                b[rows.offset + 2 * k1 + k2 + i] = -s;
            }
        }
    }

    /// Worst violation of dynamics, output constraints and the terminal condition by a plan.
    fn plan_violation(
        &mut self,
        x: &DMatrix<f64>,
        u: &DMatrix<f64>,
        x_target: &DVector<f64>,
    ) -> f64 {
        let (n, m, nn) = (self.lay.n, self.lay.m, self.lay.horizon);
        let nf = self.spec.normals.nrows();
        let l = self.spec.c.nrows();
        let s = &self.spec;
        let mut worst: f64 = 0.0;
        let y_at = |xr: usize, ur: usize, i: usize| -> f64 {
            let mut v = 0.0;
            for k in 0..n {
                v += s.c[(i, k)] * x[(xr, k)];
            }
            for k in 0..m {
                v += s.d[(i, k)] * u[(ur, k)];
            }
            v
        };
        let yb = &mut self.scratch_rows;
        for j in 0..nn {
            for i in 0..n {
                let mut r = x[(j + 1, i)];
                for k in 0..n {
                    r -= s.a[(i, k)] * x[(j, k)];
                }
                for k in 0..m {
                    r -= s.b[(i, k)] * u[(j, k)];
                }
                worst = worst.max(r.abs());
            }
            for i in 0..l {
                yb[i] = y_at(j, j, i);
            }
            for f in 0..nf {
                let hy: f64 = (0..l).map(|i| s.normals[(f, i)] * yb[i]).sum();
                worst = worst.max(hy - self.stage_off[(j, f)]);
            }
        }
        match s.terminal {
            Terminal::Free => {}
            Terminal::Fixed => {
                for i in 0..n {
                    worst = worst.max((x[(nn, i)] - x_target[i]).abs());
                }
            }
            Terminal::SteadyState => {
                for i in 0..n {
                    let mut r = -x[(nn, i)];
                    for k in 0..n {
                        r += s.a[(i, k)] * x[(nn, k)];
                    }
                    for k in 0..m {
                        r += s.b[(i, k)] * u[(nn - 1, k)];
                    }
                    worst = worst.max(r.abs());
                }
                for i in 0..l {
                    yb[i] = y_at(nn, nn - 1, i);
                }
                for f in 0..nf {
                    let hy: f64 = (0..l).map(|i| s.normals[(f, i)] * yb[i]).sum();
                    worst = worst.max(hy - self.steady_off[f]);
                }
            }
        }
        worst.max(0.0)
    }
}

// ------------------------------------------------------------------------------------------------
// SteadyTargetSolver

/// The economic steady-state target (controllers.md §3):
/// `min l(x, u, p)` s.t. `x = Ax + Bu`, `H(Cx + Du) ≤ h_s`. Same Gauss–Newton SQP.
///
/// # Tie-break (on by default, [`SteadyTargetSolver::set_tie_break`])
///
/// `l` depends on `z = (x, u)` only through the features `L z` (`L` an orthonormal basis of
/// the span of every residual's `q` and the rows of its `Q`), so the minimisers form a flat
/// set wherever the constraints leave directions of `ker L` free (the genset cost ignores
/// `ω_t`, `x_vgt`, …): the SQP's answer on it depends on numerics and history. A second,
/// strictly convex QP picks the point of that set nearest the operating point (`z = 0` in
/// model coordinates) in the variable scaling `S` (the typical magnitudes the one-variable
/// facets of `H` put on each variable):
///
/// ```text
///   min ‖S⁻¹ z‖²  s.t.  x = Ax + Bu,  H(Cx + Du) ≤ h_s,  L z = L z*
/// ```
///
/// `z*` is feasible for it and `l` is constant on `L z = L z*`, so the economic cost is the
/// untied optimum's to the QP's equality tolerance, and the target is unique (and the same
/// whatever `z_init`, up to the tolerance).
pub struct SteadyTargetSolver {
    n: usize,
    m: usize,
    nf: usize,
    settings: SqpSettings,
    eng: Engine,
    n_params: usize,
    /// The tie-break QP (None when `L` has full rank: the optimum is then isolated).
    tie: Option<TieBreak>,
    tie_on: bool,
}

/// The tie-break QP of [`SteadyTargetSolver`] and what it needs per solve.
struct TieBreak {
    eng: Engine,
    /// Orthonormal feature rows `L` (r × (n+m)).
    l: DMatrix<f64>,
    /// `H C` and `H D` (variable scales from the one-variable facets).
    hc: DMatrix<f64>,
    hd: DMatrix<f64>,
}

impl SteadyTargetSolver {
    /// Build the target problem once.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] / [`Error::NonFinite`] for malformed matrices or a cost
    /// of dimension ≠ n + m; [`Error::InvalidArgument`] for bad settings.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
        normals: DMatrix<f64>,
        cost: ResidualCost,
        settings: SqpSettings,
    ) -> Result<Self> {
        settings.validate()?;
        let n = a.nrows();
        let m = b.ncols();
        let l = c.nrows();
        let nf = normals.nrows();
        if n == 0 || m == 0 {
            return Err(Error::invalid(
                "A, B",
                "need at least one state and one input",
            ));
        }
        check::matrix("A", &a, n, n)?;
        check::matrix("B", &b, n, m)?;
        check::matrix("C", &c, l, n)?;
        check::matrix("D", &d, l, m)?;
        check::matrix("normals", &normals, nf, l)?;
        if cost.dim() != n + m {
            return Err(Error::dim(
                "economic",
                format!("dimension n + m = {}", n + m),
                cost.dim().to_string(),
            ));
        }
        let mut t = Triplets::default();
        t.block(0, 0, &(&a - DMatrix::<f64>::identity(n, n)), 1.0);
        t.block(0, n, &b, 1.0);
        t.block(n, 0, &(&normals * &c), 1.0);
        t.block(n, n, &(&normals * &d), 1.0);
        let raw: Vec<_> = (0..n + m).map(|k| (k, k, 1.0)).collect();
        let stages = vec![StageMap::new(n + m, &raw)];
        let n_params = cost.n_params();
        // the features the cost sees: span of every q_i and of Q_i's rows
        let nz = n + m;
        let mut rows: Vec<DVector<f64>> = Vec::new();
        for r in cost.residual_terms().iter().filter(|r| r.weight() != 0.0) {
            rows.push(r.q_vec().clone());
            for k in 0..nz {
                rows.push(r.q_mat().row(k).transpose());
            }
        }
        let feat = DMatrix::from_fn(rows.len(), nz, |i, j| rows[i][j]);
        let tie = if feat.nrows() == 0 {
            None
        } else {
            let svd = feat.svd(false, true);
            let smax = svd.singular_values.max();
            let vt = svd.v_t.unwrap_or_else(|| DMatrix::zeros(0, nz));
            let keep: Vec<usize> = (0..svd.singular_values.len())
                .filter(|&i| smax > 0.0 && svd.singular_values[i] > FEATURE_RANK_TOL * smax)
                .collect();
            let l = DMatrix::from_fn(keep.len(), nz, |i, j| vt[(keep[i], j)]);
            if l.nrows() >= nz {
                None
            } else {
                let r = l.nrows();
                let mut tt = Triplets::default();
                tt.block(0, 0, &(&a - DMatrix::<f64>::identity(n, n)), 1.0);
                tt.block(0, n, &b, 1.0);
                tt.block(n, 0, &l, 1.0);
                let hc = &normals * &c;
                let hd = &normals * &d;
                tt.block(n + r, 0, &hc, 1.0);
                tt.block(n + r, n, &hd, 1.0);
                let raw: Vec<_> = (0..nz).map(|k| (k, k, 1.0)).collect();
                let eng = Engine::new(
                    nz,
                    vec![StageMap::new(nz, &raw)],
                    None,
                    None,
                    vec![0.0; nz],
                    tt,
                    n + r,
                    nf,
                    &settings,
                )?;
                Some(TieBreak { eng, l, hc, hd })
            }
        };
        let eng = Engine::new(
            n + m,
            stages,
            Some(cost),
            None,
            vec![0.0; n + m],
            t,
            n,
            nf,
            &settings,
        )?;
        Ok(Self {
            n,
            m,
            nf,
            settings,
            eng,
            n_params,
            tie,
            tie_on: true,
        })
    }

    /// Turn the tie-break on the flat set of minimisers on or off (default on; see the type's
    /// docs). Off, the target is the SQP's point on that set.
    pub fn set_tie_break(&mut self, on: bool) {
        self.tie_on = on;
    }

    /// The nearest point to the operating point on `{L z = L z*}` ∩ `Z_s` (see the type's
    /// docs); `None` when the QP does not solve (the caller keeps `z*`).
    fn tie_break(&mut self, steady_offsets: &DVector<f64>, z_star: &[f64]) -> Option<Vec<f64>> {
        let (n, m, nf) = (self.n, self.m, self.nf);
        let settings = self.settings;
        let tb = self.tie.as_mut()?;
        let r = tb.l.nrows();
        // scales: the largest bound a one-variable facet puts on each variable, else 1
        let mut sc = vec![0.0f64; n + m];
        for f in 0..nf {
            let nzx: Vec<usize> = (0..n).filter(|&k| tb.hc[(f, k)] != 0.0).collect();
            let nzu: Vec<usize> = (0..m).filter(|&k| tb.hd[(f, k)] != 0.0).collect();
            let (k, coef) = match (nzx.as_slice(), nzu.as_slice()) {
                ([k], []) => (*k, tb.hc[(f, *k)]),
                ([], [k]) => (n + *k, tb.hd[(f, *k)]),
                _ => continue,
            };
            sc[k] = sc[k].max((steady_offsets[f] / coef).abs());
        }
        sc.iter_mut().for_each(|x| {
            *x = if x.is_finite() && *x > 0.0 {
                x.clamp(VARIABLE_SCALE_RANGE.0, VARIABLE_SCALE_RANGE.1)
            } else {
                1.0
            }
        });
        tb.eng.set_scaling(&sc, &settings).ok()?;
        tb.eng.set_qp_tol(&settings, settings.qp_tol);
        tb.eng.b.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..r {
            tb.eng.b[n + i] = (0..n + m).map(|j| tb.l[(i, j)] * z_star[j]).sum();
        }
        tb.eng.b[n + r..].copy_from_slice(steady_offsets.as_slice());
        tb.eng.set_diagonal_qp(|k| 2.0 / (sc[k] * sc[k]));
        let (st, _) = tb.eng.solve_qp(true);
        (st == SolveStatus::Solved).then(|| tb.eng.w.clone())
    }

    /// Solve for `(x*_s, u*_s)`. Without `z_init` the SQP starts from the minimum-norm
    /// feasible point (a QP), so the result is deterministic.
    ///
    /// # Errors
    /// Only for bad dimensions or non-finite input; an empty `Z_s` is status `Infeasible`.
    pub fn solve(
        &mut self,
        steady_offsets: &DVector<f64>,
        p: &DVector<f64>,
        z_init: Option<&DVector<f64>>,
    ) -> Result<TargetSolution> {
        let clock = Instant::now();
        let (n, m) = (self.n, self.m);
        check::vector("steady_offsets", steady_offsets.as_slice(), self.nf)?;
        check::vector("p", p.as_slice(), self.n_params)?;
        if let Some(z) = z_init {
            check::vector("z_init", z.as_slice(), n + m)?;
        }
        self.eng.b.iter_mut().for_each(|x| *x = 0.0);
        self.eng.b[n..].copy_from_slice(steady_offsets.as_slice());
        let mut qp_status = SolveStatus::Solved;
        let mut start_feasible = false;
        match z_init {
            Some(z) => self.eng.v.copy_from_slice(z.as_slice()),
            None => {
                // feasibility QP: min ‖z‖²
                let settings = self.settings;
                self.eng.set_qp_tol(&settings, settings.qp_tol);
                self.eng.set_diagonal_qp(|_| 2.0);
                let (st, _) = self.eng.solve_qp(true);
                qp_status = st;
                if st == SolveStatus::Solved {
                    let w = self.eng.w.clone();
                    self.eng.v.copy_from_slice(&w);
                    start_feasible = true;
                }
            }
        }
        let (status, iterations) = if qp_status != SolveStatus::Solved {
            (qp_status, 0)
        } else {
            let out = self
                .eng
                .sqp(p.as_slice(), &self.settings, start_feasible, &clock);
            (out.status, out.iterations)
        };
        let mut v = self.eng.v.clone();
        if self.tie_on && status == SolveStatus::Solved {
            if let Some(z) = self.tie_break(steady_offsets, &v) {
                v = z;
            }
        }
        let cost = self.eng.stage_cost_value(&v, p.as_slice());
        Ok(TargetSolution {
            status,
            x: DVector::from_column_slice(&v[..n]),
            u: DVector::from_column_slice(&v[n..n + m]),
            cost,
            iterations,
        })
    }

    /// Replace the tolerances and limits.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for non-positive tolerances or limits.
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<()> {
        settings.validate()?;
        self.settings = settings;
        self.eng.update_settings(&settings);
        Ok(())
    }

    /// Worst violation of the target constraints at `(x, u)` for the last offsets.
    pub fn violation(&self, x: &DVector<f64>, u: &DVector<f64>) -> f64 {
        if x.len() != self.n || u.len() != self.m {
            return f64::NAN;
        }
        let mut v = x.as_slice().to_vec();
        v.extend_from_slice(u.as_slice());
        let mut av = vec![0.0; self.eng.b.len()];
        self.eng.violation(&v, &mut av)
    }
}
