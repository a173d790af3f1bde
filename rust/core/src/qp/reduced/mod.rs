//! The horizon QP in reduced (null-space) form, solved by a dense active-set method.
//!
//! The horizon QP of [`crate::mpc`] is, in the scaled variables `ṽ = D⁻¹ v`,
//!
//! ```text
//!   min ½ ṽᵀP̃ṽ + q̃ᵀṽ   s.t.   Ã_eq ṽ = b_eq,   Ã_in ṽ ≤ b_in
//! ```
//!
//! with about twice as many equality rows (the dynamics, the terminal condition) as degrees
//! of freedom. Every feasible point is `ṽ = ṽ_p + Z θ` with `Z` an orthonormal basis of
//! `ker Ã_eq` and `ṽ_p` a particular solution, `S = Ã_eq⁺` of the row-normalised equalities
//! applied to `b_eq` with one step of iterative refinement; `Z` and `S` come from one SVD
//! at construction. What is left is a small dense QP in `θ` (36 variables for the genset at
//! N = 10 instead of 99 variables and 66 equalities):
//!
//! ```text
//!   min ½ θᵀ(ZᵀP̃Z)θ + (Zᵀ(P̃ṽ_p + q̃))ᵀθ   s.t.   (Ã_in Z) θ ≤ b_in − Ã_in ṽ_p
//! ```
//!
//! `Ã_in Z` is constant; rows of it that vanish (outputs fixed by `x̂`, e.g. pure-state
//! rows at stage 0) are checked once and left out. Per QP the reduced Hessian is formed from
//! the stage factors `H_s = F_sᵀF_s` of the Gauss–Newton model (rank·nz² per stage, see
//! [`ReducedQp::set_stages`]), then:
//!
//! 1. **Guess**: the previous QP's active rows `W` are taken as equalities and the
//!    equality-constrained QP is solved by the null-space method (Householder QR of
//!    `G_Wᵀ`, cached while `W` is unchanged; Cholesky of the small reduced Hessian, cached
//!    while `W` and the Hessian are unchanged: a fixed `P`, or the SQP's kept model). If the
//!    answer satisfies every row and its multipliers are `≥ 0` it is the optimum (the KKT
//!    conditions are sufficient for a convex QP). Inside an SQP the active set rarely
//!    changes between iterations and little between steps, so most QPs end here.
//! 2. Otherwise one **primal-dual active-set round**: the guess less its rows with a
//!    negative multiplier, plus the rows its answer violates, solved the same way (the new
//!    `x̂` of a step typically makes a row or two active or releases them). Its answer is
//!    accepted by the same KKT test. (A soft problem takes the round only while no row is
//!    held at its penalty.)
//! 3. Otherwise **Goldfarb–Idnani** ([`crate::qp::DenseQp`]), warm-started from the guess
//!    (its rows that keep a non-negative multiplier), to the exact optimum on its active set.
//!
//! An interior point needs 10–20 factorisations per QP whatever the starting point; here a
//! QP costs one small QR (often cached) and a few dense products.
//!
//! # The soft problem
//!
//! The soft horizon QP relaxes output rows by slacks, `a_iᵀv − s_i ≤ b_i`, `s_i ≥ 0`, with
//! the exact penalty `ρ s_i` ([`SoftSlacks`]). The slacks are not variables of the reduced
//! QP: `Z` spans the null space of the equalities over the other variables only (a slack
//! enters no equality), so the reduced QP is the hard problem's, of the hard problem's size,
//! and each relaxed row becomes an exact penalty `ρ (g_iθ − r_i)⁺` of it — in the dual a
//! bound `y_i ≤ ρ` on its multiplier ([`DenseQp::set_penalties`]). The guess carries the rows
//! held at their penalty too (their `ρ g_i` moved into the linear term, each checked to be
//! violated or on its bound), and the slacks of the answer are `s_i = (a_iᵀv − b_i)⁺`.
//! The slacks' share of the proximal term `μ‖ṽ − ṽ_k‖²` is left out (the slack is a
//! function of the other variables at the optimum; at a fixed point of the SQP the term
//! vanishes anyway).
//!
//! The caller ([`crate::mpc`]) certifies every answer row by row against the original
//! (unreduced) constraints and falls back to clarabel when the reduced solve fails.

// dense index loops over small matrices read better than iterator chains here
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use nalgebra::DMatrix;

mod guess;

use guess::{GuessData, GuessWork};

use super::kernels::{dot, sym_upper_mul_acc};
use super::{DenseQp, QpStatus, QpTolerances};
use crate::tolerances::{
    ACTIVE_SET_FEAS_TOL, CONSTANT_ROW_TOL, NULL_SPACE_RANK_TOL, REDUCED_QP_FEAS_TOL,
    VANISHING_ROW_TOL,
};

/// Largest reduced dimension solved densely: beyond it clarabel's sparse factorisation (or
/// the stage form) is the better tool. The soft problem's slacks do not count: they are
/// eliminated (see [The soft problem](self#the-soft-problem)).
pub(crate) const MAX_REDUCED_DIM: usize = 120;

