//! The horizon QP solved stage by stage: a Riccati recursion for the equality-constrained QP
//! of each active-set iteration, so that one QP costs `O(N)` instead of the dense
//! null-space method's `O(N^2)`–`O(N^3)`.
//!
//! # The stage form
//!
//! The horizon QP of [`crate::mpc`] (scaled variables `ṽ = D⁻¹ v`) couples consecutive
//! stages through the dynamics and every stage with the artificial steady state
//! `z_a = (x_N, u_{N−1})` (the shifted stage costs, the terminal rows). The variables are
//! split into
//!
//! * stage variables: `u_j` (`j ≤ N−2`) and `x_j` (`1 ≤ j ≤ N−1`);
//! * border variables: everything else — `x_N`, `u_{N−1}`, the offset slacks. Those that
//!   share a Hessian entry or a row with a stage variable (`a`, `n_a` of them) are carried
//!   through the recursion as a constant part of the state (an augmented stage); the rest
//!   (`f`) only enter the final dense solve.
//!
//! With `ξ_j = (x_j, a)` the recursion stages `s = j + 1 = 1 … N` read
//!
//! ```text
//!   min Σ_s ½ [ξ_s; u_s]ᵀ H_s [ξ_s; u_s] + g_sᵀ[ξ_s; u_s]  +  ½ yᵀH_0 y + g_0ᵀy,   y = (a, f)
//!   ξ_{s+1} = Â_s ξ_s + B̂_s u_s + ĉ_s     (Â_s = blkdiag(A, I), the a-part constant)
//!   C_s ξ_s + D_s u_s = d_s                 (the stage's equality and working rows)
//! ```
//!
//! with `ξ_1 = a` (x_0 is data) and stage `N` without an input (`u_{N−1}` is part of `a`):
//! the dynamics row of `x_N` and the last stage's outputs are pure-state rows of stage `N`.
//! Stage `0` is the border: its "input" is `y` and it passes `a` on to stage 1.
//!
//! # The recursion with stage constraints
//!
//! Backwards from stage `N`, the optimal cost of stages `s … N` given `ξ_s` is a quadratic
//! `V_s(ξ) = ½ξᵀP_sξ + p_sᵀξ`, valid on the pending rows `C^p_s ξ = d^p_s` (constraints on
//! `ξ_s` that later stages could not meet with their own inputs). At stage `s` the rows
//! `[C_s, D_s; C^p_{s+1}Â_s, C^p_{s+1}B̂_s]` are stacked and an orthogonal `T` (Householder
//! with column pivoting on the input part) splits them into rows `D_1 u = d_1 − C_1 ξ` with
//! `D_1` of full row rank, which fix part of `u`, and rows `C_2 ξ = d_2` without an input
//! part, which become the pending rows of stage `s`. The rest of `u` minimises the stage
//! quadratic on `ker D_1` (a small Cholesky); `u = K_s ξ + k_s`. Stage 0 has no state: its
//! pending rows must be consistent (`d_2 = 0`), else the working set is infeasible.
//! Forwards, `u`, `ξ` and the multipliers of every row follow: `D_1ᵀη_1 = −∇_u` of the stage
//! quadratic, the multipliers of the pending rows come from the stage before, and `Tᵀ`
//! returns them to the stacked rows. The cost per stage is `O((n + n_a + m)^3)`, independent
//! of `N`.
//!
//! # The active-set method
//!
//! The same as the dense path's (`crate::qp::reduced`): the previous QP's active rows are the
//! guess (rows with a negative multiplier dropped until the point is dual feasible), then
//! Goldfarb–Idnani dual iterations add the most violated row, each step direction
//! `H dx + N_Wᵀdy = −a_p, N_W dx = 0` one solve of the recursion for the working set `W`
//! (one factorisation per change of `W`). The answer is the exact optimum of its working set,
//! re-solved once more at the end; the caller certifies it row by row as before.

// dense index loops over small matrices read better than iterator chains here
#![allow(clippy::needless_range_loop)]

