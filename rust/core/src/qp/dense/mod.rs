//! Dense convex QPs by the Goldfarb–Idnani dual active-set method.
//!
//! Where things are: this file has the workspace, its public interface and these docs;
//! `iterate.rs` the iteration (start, equalities, warm start, the adds with their partial,
//! dual and penalty steps); `factors.rs` the factors `J`, `R` and what is solved with them
//! (directions, Givens updates, the KKT solve, the polish, the outputs); `penalty.rs` the
//! exact penalties' bookkeeping. The shared kernels are in `qp/kernels.rs`.
//!
//! [`DenseQp`] solves
//!
//! ```text
//!     minimise  ½ xᵀHx + fᵀx   subject to  A_eq x = b_eq,   A_in x ≤ b_in,
//! ```
//!
//! with `H` symmetric positive definite, for the small dense problems of an
//! MPC SQP loop (n ≈ 20–80 variables, a few equalities, a few hundred
//! inequalities), thousands of times per second. The workspace is built once
//! for given sizes and a solve allocates nothing.
//!
//! # Method
//!
//! This is the algorithm of Goldfarb and Idnani (1983), organised as in the
//! well-known `quadprog` code. With `H = LLᵀ` (Cholesky) the method keeps
//!
//! * `J = L⁻ᵀQ` (n × n) and an upper-triangular `R` (q × q) such that
//!   `JᵀN = [R; 0]`, where the columns of `N` are the normals `n_k = −a_k` of
//!   the `q` constraints in the active set (so `J Jᵀ = H⁻¹`, the first `q`
//!   columns of `J` span `H⁻¹N` and the last `n − q` columns span the null space
//!   of `Nᵀ` in the `H⁻¹` metric);
//! * an iterate `x` that minimises the objective on the active set with
//!   multipliers `u ≥ 0` for the active inequalities (dual feasibility).
//!
//! It starts at the unconstrained minimiser `x = −H⁻¹f` with `J = L⁻ᵀ`, adds the
//! equality rows one after the other (full steps, multipliers free), then
//! repeatedly adds the **most violated** inequality `p` (largest violation over
//! row norm, i.e. the farthest half-space): with `d = Jᵀn_p`, the primal step
//! direction is `z = J₂d₂` (the part of `H⁻¹n_p` that keeps the active rows
//! fixed) and the dual direction is `r = R⁻¹d₁`. The full step `t₂ = −s_p/‖d₂‖²`
//! makes `p` active; the partial step `t₁ = min_{r_k > 0} u_k/r_k` is where an
//! active inequality's multiplier would turn negative. The smaller step is
//! taken: a full step adds `p` (Givens rotations zero `d₂` below its first entry
//! and append a column to `R`), a partial step drops the blocking constraint
//! (Givens rotations restore `R`'s triangular form) and the loop continues with
//! the same `p`. When `p` is linearly dependent on the active set (`z ≈ 0`)
//! only the dual step exists; if no multiplier blocks it the dual is unbounded
//! and the QP is **infeasible** ([`QpStatus::Infeasible`]). The dual objective
//! increases strictly on every primal step, so no active set repeats.
//!
//! When no inactive row is violated the active set is final and the answer is
//! **polished**: `x` and the multipliers are recomputed from the active set as
//! the solution of the equality-constrained KKT system, using the factors `J`,
//! `R` as the solver, followed by one step of iterative refinement with the
//! residuals computed from the original `H`, `A` and `b`. The active rows then
//! hold to rounding (≈1e-16 relative to `|b_i| + ‖a_i‖‖x‖` in the tests) even
//! for Hessians with condition numbers around 1e10 (regularised Gauss–Newton
//! Hessians with 1e-6-curvature slack variables), where the incremental
//! iterate leaves stationarity residuals of order 1e-7.
//!
//! # Warm start
//!
//! In an SQP consecutive QPs almost always share their active set, and the cold
//! start above spends one add (and often some drops) per active row.
//! [`DenseQp::solve_warm`] / [`DenseQp::resolve_warm`] take a guess of the
//! active inequality rows and, after the equalities, add them as if they were
//! equalities (full steps, multipliers free; out-of-range, duplicate and
//! linearly dependent rows, by the `dependence` test below, are skipped). Then,
//! while a guessed row has a negative multiplier, the most negative one is
//! dropped; each time `x` and the multipliers on the remaining working set are
//! recomputed from `J`, `R` by one KKT solve (no new factorisation of `H`, no
//! refinement: a change step drops 5–15 guessed rows, and refining each set cost
//! about a sixth of its QP). The set where no multiplier is negative is then
//! refined as in the polish, from that solve, and dropping goes on if its refined
//! multipliers disagree. That restores the invariant of the method — `x`
//! minimises the QP with the active rows as equalities and the active
//! inequalities have multipliers `≥ 0` — and the ordinary iteration continues
//! from there with all its tolerances, statuses and the final polish. An exact
//! guess therefore costs one add per row (`d = Jᵀn_p` and the rotations, about
//! `3n²` flops each), one KKT solve, its refinement, the final polish and one slack
//! scan, and takes no step of the ordinary iteration
//! ([`DenseQp::iterations`] is 0). An empty guess is exactly the cold start.
//!
//! # Exact penalties
//!
//! [`DenseQp::set_penalties`] turns inequality rows into exact L1 penalties: with a weight
//! `ρ_i` row `i` may be violated at the cost `ρ_i (a_iᵀx − b_i)⁺`, which is the QP with a
//! slack `s_i ≥ 0`, `a_iᵀx − s_i ≤ b_i` and the cost `ρ_i s_i` with the slack eliminated.
//! In the dual that only bounds the row's multiplier, `0 ≤ y_i ≤ ρ_i`, and the method stays
//! Goldfarb–Idnani's on the bounded dual: a row whose multiplier reaches `ρ_i` (the row
//! being added, or an active one whose multiplier grows on the way) leaves the active set
//! *held at its penalty* — its contribution `ρ_i a_i` moves into the linear term and the row
//! is reversed (`−a_iᵀx ≤ −b_i`, multiplier `ρ_i − y_i ≥ 0`), so that a held row that turns
//! satisfied is "violated" in its reversed form and is added back like any other. The iterate
//! stays a minimiser on its active set with every multiplier in its bounds, the dual
//! objective still increases at every step, and a penalised QP is never infeasible through
//! its penalised rows. [`DenseQp::penalised`] lists the rows held at their penalty at the
//! solution (violated, or on their bound with the multiplier at `ρ_i`);
//! [`DenseQp::set_penalised_guess`] warm-starts the next solve with such rows.
//!
//! # Tolerances
//!
//! All decisions are relative ([`QpTolerances`]); like the rest of the crate
//! (see [`crate::tolerances`]) the scales are homogeneous, without an absolute
//! floor, so scaling a row or the whole problem changes no decision:
//!
//! * inequality `i` is *violated* when `a_iᵀx − b_i > feasibility · (|b_i| + ‖a_i‖‖x‖)`
//!   (the right side bounds the rounding error of the residual);
//! * the new row `p` is *linearly dependent* on the active set when
//!   `‖d₂‖ ≤ dependence · ‖J‖_F ‖a_p‖` (`‖J‖_F = ‖L⁻¹‖_F` is invariant under the
//!   rotations and bounds the rounding error of `d₂`);
//! * a dependent row whose violation is at most `degenerate · (|b_p| + ‖a_p‖‖x‖)`
//!   (a degenerate vertex, more active rows than the dimension allows, seen
//!   through rounding) is treated as satisfied instead of as a Farkas
//!   certificate; such a row is reconsidered after the next primal step. A
//!   dependent consistent equality row (redundant equality) is skipped the
//!   same way and gets multiplier 0;
//! * `H` is *not positive definite* when a Cholesky pivot falls to
//!   `n · ε · H_jj` or below ([`QpStatus::NotConvex`]).
//!
//! # Complexity
//!
//! [`DenseQp::solve`] factors `H` (Cholesky, `n³/3` flops, and the inverse of
//! `L`, `n³/6`); [`DenseQp::resolve`] reuses the factor. Each iteration (one
//! constraint added or dropped) costs `O(n² + m n)` with `m` the number of
//! inequality rows: `m n` for the residuals, `n²` for `d`, `z` and the Givens
//! rotations. The number of iterations is typically the number of active
//! inequalities plus a few drops.
//!
//! # Non-finite data
//!
//! NaN or infinite entries in any argument are rejected with
//! [`Error::NonFinite`] naming the argument (nothing is solved). A breakdown
//! inside the method on finite data (overflow, a rank-deficient active set that
//! the dependence test did not catch) returns [`QpStatus::NumericalError`].