/// The most rows (dropped plus added) a primal-dual round changes before its outcomes are
/// watched ([`RoundRecord`]). On the genset's closed loop (CT-TEMPC, N = 10 and 16) rounds
/// that change one row answered in 49 % and 91 % of the cases, two rows in 20 %, three or
/// more in 3 % (10 of 330): there a large round's factorisation is only a cost before the
/// dual method. CT-TMPC's large rounds (one convex QP per step) answered in 45 %.
const MAX_ROUND_CHANGES: usize = 2;

/// The outcomes of the large primal-dual rounds (more than [`MAX_ROUND_CHANGES`] rows) of
/// one reduced QP, so that they are tried only where they pay: a round costs one
/// factorisation, a failed one is followed by the dual method anyway. Past
/// [`RoundRecord::WINDOW`] attempts the counts are halved, so the record follows the
/// problem; while large rounds are skipped, every [`RoundRecord::PROBE`]-th is still tried.
#[derive(Debug, Default, Clone, Copy)]
struct RoundRecord {
    tried: u32,
    answered: u32,
    skipped: u32,
}

impl RoundRecord {
    /// Attempts before the record decides anything, and the size of its window.
    const MIN_TRIED: u32 = 8;
    const WINDOW: u32 = 64;
    /// The least share of answered rounds (1 in 8) for which large rounds are tried.
    const MIN_SHARE: u32 = 8;
    const PROBE: u32 = 16;

    fn worth_trying(&mut self) -> bool {
        if self.tried < Self::MIN_TRIED || self.answered * Self::MIN_SHARE >= self.tried {
            return true;
        }
        self.skipped += 1;
        if self.skipped >= Self::PROBE {
            self.skipped = 0;
            return true;
        }
        false
    }

    fn record(&mut self, answered: bool) {
        self.tried += 1;
        self.answered += u32::from(answered);
        if self.tried >= Self::WINDOW {
            self.tried /= 2;
            self.answered /= 2;
        }
    }
}

/// A relaxed row not held at its penalty whose excess over its bound is at most this much of
/// its terms gets no slack (the soft problem's [`ReducedQp::fill_slacks`]): half the caller's
/// per-row certificate, which such a row then passes without one.
const UNPAID_EXCESS: f64 = 0.5 * ACTIVE_SET_FEAS_TOL;

/// Dual active-set iterations allowed per QP before handing it to clarabel.
const MAX_ACTIVE_SET_ITER: usize = 500;

/// The soft problem's relaxed rows (see [The soft problem](self#the-soft-problem)): slack
/// `k` (`k < count`) is variable `first_col + k`, relaxes the inequality row
/// `first_row + k` (coefficient `−1`) and has the cost `penalty · s` (its own row `s ≥ 0`
/// is left to the row checks).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SoftSlacks {
    pub(crate) first_col: usize,
    pub(crate) first_row: usize,
    pub(crate) count: usize,
    pub(crate) penalty: f64,
}

/// Where the solution `θ` came from.
#[derive(Clone, Copy)]
enum Theta {
    Guess,
    DualActiveSet,
}

/// One horizon QP in reduced form (see the module docs).
pub(crate) struct ReducedQp {
    nv: usize,
    n_eq: usize,
    /// The pattern of P (upper CSC), fixed for the SQP workspace.
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    /// `Z` (nv × nz), orthonormal basis of `ker Ã_eq`.
    z: DMatrix<f64>,
    /// `S = Ã_eq⁺` (nv × n_eq).
    s_op: DMatrix<f64>,
    /// `Ã_in Z` (rows `kept` only, × nz) and its transpose (rows as contiguous columns).
    g: DMatrix<f64>,
    gt: DMatrix<f64>,
    /// `Ã = A D` (CSC, every row; equality rows additionally scaled by `row_eq`).
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    a_val: Vec<f64>,
    /// `1 / ‖Ã_eq,i‖`: the equality rows are normalised before the SVD (the dynamics rows
    /// of ω_t and x_vgt differ by 1e4 in scale, which would otherwise make `S` amplify
    /// rounding in `S b_eq` far beyond the answer's accuracy).
    row_eq: Vec<f64>,
    /// `Ã ṽ_p` (every row), the scaled equality right-hand side.
    av: Vec<f64>,
    beq: Vec<f64>,
    /// The equality right-hand side (unscaled) that `vp` and `av` were computed for: the
    /// QPs of one SQP step share it (it changes with `x̂`), so they share `ṽ_p`.
    vp_of: Option<Vec<f64>>,
    /// Scratch of [`ReducedQp::fill_slacks`]: `Ã w̃` on the relaxed rows (every row).
    slack_rows: Vec<f64>,
    /// The inequality rows that vary on the feasible affine set, in order.
    kept: Vec<usize>,
    /// The rows constant on it (e.g. pure-state outputs at stage 0, fixed by `x̂`):
    /// checked against `Ã_in,i ṽ_p`, not passed on.
    fixed: Vec<usize>,
    /// Scratch: `P̃ Z` (nv × nz), the reduced Hessian, vectors.
    pz: DMatrix<f64>,
    hr: DMatrix<f64>,
    fr: Vec<f64>,
    vp: Vec<f64>,
    pvp: Vec<f64>,
    rhs: Vec<f64>,
    sol: Vec<f64>,
    qp: DenseQp,
    /// The active rows of the last solution (indices into the kept rows): the guess.
    guess: Vec<usize>,
    /// Workspace of the guess check.
    ws: GuessWork,
    /// Stage structure (see [`ReducedQp::set_stages`]): `(∂ζ_s/∂θ)ᵀ` on the active
    /// components (nz × |act| per stage) and `Zᵀ P̃_const Z + μ I`.
    stage_b: Vec<DMatrix<f64>>,
    h_base: DMatrix<f64>,
    /// Scratch: `(F_s B_s)ᵀ` (nz × rank).
    fb: DMatrix<f64>,
    /// Whether `hr` is the reduced Hessian of the last call's P (a fixed P keeps it), and
    /// whether `qp` holds the factor of that `hr`.
    hr_current: bool,
    /// The generation of `hr`: counts its refreshes, so that the guess's factor of its
    /// reduced Hessian `Q2ᵀ hr Q2` is reused while both `hr` and the working set stand.
    hr_gen: u64,
    qp_factored: bool,
    /// The last [`ReducedQp::solve`] was answered by the guess (a hard problem): `ws` holds
    /// the factors of its working set for the current `hr` and right-hand side, so
    /// [`ReducedQp::resolve_linear`] may reuse them.
    guess_current: bool,
    /// The soft problem (see [The soft problem](self#the-soft-problem)): the relaxed rows,
    /// the multiplier bound of each kept row (`+∞`: hard), the kept rows held at their
    /// penalty in the last solution (the guess) as a list and as flags, `f` with their
    /// penalties, and whether each inequality row is relaxed.
    soft: Option<SoftSlacks>,
    cap: Vec<f64>,
    guess_held: Vec<usize>,
    held: Vec<bool>,
    fr_eff: Vec<f64>,
    relaxed: Vec<bool>,
    /// `−ã_is` of each slack in its row (scaled), for `s = (a_iᵀv − b_i)⁺`.
    slack_coef: Vec<f64>,
    /// The position of each inequality row among the kept rows (`usize::MAX`: a constant
    /// row).
    kept_pos: Vec<usize>,
    /// Scratch of [`ReducedQp::guess_round`]: the round's rows (at most the kept rows) and the
    /// guess it replaces (at most `nz`).
    round_rows: Vec<usize>,
    saved_guess: Vec<usize>,
    /// The last [`ReducedQp::try_guess`] reached its KKT test (`ws` holds its point and
    /// multipliers).
    guess_checked: bool,
    /// The record of the rounds that change more than [`MAX_ROUND_CHANGES`] rows (see
    /// [`ReducedQp::guess_round`]).
    large_rounds: RoundRecord,
}