mod active_set;
mod riccati;
#[cfg(test)]
mod tests;

use clarabel::algebra::CscMatrix;
use nalgebra::{DMatrix, DVector};

/// Where the horizon QP's stage variables and dynamics rows sit (filled by [`crate::mpc`]
/// from its layout): `u[j]` is the first index of `u_j` (`j < N`), `x[j]` of `x_j`
/// (`1 ≤ j ≤ N`, `x[0]` unused), `dyn_rows[j]` the first of the `n` rows
/// `x_{j+1} − A x_j − B u_j = ·` (`j < N`).
#[derive(Clone, Debug)]
pub(crate) struct HorizonShape {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) horizon: usize,
    pub(crate) u: Vec<usize>,
    pub(crate) x: Vec<usize>,
    pub(crate) dyn_rows: Vec<usize>,
}

/// Largest augmented part `n_a` carried through the recursion (beyond it, e.g. the soft
/// problem's per-stage slacks touching every stage, the stage form does not pay).
const MAX_AUGMENTED: usize = 64;
/// Block (primal-dual active-set) rounds tried before the dual iterations, and the fewest
/// violated rows for which a block round pays.
const BLOCK_ROUNDS: usize = 8;
const BLOCK_MIN_ROWS: usize = 3;
/// Memory the stage form may take (its factors grow linearly in N).
const MAX_STAGE_FORM_BYTES: usize = 1 << 28;
/// Dual iterations allowed per QP before handing it back to clarabel: `MAX_ITER`, or two per
/// inequality row where that is more ([`StructuredQp::max_iter`]). A long horizon's working
/// set moves by hundreds of rows: on the genset at N = 60 (933 inequality rows) a warm start
/// after a reference change took 565 iterations and a cold one 1224, where a fixed 500 sent
/// a sixth of the steps to clarabel at 0.5–0.8 s each.
const MAX_ITER: usize = 500;
/// Rank decisions of the stage splits, relative to the largest stacked row.
const RANK_TOL: f64 = 1e-11;
/// A working row is violated when `a_iᵀv − b_i > FEAS_TOL · (|b_i| + Σ|a_ij| (|v_j| + 1))`.
const FEAS_TOL: f64 = 1e-12;
/// A working multiplier is negative when `y_i < −DUAL_TOL (1 + max |y|)`.
const DUAL_TOL: f64 = 1e-10;

#[derive(Clone, Copy, Debug)]
enum Var {
    /// Local index in stage `s`'s `z_s = (ξ_s, u_s)`.
    Stage { s: usize, loc: usize },
    /// Index in the border vector `y = (a, f)`.
    Border { k: usize },
}

/// A constraint row of one stage: its global index and dense coefficients over `z_s`.
struct StageRow {
    row: usize,
    coef: Vec<f64>,
}

/// The constant data of stage `s`.
struct Stage {
    nxi: usize,
    nu: usize,
    /// `Â_s`, `B̂_s` (to `ξ_{s+1}`; empty for stage N) and `E⁻¹` of the dynamics rows.
    a_hat: DMatrix<f64>,
    b_hat: DMatrix<f64>,
    einv: DMatrix<f64>,
    dyn_row: Option<usize>,
    rows: Vec<StageRow>,
    /// Global variable of each local `z_s` index (`usize::MAX`: the carried `a`).
    var_of: Vec<usize>,
}

/// The factorisation of stage `s` for one working set (see the module docs).
struct Factor {
    /// Global rows of this stage in the working set (equalities included), in order.
    sel: Vec<usize>,
    /// Stacked row count: `sel.len()` + pending rows of stage `s + 1`.
    k: usize,
    t: DMatrix<f64>,
    r: usize,
    /// `T`-rows `r..k` kept as pending rows of stage `s` (others are zero rows).
    kept: Vec<usize>,
    dropped: Vec<usize>,
    dpinv: DMatrix<f64>,
    /// Cholesky factor of `ZᵀQ_uuZ` on `ker D_1` (None: `u` fixed by its rows) and `Z`.
    chol: Option<nalgebra::linalg::Cholesky<f64, nalgebra::Dyn>>,
    zu: DMatrix<f64>,
    ku: DMatrix<f64>,
    quu: DMatrix<f64>,
    quxi: DMatrix<f64>,
    p: DMatrix<f64>,
    cp: DMatrix<f64>,
    /// Scale of the stacked rows (for the consistency test of dropped rows).
    scale: f64,
    /// `1 / ‖row‖` of each stacked row (the rows are factored at unit norm).
    sigma: Vec<f64>,
}