mod factors;
mod iterate;
mod penalty;

use nalgebra::DMatrix;

use super::kernels::dot;
use crate::check;
use crate::error::{Error, Result};
use crate::tolerances::QpTolerances;

/// Outcome of [`DenseQp::solve`] / [`DenseQp::resolve`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// Optimal: `x`, the multipliers and the active set satisfy the KKT conditions.
    Solved,
    /// The constraints have no common point (the dual is unbounded); `x` is the
    /// last iterate and is not feasible.
    Infeasible,
    /// The iteration limit was reached; `x` is the last (dual feasible, primal
    /// infeasible) iterate.
    MaxIterations,
    /// `H` is not (numerically) positive definite: its Cholesky factorisation
    /// failed. Nothing was solved and the factor of a previous call is lost.
    NotConvex,
    /// A breakdown on finite data (overflow or a rank-deficient active set).
    NumericalError,
}

/// Workspace of the dense Goldfarb–Idnani solver for fixed sizes `n`, `n_eq`,
/// `n_in`; every buffer is allocated in [`DenseQp::new`] and a solve allocates
/// nothing.
#[derive(Clone, Debug)]
pub struct DenseQp {
    n: usize,
    n_eq: usize,
    n_in: usize,
    tol: QpTolerances,
    /// Copy of the caller's H (for residuals and the objective).
    h: DMatrix<f64>,
    /// Cholesky factor (lower triangle) and scratch for L⁻¹.
    l: DMatrix<f64>,
    /// L⁻ᵀ, the starting J of every solve.
    j0: DMatrix<f64>,
    /// Frobenius norm of J (invariant under the rotations).
    j_frob: f64,
    factored: bool,
    j: DMatrix<f64>,
    r: DMatrix<f64>,
    x: Vec<f64>,
    /// Slacks b_in − A_in x.
    s: Vec<f64>,
    row_norm: Vec<f64>,
    /// The caller's promise that `A_eq`, `A_in` are the same at every call
    /// ([`DenseQp::set_fixed_rows`]), and whether they have been checked (and `row_norm`
    /// computed) once.
    fixed_rows: bool,
    rows_checked: bool,
    /// Normal of the constraint being added (−a_p).
    np: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    rv: Vec<f64>,
    /// Multipliers and constraint ids (eq row i → i, inequality row p → n_eq + p)
    /// of the active set, in the order of R's columns.
    u: Vec<f64>,
    act: Vec<usize>,
    q: usize,
    is_active: Vec<bool>,
    ignored: Vec<bool>,
    /// Scratch of `most_violated`: violation over row norm of each candidate.
    score: Vec<f64>,
    // polish scratch
    px: Vec<f64>,
    pu: Vec<f64>,
    rg: Vec<f64>,
    rh: Vec<f64>,
    y_eq: Vec<f64>,
    y_in: Vec<f64>,
    active: Vec<usize>,
    obj: f64,
    iters: usize,
    /// Guessed rows kept / dropped (negative multiplier) in the warm-start phase.
    warm_added: usize,
    warm_dropped: usize,
    /// The warm-start phase left a polished iterate (x, u recomputed from the factors).
    warm_polished: bool,
    viol: f64,
    status: QpStatus,
    /// Exact-penalty weights of the inequality rows (`+∞`: a hard row), see
    /// [Exact penalties](self#exact-penalties), and whether any is finite.
    cap: Vec<f64>,
    has_caps: bool,
    /// Rows held at their penalty in the iteration (the row reversed).
    flip: Vec<bool>,
    /// Rows the next warm solve starts held at their penalty.
    flip_guess: Vec<usize>,
    /// `f + Σ_{held} ρ_i a_i`: the linear term the iteration sees.
    f_eff: Vec<f64>,
    /// The rows held at their penalty (and not active) at the solution, ascending.
    penalised: Vec<usize>,
}