impl ReducedQp {
    /// Build from the pattern of `P` (upper CSC; its values are not read), the constraint
    /// matrix `A` (CSC, unscaled; rows `0..n_eq` are equalities), the column scaling `D` and,
    /// for the soft problem, its relaxed rows (see [The soft problem](self#the-soft-problem)).
    /// `None` when the reduced problem would be too large for the dense method, has no
    /// degrees of freedom, or `soft` does not describe slacks of `A`.
    pub(crate) fn new(
        p: &CscMatrix<f64>,
        a: &CscMatrix<f64>,
        n_eq: usize,
        col_scale: &[f64],
        soft: Option<SoftSlacks>,
    ) -> Option<Self> {
        let (nv, n_in) = (a.n, a.m.checked_sub(n_eq)?);
        if let Some(sf) = soft {
            if sf.first_col.checked_add(sf.count)? > nv
                || sf.first_row < n_eq
                || sf.first_row.checked_add(sf.count)? > a.m
                || !(sf.penalty > 0.0 && sf.penalty.is_finite())
            {
                return None;
            }
        }
        let is_slack =
            |c: usize| soft.is_some_and(|sf| c >= sf.first_col && c < sf.first_col + sf.count);
        // the variables the reduced QP keeps (all but the slacks) and their positions
        let hard: Vec<usize> = (0..nv).filter(|&c| !is_slack(c)).collect();
        let nh = hard.len();
        let mut col_pos = vec![usize::MAX; nv];
        for (k, &c) in hard.iter().enumerate() {
            col_pos[c] = k;
        }
        // the null space has at least nh − n_eq dimensions: decide "too large" before the
        // dense nh × nh matrices below are allocated (a long horizon would exhaust memory)
        if nh.saturating_sub(n_eq) > MAX_REDUCED_DIM {
            return None;
        }
        let (p_colptr, p_rowval) = (&p.colptr, &p.rowval);
        let (a_colptr, a_rowval, a_nz) = (&a.colptr, &a.rowval, &a.nzval);
        let mut aeq = DMatrix::<f64>::zeros(nh.max(n_eq), nh);
        let mut ain = DMatrix::<f64>::zeros(n_in, nv);
        let mut a_val = vec![0.0; a_nz.len()];
        // per relaxed row, −(its slack's scaled coefficient), which must be > 0
        let mut slack_coef = vec![0.0; soft.map_or(0, |sf| sf.count)];
        for c in 0..nv {
            for k in a_colptr[c]..a_colptr[c + 1] {
                let r = a_rowval[k];
                let val = a_nz[k] * col_scale[c];
                a_val[k] = val;
                if r < n_eq {
                    if col_pos[c] == usize::MAX {
                        if val != 0.0 {
                            return None; // a slack in an equality row
                        }
                    } else {
                        aeq[(r, col_pos[c])] = val;
                    }
                } else {
                    ain[(r - n_eq, c)] = val;
                }
                if let Some(sf) = soft {
                    if is_slack(c) && r == sf.first_row + (c - sf.first_col) {
                        slack_coef[c - sf.first_col] = -val;
                    }
                }
            }
        }
        if slack_coef.iter().any(|&c| !(c > 0.0 && c.is_finite())) {
            return None;
        }
        let row_eq: Vec<f64> = (0..n_eq)
            .map(|i| {
                let nrm = aeq.row(i).norm();
                if nrm > 0.0 && nrm.is_finite() {
                    1.0 / nrm
                } else {
                    1.0
                }
            })
            .collect();
        for (i, &rs) in row_eq.iter().enumerate() {
            aeq.row_mut(i).scale_mut(rs);
        }
        // SVD of the square, zero-padded Ã_eq: the full V gives the null space
        let rows = aeq.nrows();
        let svd = aeq.svd(true, true);
        let (u, vt) = (svd.u?, svd.v_t?);
        let sv = &svd.singular_values;
        let smax = sv.iter().cloned().fold(0.0f64, f64::max);
        let tol = NULL_SPACE_RANK_TOL * (rows as f64) * smax.max(1.0);
        let range: Vec<usize> = (0..sv.len()).filter(|&i| sv[i] > tol).collect();
        let null: Vec<usize> = (0..vt.nrows())
            .filter(|&i| i >= sv.len() || sv[i] <= tol)
            .collect();
        let nz = null.len();
        if nz == 0 || nz > MAX_REDUCED_DIM || !sv.iter().all(|s| s.is_finite()) {
            return None;
        }
        // Z and S over every variable, zero on the slacks
        let z = DMatrix::from_fn(nv, nz, |r, c| match col_pos[r] {
            usize::MAX => 0.0,
            k => vt[(null[c], k)],
        });
        // S = Σ_i v_i σ_i⁻¹ u_iᵀ over the range, u_i restricted to the real rows
        let mut s_op = DMatrix::<f64>::zeros(nv, n_eq);
        for &i in &range {
            let inv = 1.0 / sv[i];
            for e in 0..n_eq {
                let ue = u[(e, i)] * inv;
                if ue != 0.0 {
                    for (k, &r) in hard.iter().enumerate() {
                        s_op[(r, e)] += vt[(i, k)] * ue;
                    }
                }
            }
        }
        let g_all = &ain * &z;
        // a row is constant on the affine set when its reduced row vanishes (relative to the
        // row itself): the dual active-set method would take such a row, violated at rounding
        // level, for a dependent constraint and report the QP infeasible
        let (kept, fixed): (Vec<usize>, Vec<usize>) =
            (0..n_in).partition(|&i| g_all.row(i).norm() > VANISHING_ROW_TOL * ain.row(i).norm());
        let g = g_all.select_rows(kept.iter());
        let n_kept = kept.len();
        let mut kept_pos = vec![usize::MAX; n_in];
        for (r, &i) in kept.iter().enumerate() {
            kept_pos[i] = r;
        }
        let mut relaxed = vec![false; n_in];
        let mut cap = vec![f64::INFINITY; kept.len()];
        if let Some(sf) = soft {
            for k in 0..sf.count {
                relaxed[sf.first_row + k - n_eq] = true;
            }
            for (r, &i) in kept.iter().enumerate() {
                if relaxed[i] {
                    let k = i + n_eq - sf.first_row;
                    // the slack's cost per unit of the row: ρ D_s / (−ã_is)
                    cap[r] = sf.penalty * col_scale[sf.first_col + k] / slack_coef[k];
                }
            }
        }
        let mut qp = DenseQp::new(nz, 0, kept.len());
        // G = Ã_in Z is built here once and never changes
        qp.set_fixed_rows();
        if soft.is_some() {
            qp.set_penalties(&cap).ok()?;
        }
        // the default tolerances are relative to |b_i| + ‖a_i‖‖x‖, a loose bound on the
        // row's terms here (‖θ‖ ~ 1e3): hold rows, and dependent ("degenerate") rows, to
        // rounding level so that the answer passes the caller's per-row certificate
        qp.set_tolerances(QpTolerances {
            feasibility: REDUCED_QP_FEAS_TOL,
            degenerate: REDUCED_QP_FEAS_TOL,
            ..QpTolerances::default()
        })
        .ok()?;
        Some(Self {
            nv,
            n_eq,
            p_colptr: p_colptr.to_vec(),
            p_rowval: p_rowval.to_vec(),
            pz: DMatrix::zeros(nv, nz),
            hr: DMatrix::zeros(nz, nz),
            fr: vec![0.0; nz],
            vp: vec![0.0; nv],
            pvp: vec![0.0; nv],
            rhs: vec![0.0; kept.len()],
            sol: vec![0.0; nv],
            qp,
            guess: Vec::with_capacity(nz),
            stage_b: Vec::new(),
            h_base: DMatrix::zeros(0, 0),
            fb: DMatrix::zeros(0, 0),
            ws: GuessWork::new(nz),
            hr_current: false,
            hr_gen: 0,
            qp_factored: false,
            guess_current: false,
            z,
            s_op,
            gt: g.transpose(),
            g,
            a_colptr: a_colptr.to_vec(),
            a_rowval: a_rowval.to_vec(),
            a_val,
            row_eq,
            av: vec![0.0; n_eq + n_in],
            beq: vec![0.0; n_eq],
            vp_of: None,
            slack_rows: vec![0.0; if soft.is_some() { n_eq + n_in } else { 0 }],
            kept,
            fixed,
            soft,
            cap,
            guess_held: Vec::new(),
            held: vec![false; n_kept],
            fr_eff: vec![0.0; nz],
            relaxed,
            slack_coef,
            kept_pos,
            round_rows: Vec::with_capacity(n_kept),
            saved_guess: Vec::with_capacity(nz),
            guess_checked: false,
            large_rounds: RoundRecord::default(),
        })
    }