impl Factor {
    fn empty() -> Self {
        let z = || DMatrix::zeros(0, 0);
        Self {
            sel: Vec::new(),
            k: 0,
            t: z(),
            r: 0,
            kept: Vec::new(),
            dropped: Vec::new(),
            dpinv: z(),
            chol: None,
            zu: z(),
            ku: z(),
            quu: z(),
            quxi: z(),
            p: z(),
            cp: z(),
            scale: 0.0,
            sigma: Vec::new(),
        }
    }
}

/// The vector data of one solve: stage gradients, dynamics offsets, row right-hand sides.
struct VecData {
    g: Vec<DVector<f64>>,
    c: Vec<DVector<f64>>,
    d: Vec<f64>,
}

/// The horizon QP in stage form (see the module docs).
pub(crate) struct StructuredQp {
    nv: usize,
    n_eq: usize,
    n_rows: usize,
    vars: Vec<Var>,
    stages: Vec<Stage>,
    /// Per P nonzero: (stage, i, j) of its `H_s` entry.
    p_map: Vec<(usize, usize, usize)>,
    /// Row-wise copy of `Ã` (variable, value).
    a_rows: Vec<Vec<(usize, f64)>>,
    /// Rows without a variable.
    empty: Vec<bool>,
    h: Vec<DMatrix<f64>>,
    data: VecData,
    fac: Vec<Factor>,
    in_w: Vec<bool>,
    /// The stage of each row (0 for dynamics and empty rows, which never change).
    row_stage: Vec<usize>,
    /// Stages `0..=d` need a new factorisation (None: the factors are current).
    dirty: Option<usize>,
    guess: Vec<usize>,
    v: Vec<f64>,
    y: Vec<f64>,
    dv: Vec<f64>,
    dy: Vec<f64>,
    av: Vec<f64>,
    sol: Vec<f64>,
}