/// `m` is `rows × cols` with finite entries; a matrix without rows may have any number of
/// columns (a QP without equality or inequality rows).
fn check_rows(what: &str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    let cols = if rows == 0 && m.nrows() == 0 {
        m.ncols()
    } else {
        cols
    };
    check::matrix(what, m, rows, cols)
}

/// The 2-norm `‖x‖` (one dot product).
#[inline]
fn norm2(x: &[f64]) -> f64 {
    dot(x, x).sqrt()
}

/// One QP's data besides `H` (whose factor the workspace keeps): the linear term, the
/// constraint rows and their right-hand sides, validated by [`DenseQp::check_data`].
#[derive(Clone, Copy)]
struct QpData<'a> {
    f: &'a [f64],
    a_eq: &'a DMatrix<f64>,
    b_eq: &'a [f64],
    a_in: &'a DMatrix<f64>,
    b_in: &'a [f64],
}

/// Copy constraint `id`'s row into `out` (`a_eq` rows first, then `a_in`).
#[inline]
fn row_of(id: usize, n_eq: usize, a_eq: &DMatrix<f64>, a_in: &DMatrix<f64>, out: &mut [f64]) {
    let (a, i) = if id < n_eq {
        (a_eq, id)
    } else {
        (a_in, id - n_eq)
    };
    for (c, o) in out.iter_mut().enumerate() {
        *o = a[(i, c)];
    }
}