    /// The warm start: the previous solution's active rows taken as equalities. One dense
    /// KKT solve `[H G_Wᵀ; G_W 0] [θ; y] = [−f; r_W]` by the null-space method; when `θ`
    /// satisfies every row and `y ≥ 0` it is the optimum (the KKT conditions are sufficient
    /// for a convex QP) and the dual active-set run is skipped. In an SQP the active set
    /// rarely changes between iterations, and little between steps.
    fn try_guess(&mut self) -> bool {
        self.guess_checked = false;
        let nz = self.z.ncols();
        if self.guess.len() > nz {
            return false;
        }
        let w = &mut self.ws;
        // the QR of G_Wᵀ and Q2 depend on the working set only (G is fixed): reuse them
        let cached = w.valid && w.set == self.guess;
        if !(cached || w.factor(&self.gt, &self.guess, nz)) {
            return false;
        }
        w.particular_point(&self.guess, &self.rhs, nz);
        // the rows held at their penalty: ρ_i g_i in the linear term
        self.fr_eff.copy_from_slice(&self.fr);
        for &i in &self.guess_held {
            let gcol = &self.gt.as_slice()[i * nz..(i + 1) * nz];
            for (f, &gv) in self.fr_eff.iter_mut().zip(gcol) {
                *f += self.cap[i] * gv;
            }
        }
        let h = self.hr.as_slice();
        if !w.null_space_step(h, self.hr_gen, &self.fr_eff, nz) {
            return false;
        }
        w.multipliers(h, &self.fr_eff, nz);
        self.guess_checked = true;
        self.ws.is_kkt_point(self.guess_data(), nz)
    }