impl StructuredQp {
    /// Build from the pattern of `P` (upper CSC; values not read), the constraint matrix `A`
    /// (CSC, unscaled, equalities first) and the column scaling `D`. `None` when the problem
    /// does not have the stage structure `shape` describes (or its augmented part is too
    /// large for the recursion to pay).
    pub(crate) fn new(
        p: &CscMatrix<f64>,
        a: &CscMatrix<f64>,
        n_eq: usize,
        col_scale: &[f64],
        shape: &HorizonShape,
    ) -> Option<Self> {
        let (nv, n_rows) = (a.n, a.m);
        let (n, m, nn) = (shape.n, shape.m, shape.horizon);
        if nn == 0
            || shape.u.len() < nn
            || shape.x.len() < nn + 1
            || shape.dyn_rows.len() < nn
            || col_scale.len() != nv
            || p.n != nv
        {
            return None;
        }
        // a first bound on the stage form's memory (the carried part has n + m entries at
        // least), before anything of the horizon's size is allocated
        if (nn + 1).saturating_mul((2 * (n + m)).saturating_pow(2).saturating_mul(128))
            > MAX_STAGE_FORM_BYTES
        {
            return None;
        }
        // stage of each variable: u_j → s = j + 1 (j ≤ N−2), x_j → s = j + 1 (1 ≤ j ≤ N−1)
        let mut stage_of: Vec<Option<(usize, bool, usize)>> = vec![None; nv];
        for j in 0..nn.saturating_sub(1) {
            for k in 0..m {
                *stage_of.get_mut(shape.u[j] + k)? = Some((j + 1, false, k));
            }
        }
        for j in 1..nn {
            for k in 0..n {
                *stage_of.get_mut(shape.x[j] + k)? = Some((j + 1, true, k));
            }
        }
        // rows as lists
        let mut a_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n_rows];
        let mut a_val = vec![0.0; a.nzval.len()];
        for c in 0..nv {
            for k in a.colptr[c]..a.colptr[c + 1] {
                let val = a.nzval[k] * col_scale[c];
                a_val[k] = val;
                if val != 0.0 {
                    a_rows.get_mut(a.rowval[k])?.push((c, val));
                }
            }
        }
        // the dynamics block of each row (those used as dynamics: j ≤ N−2), O(N n) once
        let mut dyn_block = vec![None; n_rows];
        for j in 0..nn.saturating_sub(1) {
            for i in 0..n {
                *dyn_block.get_mut(shape.dyn_rows[j] + i)? = Some(j);
            }
        }
        let dyn_row_of = |r: usize| -> Option<usize> { dyn_block[r] };
        // the augmented border: border variables touching a stage variable
        let mut touches = vec![false; nv];
        for c in 0..nv {
            for k in p.colptr[c]..p.colptr[c + 1] {
                let r = p.rowval[k];
                match (stage_of[r].is_some(), stage_of[c].is_some()) {
                    (true, false) => touches[c] = true,
                    (false, true) => touches[r] = true,
                    _ => {}
                }
            }
        }
        for (r, row) in a_rows.iter().enumerate() {
            if dyn_row_of(r).is_some() {
                continue;
            }
            if row.iter().any(|&(v, _)| stage_of[v].is_some()) {
                for &(v, _) in row {
                    if stage_of[v].is_none() {
                        touches[v] = true;
                    }
                }
            }
        }
        let aug: Vec<usize> = (0..nv)
            .filter(|&v| stage_of[v].is_none() && touches[v])
            .collect();
        let free: Vec<usize> = (0..nv)
            .filter(|&v| stage_of[v].is_none() && !touches[v])
            .collect();
        let na = aug.len();
        if na > MAX_AUGMENTED {
            return None;
        }
        // the per-stage factors (about sixteen (n + n_a + m)² matrices per stage): a horizon
        // whose stage form would not fit is left to clarabel
        let per_stage = 16usize.checked_mul((n + na + m).checked_pow(2)?)?;
        if per_stage.checked_mul(nn + 1)?.checked_mul(8)? > MAX_STAGE_FORM_BYTES {
            return None;
        }
        let nx_of = |s: usize| if s >= 2 { n } else { 0 };
        let nxi_of = |s: usize| if s == 0 { 0 } else { nx_of(s) + na };
        let nu_of = |s: usize| {
            if s == 0 {
                na + free.len()
            } else if s < nn {
                m
            } else {
                0
            }
        };
        let mut vars = vec![Var::Border { k: 0 }; nv];
        for v in 0..nv {
            vars[v] = match stage_of[v] {
                Some((s, true, k)) => Var::Stage { s, loc: k },
                Some((s, false, k)) => Var::Stage {
                    s,
                    loc: nxi_of(s) + k,
                },
                None => Var::Border { k: 0 },
            };
        }
        for (k, &v) in aug.iter().chain(free.iter()).enumerate() {
            vars[v] = Var::Border { k };
        }
        // stages
        let mut stages: Vec<Stage> = (0..=nn)
            .map(|s| {
                let (nxi, nu) = (nxi_of(s), nu_of(s));
                let mut var_of = vec![usize::MAX; nxi + nu];
                if s == 0 {
                    for (k, &v) in aug.iter().chain(free.iter()).enumerate() {
                        var_of[k] = v;
                    }
                } else {
                    if nx_of(s) > 0 {
                        for k in 0..n {
                            var_of[k] = shape.x[s - 1] + k;
                        }
                    }
                    if nu > 0 {
                        for k in 0..m {
                            var_of[nxi + k] = shape.u[s - 1] + k;
                        }
                    }
                }
                Stage {
                    nxi,
                    nu,
                    a_hat: DMatrix::zeros(0, 0),
                    b_hat: DMatrix::zeros(0, 0),
                    einv: DMatrix::zeros(0, 0),
                    dyn_row: None,
                    rows: Vec::new(),
                    var_of,
                }
            })
            .collect();
        // stage 0 → 1: ξ_1 = a = y[0..na]
        stages[0].a_hat = DMatrix::zeros(nxi_of(1), 0);
        let mut b0 = DMatrix::zeros(nxi_of(1), nu_of(0));
        for k in 0..na {
            b0[(k, k)] = 1.0;
        }
        stages[0].b_hat = b0;
        // dynamics rows j ≤ N−2 (stage s = j + 1 → s + 1)
        for j in 0..nn.saturating_sub(1) {
            let s = j + 1;
            let (nxi, nxi1) = (nxi_of(s), nxi_of(s + 1));
            let mut e = DMatrix::<f64>::zeros(n, n);
            let mut fx = DMatrix::<f64>::zeros(n, nx_of(s));
            let mut fu = DMatrix::<f64>::zeros(n, m);
            for i in 0..n {
                let r = shape.dyn_rows[j] + i;
                for &(v, val) in a_rows.get(r)? {
                    let x1 = shape.x[j + 1];
                    if v >= x1 && v < x1 + n {
                        e[(i, v - x1)] = val;
                    } else {
                        match vars[v] {
                            Var::Stage { s: sv, loc } if sv == s && loc < nx_of(s) => {
                                fx[(i, loc)] = val
                            }
                            Var::Stage { s: sv, loc } if sv == s && loc >= nxi => {
                                fu[(i, loc - nxi)] = val
                            }
                            _ => return None,
                        }
                    }
                }
            }
            let einv = e.try_inverse()?;
            if !einv.iter().all(|x| x.is_finite()) {
                return None;
            }
            let mut ah = DMatrix::zeros(nxi1, nxi);
            let ax = -&einv * &fx;
            ah.view_mut((0, 0), (n, nx_of(s))).copy_from(&ax);
            for k in 0..na {
                ah[(n + k, nx_of(s) + k)] = 1.0;
            }
            let mut bh = DMatrix::zeros(nxi1, m);
            let bx = -&einv * &fu;
            bh.view_mut((0, 0), (n, m)).copy_from(&bx);
            let st = &mut stages[s];
            st.a_hat = ah;
            st.b_hat = bh;
            st.einv = einv;
            st.dyn_row = Some(shape.dyn_rows[j]);
        }
        // the other rows: to the stage of their stage variables (the border: stage 0)
        let mut empty = vec![false; n_rows];
        for (r, row) in a_rows.iter().enumerate() {
            if dyn_row_of(r).is_some() {
                continue;
            }
            if row.is_empty() {
                empty[r] = true;
                continue;
            }
            let mut s_row: Option<usize> = None;
            for &(v, _) in row {
                if let Var::Stage { s, .. } = vars[v] {
                    if s_row.is_some_and(|x| x != s) {
                        return None;
                    }
                    s_row = Some(s);
                }
            }
            let s = s_row.unwrap_or(0);
            let nz = stages[s].nxi + stages[s].nu;
            let mut coef = vec![0.0; nz];
            for &(v, val) in row {
                let loc = match (vars[v], s) {
                    (Var::Stage { loc, .. }, _) => loc,
                    (Var::Border { k }, 0) => k,
                    (Var::Border { k }, s) if k < na => nx_of(s) + k,
                    _ => return None,
                };
                coef[loc] += val;
            }
            stages[s].rows.push(StageRow { row: r, coef });
        }
        // P's entries → H_s
        let mut p_map = Vec::with_capacity(p.rowval.len());
        for c in 0..nv {
            for k in p.colptr[c]..p.colptr[c + 1] {
                let r = p.rowval[k];
                let entry = match (vars[r], vars[c]) {
                    (Var::Stage { s: s1, loc: l1 }, Var::Stage { s: s2, loc: l2 }) => {
                        if s1 != s2 {
                            return None;
                        }
                        (s1, l1, l2)
                    }
                    (Var::Stage { s, loc }, Var::Border { k })
                    | (Var::Border { k }, Var::Stage { s, loc }) => {
                        if k >= na {
                            return None;
                        }
                        (s, loc, nx_of(s) + k)
                    }
                    // the carried part's own curvature goes to the last stage, which carries
                    // it too: every cost-to-go then holds whole (positive semidefinite)
                    // stage costs plus principal blocks of the others, never a cross term
                    // without its diagonal (an indefinite V_s loses digits to cancellation)
                    (Var::Border { k: k1 }, Var::Border { k: k2 }) if k1 < na && k2 < na => {
                        (nn, nx_of(nn) + k1, nx_of(nn) + k2)
                    }
                    (Var::Border { k: k1 }, Var::Border { k: k2 }) => (0, k1, k2),
                };
                p_map.push(entry);
            }
        }
        let h = stages
            .iter()
            .map(|st| DMatrix::zeros(st.nxi + st.nu, st.nxi + st.nu))
            .collect();
        let data = VecData {
            g: stages
                .iter()
                .map(|st| DVector::zeros(st.nxi + st.nu))
                .collect(),
            c: (0..=nn)
                .map(|s| DVector::zeros(if s < nn { nxi_of(s + 1) } else { 0 }))
                .collect(),
            d: vec![0.0; n_rows],
        };
        let fac = (0..=nn).map(|_| Factor::empty()).collect();
        let mut row_stage = vec![0; n_rows];
        for (s, st) in stages.iter().enumerate() {
            for r in &st.rows {
                row_stage[r.row] = s;
            }
        }
        Some(Self {
            nv,
            n_eq,
            n_rows,
            vars,
            stages,
            p_map,
            a_rows,
            empty,
            h,
            data,
            fac,
            in_w: vec![false; n_rows],
            row_stage,
            dirty: Some(nn),
            guess: Vec::new(),
            v: vec![0.0; nv],
            y: vec![0.0; n_rows],
            dv: vec![0.0; nv],
            dy: vec![0.0; n_rows],
            av: vec![0.0; n_rows],
            sol: vec![0.0; nv],
        })
    }

    /// The iteration limit of one QP (see [`MAX_ITER`]).
    fn max_iter(&self) -> usize {
        MAX_ITER.max(2 * (self.n_rows - self.n_eq))
    }

    /// Forget the warm-start guess.
    pub(crate) fn clear_guess(&mut self) {
        self.guess.clear();
    }

    /// Solve for the scaled data (`P̃` upper CSC values on the pattern given at construction,
    /// `q̃`) and the unscaled right-hand side `b` (equalities first). On success the scaled
    /// solution `w̃` with the number of active-set iterations; `None` when the QP is
    /// infeasible, degenerate beyond the method or not solved within its iteration limit
    /// (the caller falls back to clarabel).
    pub(crate) fn solve(
        &mut self,
        p_scaled: &[f64],
        q_scaled: &[f64],
        b: &[f64],
    ) -> Option<(&[f64], usize)> {
        if p_scaled.len() != self.p_map.len() || q_scaled.len() != self.nv || b.len() != self.n_rows
        {
            return None;
        }
        self.load(p_scaled, q_scaled, b)?;
        // empty rows are data only
        for i in 0..self.n_rows {
            if self.empty[i] {
                let bad = if i < self.n_eq {
                    b[i].abs() > 1e-9 * (1.0 + b[i].abs())
                } else {
                    b[i] < -1e-9 * (1.0 + b[i].abs())
                };
                if bad {
                    return None;
                }
            }
        }
        let result = self.active_set(b);
        match result {
            Some(iters) => {
                self.guess.clear();
                for i in self.n_eq..self.n_rows {
                    if self.in_w[i] {
                        self.guess.push(i);
                    }
                }
                self.sol.copy_from_slice(&self.v);
                Some((&self.sol, iters))
            }
            None => {
                self.guess.clear();
                None
            }
        }
    }
}