impl DenseQp {
    /// A workspace for `n` variables, `n_eq` equality rows and `n_in`
    /// inequality rows, with the default [`QpTolerances`].
    pub fn new(n: usize, n_eq: usize, n_in: usize) -> Self {
        DenseQp {
            n,
            n_eq,
            n_in,
            tol: QpTolerances::default(),
            h: DMatrix::zeros(n, n),
            l: DMatrix::zeros(n, n),
            j0: DMatrix::zeros(n, n),
            j_frob: 0.0,
            factored: false,
            j: DMatrix::zeros(n, n),
            r: DMatrix::zeros(n, n),
            x: vec![0.0; n],
            s: vec![0.0; n_in],
            row_norm: vec![0.0; n_in],
            fixed_rows: false,
            rows_checked: false,
            np: vec![0.0; n],
            d: vec![0.0; n],
            z: vec![0.0; n],
            rv: vec![0.0; n],
            u: vec![0.0; n],
            act: vec![0; n],
            q: 0,
            is_active: vec![false; n_in],
            ignored: vec![false; n_in],
            score: vec![0.0; n_in],
            px: vec![0.0; n],
            pu: vec![0.0; n],
            rg: vec![0.0; n],
            rh: vec![0.0; n],
            y_eq: vec![0.0; n_eq],
            y_in: vec![0.0; n_in],
            active: Vec::with_capacity(n),
            obj: 0.0,
            iters: 0,
            warm_added: 0,
            warm_dropped: 0,
            warm_polished: false,
            viol: 0.0,
            status: QpStatus::NotConvex,
            cap: vec![f64::INFINITY; n_in],
            has_caps: false,
            flip: vec![false; n_in],
            flip_guess: Vec::new(),
            f_eff: vec![0.0; n],
            penalised: Vec::with_capacity(n_in),
        }
    }

    /// The tolerances in use.
    pub fn tolerances(&self) -> QpTolerances {
        self.tol
    }

    /// Replace the tolerances.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] unless every field is finite and in `[0, 1)`.
    pub fn set_tolerances(&mut self, tol: QpTolerances) -> Result<()> {
        tol.validate()?;
        self.tol = tol;
        Ok(())
    }