    /// What the guess's KKT test and its primal-dual round read: the reduced rows, their
    /// right-hand sides, the multipliers' bounds and (a soft problem) the held rows.
    fn guess_data(&self) -> GuessData<'_> {
        GuessData {
            g: &self.g,
            gt: &self.gt,
            rhs: &self.rhs,
            cap: &self.cap,
            held: self.soft.is_some().then_some(self.held.as_slice()),
        }
    }

    /// One primal-dual active-set round after a guess that failed its KKT test: the guess
    /// less its rows with a negative multiplier, plus the rows its point violates, tried as
    /// the guess. Between the steps of a closed loop the previous active
    /// set is usually right but for a row or two that the new `x̂` makes active or releases;
    /// the round then answers with one more factorisation of the small working set, where
    /// the dual method would rebuild its factors row by row. When the round fails too the
    /// original guess is restored for the dual method (its warm start drops the rows with a
    /// negative multiplier itself). A round that would change more than
    /// [`MAX_ROUND_CHANGES`] rows is tried only while such rounds answer often enough on
    /// this problem ([`RoundRecord`]).
    fn guess_round(&mut self) -> bool {
        // a soft problem's round only while no row is held at its penalty: its KKT test
        // (multipliers up to the penalty) is then the hard one's, so where the hard problem
        // is feasible both take the same path to the same plan
        if !self.guess_held.is_empty() || !self.guess_checked {
            return false;
        }
        let nz = self.z.ncols();
        let mut rows = std::mem::take(&mut self.round_rows);
        let changes = self.ws.pdas_set(self.guess_data(), nz, &mut rows);
        self.round_rows = rows;
        if changes == 0 || self.round_rows.len() > nz {
            return false;
        }
        let large = changes > MAX_ROUND_CHANGES;
        if large && !self.large_rounds.worth_trying() {
            return false;
        }
        self.saved_guess.clear();
        self.saved_guess.extend_from_slice(&self.guess);
        self.guess.clear();
        self.guess.extend_from_slice(&self.round_rows);
        let answered = self.try_guess();
        if large {
            self.large_rounds.record(answered);
        }
        if answered {
            return true;
        }
        self.guess.clear();
        self.guess.extend_from_slice(&self.saved_guess);
        false
    }

    /// `av = Ã ṽ_p` (every row, sparse).
    fn a_times_vp(&mut self) {
        self.av.iter_mut().for_each(|x| *x = 0.0);
        for c in 0..self.nv {
            let vc = self.vp[c];
            if vc != 0.0 {
                for k in self.a_colptr[c]..self.a_colptr[c + 1] {
                    self.av[self.a_rowval[k]] += self.a_val[k] * vc;
                }
            }
        }
    }

    /// Whether the last answer came from the guess of a hard problem, with the factors that
    /// [`ReducedQp::resolve_linear`] reuses.
    pub(crate) fn answered_by_guess(&self) -> bool {
        self.guess_current
    }

    /// Forget the warm-start guess (the next QP starts the dual method cold).
    pub(crate) fn clear_guess(&mut self) {
        self.guess.clear();
        self.set_held(&[]);
    }

    /// No kept row held at its penalty in the guess.
    fn set_held(&mut self, rows: &[usize]) {
        for &i in &self.guess_held {
            self.held[i] = false;
        }
        self.guess_held.clear();
        for &i in rows {
            if i < self.held.len() && !self.held[i] {
                self.held[i] = true;
                self.guess_held.push(i);
            }
        }
    }

    /// The guess's held rows from the dual method's answer (allocation-free).
    fn held_from_dual(&mut self) {
        for &i in &self.guess_held {
            self.held[i] = false;
        }
        self.guess_held.clear();
        for &i in self.qp.penalised() {
            if i < self.held.len() && !self.held[i] {
                self.held[i] = true;
                self.guess_held.push(i);
            }
        }
    }

    /// The null-space basis `Z` (nv × nz, scaled variables).
    pub(crate) fn basis(&self) -> &DMatrix<f64> {
        &self.z
    }

    /// Declare the stage structure of `P̃ = P̃_const + μ I + Σ_s M̃_sᵀ H_s M̃_s`: per stage
    /// `B_sᵀ = (M̃_s Z)ᵀ` (nz × |act|, so that each row of `B_s` is contiguous) and the
    /// constant part from `P̃_const`'s values: `h_base = Zᵀ P̃_const Z + μ I`. Then a
    /// Hessian given by its stage factors `H_s = F_sᵀF_s` is reduced as
    /// `h_base + Σ_s (F_s B_s)ᵀ(F_s B_s)`: rank(F_s)·nz² per stage instead of a sparse-dense
    /// and a dense-dense product over all nv variables.
    pub(crate) fn set_stages(&mut self, stage_b: Vec<DMatrix<f64>>, p_const: &[f64], mu: f64) {
        let nz = self.z.ncols();
        let na = stage_b.first().map_or(0, |b| b.ncols());
        self.fb = DMatrix::zeros(nz, na);
        self.stage_b = stage_b;
        // Zᵀ P̃_const Z + μ I (Z orthonormal, μ on the scaled diagonal); hr is scratch here
        self.reduce_sparse(p_const);
        self.h_base = self.hr.clone();
        for i in 0..nz {
            self.h_base[(i, i)] += mu;
        }
        self.hr_current = false;
        self.qp_factored = false;
        self.guess_current = false;
    }

    /// `hr = Zᵀ P Z` (exactly symmetric) for `P` on the SQP workspace's upper CSC pattern.
    fn reduce_sparse(&mut self, p_vals: &[f64]) {
        self.hr_gen += 1;
        self.pz.fill(0.0);
        for j in 0..self.z.ncols() {
            let mut out = self.pz.column_mut(j);
            sym_upper_mul_acc(
                &self.p_colptr,
                &self.p_rowval,
                p_vals,
                self.z.column(j).as_slice(),
                out.as_mut_slice(),
            );
        }
        self.hr.gemm_tr(1.0, &self.z, &self.pz, 0.0);
        let nz = self.z.ncols();
        for c in 0..nz {
            for r in 0..c {
                let s = 0.5 * (self.hr[(r, c)] + self.hr[(c, r)]);
                self.hr[(r, c)] = s;
                self.hr[(c, r)] = s;
            }
        }
    }

    /// `hr = h_base + Σ_s (F_s B_s)ᵀ(F_s B_s)` from row-major factors (`rank[s]` rows of
    /// |act| entries each, stride |act|² per stage).
    fn reduce_lowrank(&mut self, fac: &[f64], rank: &[usize]) {
        self.hr_gen += 1;
        let nz = self.z.ncols();
        self.hr.copy_from(&self.h_base);
        for (s, b) in self.stage_b.iter().enumerate() {
            let na = b.ncols();
            let f = &fac[s * na * na..(s + 1) * na * na];
            let r = rank[s];
            // fb[:, k] = (F_s row k) B_s, as a column of length nz
            for k in 0..r {
                let fk = &f[k * na..(k + 1) * na];
                let mut col = self.fb.column_mut(k);
                let col = col.as_mut_slice();
                col.iter_mut().for_each(|x| *x = 0.0);
                for (i, &fi) in fk.iter().enumerate() {
                    if fi != 0.0 {
                        for (c, &bv) in col.iter_mut().zip(b.column(i).as_slice().iter()) {
                            *c += fi * bv;
                        }
                    }
                }
            }
            // upper triangle of hr += Σ_k c_k c_kᵀ
            for k in 0..r {
                let ck = self.fb.column(k);
                let ck = ck.as_slice();
                for j in 0..nz {
                    let cj = ck[j];
                    if cj != 0.0 {
                        let mut hc = self.hr.column_mut(j);
                        let hc = hc.as_mut_slice();
                        for (h, &ci) in hc[..=j].iter_mut().zip(&ck[..=j]) {
                            *h += cj * ci;
                        }
                    }
                }
            }
        }
        for c in 0..nz {
            for r in 0..c {
                self.hr[(c, r)] = self.hr[(r, c)];
            }
        }
    }

    /// `ṽ_p = S (R b_eq)`, then one step of iterative refinement on the equality residual,
    /// and `av = Ã ṽ_p` of the final `ṽ_p`.
    fn particular_solution(&mut self, b_eq: &[f64]) {
        for (d, (&be, &rs)) in self.beq.iter_mut().zip(b_eq.iter().zip(&self.row_eq)) {
            *d = be * rs;
        }
        self.vp.iter_mut().for_each(|x| *x = 0.0);
        for pass in 0..2 {
            if pass > 0 {
                for (e, d) in self.beq.iter_mut().enumerate() {
                    *d = (b_eq[e] - self.av[e]) * self.row_eq[e];
                }
            }
            for (e, &be) in self.beq.iter().enumerate() {
                if be != 0.0 {
                    for (x, c) in self
                        .vp
                        .iter_mut()
                        .zip(self.s_op.column(e).as_slice().iter())
                    {
                        *x += c * be;
                    }
                }
            }
            self.a_times_vp();
        }
        match self.vp_of.as_mut() {
            Some(v) => v.copy_from_slice(b_eq),
            None => self.vp_of = Some(b_eq.to_vec()),
        }
    }

    /// Solve for the scaled data (`P̃` upper CSC values on the workspace's pattern, `q̃`) and the
    /// unscaled right-hand side `b` (equalities first). `p_changed = false` reuses the
    /// previous call's reduced Hessian (and its factor, once the dual method has made one); `lowrank` (stage factors, see
    /// [`ReducedQp::set_stages`]) gives P̃ by its stage structure. On success the scaled solution `w̃` is
    /// returned with the number of active-set iterations.
    pub(crate) fn solve(
        &mut self,
        p_scaled: &[f64],
        q_scaled: &[f64],
        b: &[f64],
        p_changed: bool,
        lowrank: Option<(&[f64], &[usize])>,
    ) -> Option<(&[f64], usize)> {
        self.guess_current = false;
        let n_eq = self.n_eq;
        let nz = self.z.ncols();
        let (b_eq, b_in) = b.split_at(n_eq);
        // the QPs of one SQP step share b_eq, and so ṽ_p
        if self.vp_of.as_deref() != Some(b_eq) {
            self.particular_solution(b_eq);
        }
        let refresh = p_changed || !self.hr_current;
        if refresh {
            // the dual method's factor (if any) is of an older H from here on
            self.qp_factored = false;
            self.hr_current = true;
        }
        if let (true, Some((fac, rank)), false) = (refresh, lowrank, self.stage_b.is_empty()) {
            self.reduce_lowrank(fac, rank);
        } else if refresh {
            self.reduce_sparse(p_scaled);
        }
        self.reduced_linear_term(p_scaled, q_scaled);
        // constant rows: b_in,i − Ã_in,i ṽ_p ≥ 0 to rounding, else let clarabel decide (a
        // relaxed row is paid for by its slack instead)
        for &i in &self.fixed {
            if self.relaxed[i] {
                continue;
            }
            let c = self.av[n_eq + i];
            if b_in[i] - c < -CONSTANT_ROW_TOL * (1.0 + b_in[i].abs() + c.abs()) {
                return None;
            }
        }
        // rhs = b_in − Ã_in ṽ_p on the kept rows
        for (r, &i) in self.kept.iter().enumerate() {
            self.rhs[r] = b_in[i] - self.av[n_eq + i];
        }
        // the guess, then one primal-dual active-set round from it
        let (guessed, tries) = if self.try_guess() {
            (true, 1)
        } else {
            (self.guess_round(), 2)
        };
        let (theta_src, iters) = if guessed {
            self.guess_current = self.soft.is_none();
            (Theta::Guess, tries)
        } else {
            let empty = DMatrix::<f64>::zeros(0, nz);
            // the dual method from the guess (its rows that keep a non-negative multiplier)
            self.qp.set_penalised_guess(&self.guess_held);
            let status = if !self.qp_factored {
                self.qp.solve_warm(
                    &self.hr,
                    &self.fr,
                    &empty,
                    &[],
                    &self.g,
                    &self.rhs,
                    &self.guess,
                    MAX_ACTIVE_SET_ITER,
                )
            } else {
                self.qp.resolve_warm(
                    &self.fr,
                    &empty,
                    &[],
                    &self.g,
                    &self.rhs,
                    &self.guess,
                    MAX_ACTIVE_SET_ITER,
                )
            };
            self.qp_factored = matches!(
                status,
                Ok(QpStatus::Solved | QpStatus::Infeasible | QpStatus::MaxIterations)
            );
            if !matches!(status, Ok(QpStatus::Solved)) {
                self.clear_guess();
                return None;
            }
            self.guess.clear();
            self.guess.extend_from_slice(self.qp.active());
            self.held_from_dual();
            (Theta::DualActiveSet, self.qp.iterations())
        };
        self.lift(theta_src);
        self.fill_slacks(b);
        Some((&self.sol, iters))
    }

    /// The last QP again with a new linear term `q̃` only: the same `P̃` (and so the same reduced
    /// Hessian), the same right-hand side `b` and the last answer's working set, whose
    /// factors are reused (two triangular solves, the multipliers, the KKT test). For the
    /// confirming QP of an SQP whose model is already accurate, where the working set does
    /// not change and only the gradient has moved. None unless the last [`ReducedQp::solve`]
    /// was answered by its guess (a hard problem) and the working set is still optimal;
    /// the caller then solves the QP in full.
    pub(crate) fn resolve_linear(
        &mut self,
        p_scaled: &[f64],
        q_scaled: &[f64],
    ) -> Option<(&[f64], usize)> {
        if !self.guess_current {
            return None;
        }
        self.guess_current = false;
        let nz = self.z.ncols();
        // ṽ_p of the last call (the same b)
        self.reduced_linear_term(p_scaled, q_scaled);
        let h = self.hr.as_slice();
        let w = &mut self.ws;
        w.resolve_null_space(h, &self.fr, nz);
        w.multipliers(h, &self.fr, nz);
        if !self.ws.is_kkt_point(self.guess_data(), nz) {
            return None;
        }
        self.guess_current = true;
        self.lift(Theta::Guess);
        Some((&self.sol, 1))
    }

    /// The reduced linear term `f = Zᵀ (P̃ ṽ_p + q̃)` into `fr`, for the `ṽ_p` in `vp`.
    fn reduced_linear_term(&mut self, p_scaled: &[f64], q_scaled: &[f64]) {
        self.pvp.copy_from_slice(q_scaled);
        sym_upper_mul_acc(
            &self.p_colptr,
            &self.p_rowval,
            p_scaled,
            &self.vp,
            &mut self.pvp,
        );
        for j in 0..self.z.ncols() {
            self.fr[j] = dot(self.z.column(j).as_slice(), &self.pvp);
        }
    }

    /// The answer in the scaled variables, `w̃ = ṽ_p + Z θ`, into `sol`, with `θ` of the guess
    /// or of the dual method.
    fn lift(&mut self, theta_src: Theta) {
        self.sol.copy_from_slice(&self.vp);
        let theta = match theta_src {
            Theta::Guess => &self.ws.theta,
            Theta::DualActiveSet => self.qp.x(),
        };
        for (j, &t) in theta.iter().enumerate() {
            for (s, zc) in self.sol.iter_mut().zip(self.z.column(j).as_slice().iter()) {
                *s += zc * t;
            }
        }
    }

    /// The soft problem's slacks of `sol` (zero there so far): `s̃_k = (ã_iᵀw̃ − b_i)⁺ / (−ã_is)`
    /// for the relaxed row `i` of slack `k` when the row is held at its penalty. The other rows
    /// hold in exact arithmetic: their excess up to [`UNPAID_EXCESS`] of the row's terms is
    /// rounding (as the hard problem's certificate reads it), not a violation to pay ρ for;
    /// beyond it (a constant row violated by the data, or the polish of an ill-conditioned QP
    /// moved the point) it is paid, so that the answer stays a feasible point of the soft
    /// problem.
    fn fill_slacks(&mut self, b: &[f64]) {
        let Some(sf) = self.soft else {
            return;
        };
        let (rows, mag) = (&mut self.slack_rows[..], &mut self.pvp[..]);
        let range = sf.first_row..sf.first_row + sf.count;
        for r in range.clone() {
            rows[r] = 0.0;
        }
        // pvp is scratch here (nv ≥ count entries): each relaxed row's terms Σ |ã_ij w̃_j|
        mag[..sf.count].iter_mut().for_each(|x| *x = 0.0);
        for c in 0..self.nv {
            let vc = self.sol[c];
            if vc != 0.0 {
                for k in self.a_colptr[c]..self.a_colptr[c + 1] {
                    let r = self.a_rowval[k];
                    if range.contains(&r) {
                        rows[r] += self.a_val[k] * vc;
                        mag[r - sf.first_row] += (self.a_val[k] * vc).abs();
                    }
                }
            }
        }
        for k in 0..sf.count {
            let r = sf.first_row + k;
            let pos = self.kept_pos[r - self.n_eq];
            let excess = rows[r] - b[r];
            let paid = if pos == usize::MAX {
                // a constant row: the hard problem's own test of it
                excess > CONSTANT_ROW_TOL * (1.0 + b[r].abs() + rows[r].abs())
            } else {
                self.held[pos] || excess > UNPAID_EXCESS * (b[r].abs() + mag[k])
            };
            self.sol[sf.first_col + k] = if paid {
                excess.max(0.0) / self.slack_coef[k]
            } else {
                0.0
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::RoundRecord;

    #[test]
    fn large_rounds_are_skipped_only_while_they_rarely_answer() {
        let mut r = RoundRecord::default();
        // undecided: tried
        for _ in 0..RoundRecord::MIN_TRIED {
            assert!(r.worth_trying());
            r.record(false);
        }
        // none answered: skipped, but for one probe in PROBE
        let tried: usize = (0..2 * RoundRecord::PROBE)
            .map(|_| usize::from(r.worth_trying()))
            .sum();
        assert_eq!(tried, 2);
        // rounds that answer (one in four) are tried again once the share is reached
        let mut r = RoundRecord::default();
        for k in 0..4 * RoundRecord::WINDOW {
            assert!(r.worth_trying(), "attempt {k}");
            r.record(k % 4 == 0);
        }
        // the window halves the counts: a problem whose rounds stop answering is noticed
        for _ in 0..4 * RoundRecord::WINDOW {
            if r.worth_trying() {
                r.record(false);
            }
        }
        let tried: usize = (0..2 * RoundRecord::PROBE)
            .map(|_| usize::from(r.worth_trying()))
            .sum();
        assert_eq!(tried, 2);
    }
}