    /// Solve `min ½xᵀHx + fᵀx  s.t.  A_eq x = b_eq,  A_in x ≤ b_in`.
    ///
    /// `h` is n × n, symmetric positive definite (only its lower triangle is
    /// read; symmetry is assumed), `a_eq` is `n_eq × n` and `a_in` is
    /// `n_in × n` (row i is constraint i); a matrix with zero rows may have any
    /// number of columns. At most `max_iter` iterations (one inequality added or
    /// dropped each) are taken. The Cholesky factor of `h` is kept for
    /// [`DenseQp::resolve`].
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] naming the argument and its expected shape;
    /// [`Error::NonFinite`] for NaN or infinite entries. Solver outcomes are the
    /// returned [`QpStatus`].
    // the QP's six arrays in quadprog's order, the public signature tests and benches call
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        h: &DMatrix<f64>,
        f: &[f64],
        a_eq: &DMatrix<f64>,
        b_eq: &[f64],
        a_in: &DMatrix<f64>,
        b_in: &[f64],
        max_iter: usize,
    ) -> Result<QpStatus> {
        self.flip_guess.clear();
        self.solve_warm(h, f, a_eq, b_eq, a_in, b_in, &[], max_iter)
    }

    /// As [`DenseQp::solve`] with the `H` (and its Cholesky factor) of the last
    /// successful factorisation; only `f`, the constraint matrices and the
    /// right-hand sides may change. Saves the `O(n³)` factorisation.
    ///
    /// # Errors
    /// As [`DenseQp::solve`], and [`Error::InvalidArgument`] when no factor is
    /// available (no previous `solve`, or its `H` was not positive definite).
    pub fn resolve(
        &mut self,
        f: &[f64],
        a_eq: &DMatrix<f64>,
        b_eq: &[f64],
        a_in: &DMatrix<f64>,
        b_in: &[f64],
        max_iter: usize,
    ) -> Result<QpStatus> {
        self.flip_guess.clear();
        self.resolve_warm(f, a_eq, b_eq, a_in, b_in, &[], max_iter)
    }

    /// Like [`DenseQp::solve`], but first adds the inequality rows `guess`
    /// (indices into `A_in`, any order; out-of-range, duplicate or linearly
    /// dependent ones are skipped) to the active set — the warm start for a
    /// sequence of QPs whose active sets change little (see
    /// [Warm start](self#warm-start)).
    ///
    /// An empty `guess` is exactly [`DenseQp::solve`]. When `guess` is the
    /// optimal active set the ordinary iteration takes no step:
    /// [`DenseQp::iterations`] counts only the steps after the guess phase, and
    /// [`DenseQp::warm_added`] / [`DenseQp::warm_dropped`] say what happened to
    /// the guess.
    ///
    /// # Errors
    /// As [`DenseQp::solve`].
    // the arguments of `solve` plus the guess (public signature, see `solve`)
    #[allow(clippy::too_many_arguments)]
    pub fn solve_warm(
        &mut self,
        h: &DMatrix<f64>,
        f: &[f64],
        a_eq: &DMatrix<f64>,
        b_eq: &[f64],
        a_in: &DMatrix<f64>,
        b_in: &[f64],
        guess: &[usize],
        max_iter: usize,
    ) -> Result<QpStatus> {
        let qp = QpData {
            f,
            a_eq,
            b_eq,
            a_in,
            b_in,
        };
        if self.fixed_rows {
            check::shape("H", h, self.n, self.n)?;
        } else {
            check::matrix("H", h, self.n, self.n)?;
        }
        self.check_data(qp)?;
        if !self.factor(h) {
            self.reset_outputs();
            self.status = QpStatus::NotConvex;
            return Ok(self.status);
        }
        Ok(self.run(qp, guess, max_iter))
    }

    /// As [`DenseQp::resolve`] with the warm start of [`DenseQp::solve_warm`]:
    /// the factor of the last `H` and the inequality rows `guess` added first.
    ///
    /// # Errors
    /// As [`DenseQp::resolve`].
    // the arguments of `resolve` plus the guess (public signature, see `solve`)
    #[allow(clippy::too_many_arguments)]
    pub fn resolve_warm(
        &mut self,
        f: &[f64],
        a_eq: &DMatrix<f64>,
        b_eq: &[f64],
        a_in: &DMatrix<f64>,
        b_in: &[f64],
        guess: &[usize],
        max_iter: usize,
    ) -> Result<QpStatus> {
        let qp = QpData {
            f,
            a_eq,
            b_eq,
            a_in,
            b_in,
        };
        if !self.factored {
            return Err(Error::invalid(
                "DenseQp::resolve",
                "no factor of H: call solve (with a positive definite H) first",
            ));
        }
        self.check_data(qp)?;
        Ok(self.run(qp, guess, max_iter))
    }

    /// The solution (or last iterate, see [`QpStatus`]).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// `½xᵀHx + fᵀx` at [`DenseQp::x`].
    pub fn objective(&self) -> f64 {
        self.obj
    }

    /// Multipliers of the equality rows (KKT:
    /// `Hx + f + A_eqᵀ y_eq + A_inᵀ y_in = 0`). A redundant (dependent,
    /// consistent) equality row gets 0.
    pub fn y_eq(&self) -> &[f64] {
        &self.y_eq
    }

    /// Multipliers of the inequality rows, ≥ 0 and zero off the active set.
    pub fn y_in(&self) -> &[f64] {
        &self.y_in
    }

    /// Indices of the active inequality rows at the solution (ascending).
    pub fn active(&self) -> &[usize] {
        &self.active
    }

    /// Iterations of the last solve (inequalities added or dropped). After a
    /// warm start only the steps of the ordinary iteration count, not the
    /// guess phase: 0 when the guess was the optimal active set.
    pub fn iterations(&self) -> usize {
        self.iters
    }

    /// Guessed rows kept by the warm start of the last solve: added (not
    /// skipped as out of range, duplicate or dependent) and not dropped for a
    /// negative multiplier. 0 after a cold solve.
    pub fn warm_added(&self) -> usize {
        self.warm_added
    }

    /// Guessed rows the warm start of the last solve added and then dropped
    /// again for a negative multiplier.
    pub fn warm_dropped(&self) -> usize {
        self.warm_dropped
    }

    /// Status of the last solve.
    pub fn status(&self) -> QpStatus {
        self.status
    }

    /// Make inequality rows exact L1 penalties (see
    /// [Exact penalties](self#exact-penalties)): `penalty[i]` is the weight `ρ_i > 0` of
    /// row `i`, `f64::INFINITY` for a hard row (the default). Kept for every later solve.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `penalty` has `n_in` entries;
    /// [`Error::InvalidArgument`] for an entry that is NaN or not `> 0`.
    pub fn set_penalties(&mut self, penalty: &[f64]) -> Result<()> {
        if penalty.len() != self.n_in {
            return Err(Error::dim(
                "penalty",
                format!("({},)", self.n_in),
                format!("({},)", penalty.len()),
            ));
        }
        if let Some(bad) = penalty.iter().find(|&&w| w.is_nan() || w <= 0.0) {
            return Err(Error::invalid(
                "DenseQp::set_penalties",
                format!("every penalty must be > 0 (f64::INFINITY: a hard row), got {bad}"),
            ));
        }
        self.cap.copy_from_slice(penalty);
        self.has_caps = penalty.iter().any(|w| w.is_finite());
        Ok(())
    }

    /// The penalised rows the next warm solve ([`DenseQp::solve_warm`],
    /// [`DenseQp::resolve_warm`]) starts held at their penalty (indices into `A_in`; hard,
    /// out-of-range and duplicate entries are ignored), e.g. the last solve's
    /// [`DenseQp::penalised`]. Used once; a cold solve ignores it.
    pub fn set_penalised_guess(&mut self, rows: &[usize]) {
        self.flip_guess.clear();
        self.flip_guess.extend_from_slice(rows);
    }

    /// The penalised rows held at their penalty at the solution and not active (multiplier
    /// `ρ_i`, the row violated or on its bound), ascending.
    pub fn penalised(&self) -> &[usize] {
        &self.penalised
    }

    /// Largest constraint violation at [`DenseQp::x`], in the units of `b`:
    /// `max(max_i |a_eq,iᵀx − b_eq,i|, max_i (a_in,iᵀx − b_in,i)⁺)`.
    pub fn max_violation(&self) -> f64 {
        self.viol
    }

    fn check_data(&self, qp: QpData<'_>) -> Result<()> {
        let QpData {
            f,
            a_eq,
            b_eq,
            a_in,
            b_in,
        } = qp;
        check::vector("f", f, self.n)?;
        check::vector("b_eq", b_eq, self.n_eq)?;
        check::vector("b_in", b_in, self.n_in)?;
        if self.fixed_rows && self.rows_checked {
            return Ok(());
        }
        check_rows("A_eq", a_eq, self.n_eq, self.n)?;
        check_rows("A_in", a_in, self.n_in, self.n)
    }

    /// Promise that every later call passes the same `A_eq` and `A_in` (a caller that owns
    /// constant constraint rows, as the reduced horizon QP does): they are then checked, and
    /// their row norms computed, at the first call only. `H` is not checked entry by entry
    /// either (its Cholesky factorisation rejects a non-finite entry of its lower triangle,
    /// the only one it reads); `f` and the right-hand sides still are.
    pub(crate) fn set_fixed_rows(&mut self) {
        self.fixed_rows = true;
        self.rows_checked = false;
    }

    fn reset_outputs(&mut self) {
        self.x.fill(0.0);
        self.y_eq.fill(0.0);
        self.y_in.fill(0.0);
        self.active.clear();
        self.obj = 0.0;
        self.iters = 0;
        self.warm_added = 0;
        self.warm_dropped = 0;
        self.viol = f64::INFINITY;
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{dmatrix, DMatrix};

    use super::{DenseQp, QpStatus};

    /// `min ½‖x‖² − x₀ − x₁` s.t. `x₀ + x₁ ≤ 1`, `x₀ − x₁ ≤ b`.
    fn solve(qp: &mut DenseQp, h: &DMatrix<f64>, b: &[f64]) -> (QpStatus, Vec<f64>) {
        let a = dmatrix![1.0, 1.0; 1.0, -1.0];
        let none = DMatrix::zeros(0, 2);
        let st = qp
            .solve_warm(h, &[-1.0, -1.0], &none, &[], &a, b, &[], 50)
            .unwrap();
        (st, qp.x().to_vec())
    }

    #[test]
    fn fixed_rows_skip_only_the_checks_of_the_constant_rows() {
        let h = DMatrix::identity(2, 2);
        let (mut plain, mut fixed) = (DenseQp::new(2, 0, 2), DenseQp::new(2, 0, 2));
        fixed.set_fixed_rows();
        for b in [[1.0, 0.5], [1.0, -0.5], [2.0, 0.0]] {
            let (sp, xp) = solve(&mut plain, &h, &b);
            let (sf, xf) = solve(&mut fixed, &h, &b);
            assert_eq!(sp, QpStatus::Solved);
            assert_eq!((sp, &xp), (sf, &xf));
        }
        // the right-hand side is still checked, and a non-finite H still refused
        let a = dmatrix![1.0, 1.0; 1.0, -1.0];
        let none = DMatrix::zeros(0, 2);
        let bad_b = fixed.solve_warm(&h, &[-1.0, -1.0], &none, &[], &a, &[f64::NAN, 0.0], &[], 50);
        assert!(bad_b.is_err());
        let mut bad_h = h.clone();
        bad_h[(1, 0)] = f64::NAN;
        bad_h[(0, 1)] = f64::NAN;
        assert_eq!(
            solve(&mut fixed, &bad_h, &[1.0, 0.5]).0,
            QpStatus::NotConvex
        );
    }
}
