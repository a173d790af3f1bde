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
/// Dual iterations allowed per QP before handing it back.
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

    /// The dual active-set method on the stage form; the answer lands in `v`, `y`.
    fn active_set(&mut self, b: &[f64]) -> Option<usize> {
        self.in_w.iter_mut().for_each(|x| *x = false);
        for i in 0..self.n_eq {
            self.in_w[i] = !self.empty[i];
        }
        for &i in &self.guess {
            if i < self.n_rows && !self.empty[i] {
                self.in_w[i] = true;
            }
        }
        let mut iters = 1;
        // a dual-feasible start: the guess less its rows with negative multipliers
        if self.drop_negatives(&mut iters).is_none() {
            // the guess is not a usable working set: start from the equalities alone
            for i in self.n_eq..self.n_rows {
                self.set_working(i, false);
            }
            self.drop_negatives(&mut iters)?;
        }
        // block steps (primal-dual active set): every violated row added at once, then the
        // rows whose multiplier turns negative dropped. Where the active set moves by many
        // rows (a new reference) this costs a few factorisations where Goldfarb–Idnani
        // costs one per row; it may cycle, so it is tried a few times from a dual-feasible
        // point and the dual method below finishes from the last one
        let mut saved = self.in_w.clone();
        let mut per_stage = false;
        for _ in 0..BLOCK_ROUNDS {
            let violated = self.violated_rows(b, per_stage);
            if violated.is_empty() {
                return Some(iters);
            }
            if violated.len() < BLOCK_MIN_ROWS {
                break;
            }
            saved.copy_from_slice(&self.in_w);
            for i in violated {
                self.set_working(i, true);
            }
            iters += 1;
            if self.drop_negatives(&mut iters).is_none() {
                for i in self.n_eq..self.n_rows {
                    let was = saved[i];
                    self.set_working(i, was);
                }
                self.drop_negatives(&mut iters)?;
                if per_stage {
                    break;
                }
                // too many rows at once (dependent): one per stage from here on
                per_stage = true;
            }
        }
        // Goldfarb–Idnani: add the most violated row, dropping rows whose multiplier would
        // turn negative on the way
        loop {
            let Some(p) = self.most_violated(b) else {
                return Some(iters);
            };
            let mut slack = self.av[p] - b[p];
            let mut yp = 0.0;
            loop {
                iters += 1;
                if iters > MAX_ITER {
                    return None;
                }
                self.direction(p)?;
                let curv = -self.a_rows[p]
                    .iter()
                    .map(|&(v, a)| a * self.dv[v])
                    .sum::<f64>();
                let mut t1 = f64::INFINITY;
                let mut block = usize::MAX;
                for i in self.n_eq..self.n_rows {
                    if self.in_w[i] && self.dy[i] < 0.0 {
                        let t = self.y[i].max(0.0) / -self.dy[i];
                        if t < t1 {
                            t1 = t;
                            block = i;
                        }
                    }
                }
                let t2 = if curv > 0.0 {
                    slack / curv
                } else {
                    f64::INFINITY
                };
                if !t1.is_finite() && !t2.is_finite() {
                    return None;
                }
                let t = t1.min(t2);
                if t2.is_finite() {
                    for (x, d) in self.v.iter_mut().zip(&self.dv) {
                        *x += t * d;
                    }
                }
                for i in 0..self.n_rows {
                    if self.in_w[i] {
                        self.y[i] += t * self.dy[i];
                    }
                }
                yp += t;
                slack -= t * curv;
                if t2 <= t1 {
                    self.set_working(p, true);
                    self.y[p] = yp;
                    if !(self.factor() && self.solve_vec(false)) {
                        return None;
                    }
                    // the exact solve of the new working set may put a multiplier a little
                    // below zero where the stepped one sat at it (ill-conditioned flat
                    // directions): drop such rows as in the start
                    while let Some(i) = self.most_negative() {
                        iters += 1;
                        if iters > MAX_ITER {
                            return None;
                        }
                        self.set_working(i, false);
                        if !(self.factor() && self.solve_vec(false)) {
                            return None;
                        }
                    }
                    break;
                }
                self.set_working(block, false);
                self.y[block] = 0.0;
                if !self.factor() {
                    return None;
                }
            }
        }
    }

    /// Factor and solve the working set, dropping every row with a clearly negative multiplier
    /// until none is left (each round one factorisation). None when a factorisation or solve
    /// fails (a degenerate working set).
    fn drop_negatives(&mut self, iters: &mut usize) -> Option<()> {
        loop {
            if *iters > MAX_ITER {
                return None;
            }
            if !(self.factor() && self.solve_vec(false)) {
                return None;
            }
            if self.most_negative().is_none() {
                return Some(());
            }
            let ymax = (self.n_eq..self.n_rows)
                .filter(|&i| self.in_w[i])
                .fold(0.0f64, |a, i| a.max(self.y[i].abs()));
            let cut = -DUAL_TOL * (1.0 + ymax);
            for i in self.n_eq..self.n_rows {
                if self.in_w[i] && (self.y[i] < cut || self.y[i].is_nan()) {
                    self.set_working(i, false);
                }
            }
            *iters += 1;
        }
    }

    /// The inequality rows off the working set violated beyond [`FEAS_TOL`], or (`per_stage`)
    /// only the most violated of each stage (a block of new rows that stays independent in
    /// all but odd cases); and `av = Ã v`.
    fn violated_rows(&mut self, b: &[f64], per_stage: bool) -> Vec<usize> {
        let _ = self.most_violated(b);
        let mut best: Vec<(f64, usize)> = vec![(0.0, usize::MAX); self.stages.len()];
        let mut all = Vec::new();
        for i in self.n_eq..self.n_rows {
            if self.in_w[i] || self.empty[i] {
                continue;
            }
            let mut mag = b[i].abs();
            for &(v, a) in &self.a_rows[i] {
                mag += a.abs() * (self.v[v].abs() + 1.0);
            }
            let rel = (self.av[i] - b[i]) / mag;
            let slot = &mut best[if per_stage { self.row_stage[i] } else { 0 }];
            if !per_stage && rel > FEAS_TOL {
                all.push(i);
            }
            if rel > FEAS_TOL && rel > slot.0 {
                *slot = (rel, i);
            }
        }
        if !per_stage {
            return all;
        }
        best.into_iter()
            .filter(|b| b.1 != usize::MAX)
            .map(|b| b.1)
            .collect()
    }

    /// The working inequality row with the most negative multiplier beyond [`DUAL_TOL`].
    fn most_negative(&self) -> Option<usize> {
        let ymax = (self.n_eq..self.n_rows)
            .filter(|&i| self.in_w[i])
            .fold(0.0f64, |a, i| a.max(self.y[i].abs()));
        let mut best = None;
        let mut worst = -DUAL_TOL * (1.0 + ymax);
        for i in self.n_eq..self.n_rows {
            if self.in_w[i] && (self.y[i] < worst || self.y[i].is_nan()) {
                worst = self.y[i];
                best = Some(i);
            }
        }
        best
    }

    /// `av = Ã v` and the inequality row violated most relative to its terms (none: `v` is
    /// primal feasible to [`FEAS_TOL`]).
    fn most_violated(&mut self, b: &[f64]) -> Option<usize> {
        let mut best = None;
        let mut worst = 0.0;
        for i in 0..self.n_rows {
            let mut s = 0.0;
            let mut mag = b[i].abs();
            for &(v, a) in &self.a_rows[i] {
                s += a * self.v[v];
                mag += a.abs() * (self.v[v].abs() + 1.0);
            }
            self.av[i] = s;
            if i < self.n_eq || self.in_w[i] || self.empty[i] {
                continue;
            }
            let rel = (s - b[i]) / mag;
            if rel > FEAS_TOL && rel > worst {
                worst = rel;
                best = Some(i);
            }
        }
        best
    }

    /// `dv`, `dy`: the step of the working set's KKT system for the row `p` (see the module
    /// docs).
    fn direction(&mut self, p: usize) -> Option<()> {
        // swap the data for the direction's: g = ã_p, c = 0, d = 0
        let mut dir = VecData {
            g: self
                .data
                .g
                .iter()
                .map(|g| DVector::zeros(g.len()))
                .collect(),
            c: self
                .data
                .c
                .iter()
                .map(|c| DVector::zeros(c.len()))
                .collect(),
            d: vec![0.0; self.n_rows],
        };
        for &(v, a) in &self.a_rows[p] {
            match self.vars[v] {
                Var::Stage { s, loc } => dir.g[s][loc] += a,
                Var::Border { k } => dir.g[0][k] += a,
            }
        }
        std::mem::swap(&mut self.data, &mut dir);
        let (v, y) = (std::mem::take(&mut self.v), std::mem::take(&mut self.y));
        self.v = vec![0.0; self.nv];
        self.y = vec![0.0; self.n_rows];
        let ok = self.solve_vec(true);
        std::mem::swap(&mut self.data, &mut dir);
        self.dv = std::mem::replace(&mut self.v, v);
        self.dy = std::mem::replace(&mut self.y, y);
        ok.then_some(())
    }

    /// The stage matrices `H_s`, gradients, dynamics offsets and right-hand sides of one QP.
    fn load(&mut self, p_scaled: &[f64], q_scaled: &[f64], b: &[f64]) -> Option<()> {
        self.dirty = Some(self.stages.len() - 1);
        for h in self.h.iter_mut() {
            h.fill(0.0);
        }
        for (k, &(s, i, j)) in self.p_map.iter().enumerate() {
            let val = p_scaled[k];
            let h = &mut self.h[s];
            h[(i, j)] += val;
            if i != j {
                h[(j, i)] += val;
            }
        }
        for g in self.data.g.iter_mut() {
            g.fill(0.0);
        }
        for (v, &q) in q_scaled.iter().enumerate() {
            match self.vars[v] {
                Var::Stage { s, loc } => self.data.g[s][loc] += q,
                Var::Border { k } => self.data.g[0][k] += q,
            }
        }
        for (s, st) in self.stages.iter().enumerate() {
            let c = &mut self.data.c[s];
            c.fill(0.0);
            if let Some(r0) = st.dyn_row {
                let n = st.einv.nrows();
                for i in 0..n {
                    let mut acc = 0.0;
                    for k in 0..n {
                        acc += st.einv[(i, k)] * b[r0 + k];
                    }
                    c[i] = acc;
                }
            }
        }
        self.data.d.copy_from_slice(b);
        (self.h.iter().all(|h| h.iter().all(|x| x.is_finite()))
            && q_scaled.iter().all(|x| x.is_finite())
            && b.iter().all(|x| x.is_finite()))
        .then_some(())
    }

    /// The backward factorisation of every stage for the working set `in_w`. False when a
    /// stage's reduced Hessian is not positive definite or its input rows are degenerate.
    fn factor(&mut self) -> bool {
        let nn = self.stages.len() - 1;
        let Some(start) = self.dirty.take() else {
            return true;
        };
        // a failed stage leaves the factors of this and earlier stages stale
        self.dirty = Some(nn);
        let empty = DMatrix::<f64>::zeros(0, 0);
        for s in (0..=start.min(nn)).rev() {
            let (next_p, next_cp) = if s < nn {
                (&self.fac[s + 1].p, &self.fac[s + 1].cp)
            } else {
                (&empty, &empty)
            };
            let st = &self.stages[s];
            let (nxi, nu) = (st.nxi, st.nu);
            let nz = nxi + nu;
            // Q̂ = H + Gᵀ P' G
            let mut qh = self.h[s].clone();
            let g = if s < nn {
                let mut g = DMatrix::zeros(st.a_hat.nrows(), nz);
                g.view_mut((0, 0), (st.a_hat.nrows(), nxi))
                    .copy_from(&st.a_hat);
                g.view_mut((0, nxi), (st.b_hat.nrows(), nu))
                    .copy_from(&st.b_hat);
                qh += g.transpose() * next_p * &g;
                Some(g)
            } else {
                None
            };
            // stacked rows
            let sel: Vec<usize> = st
                .rows
                .iter()
                .filter(|r| self.in_w[r.row])
                .map(|r| r.row)
                .collect();
            let n_sel = sel.len();
            let n_pend = if g.is_some() { next_cp.nrows() } else { 0 };
            let k = n_sel + n_pend;
            // S = [D̂ | Ĉ | I]
            let mut sm = DMatrix::<f64>::zeros(k, nu + nxi + k);
            for (ri, r) in st.rows.iter().filter(|r| self.in_w[r.row]).enumerate() {
                for c in 0..nxi {
                    sm[(ri, nu + c)] = r.coef[c];
                }
                for c in 0..nu {
                    sm[(ri, c)] = r.coef[nxi + c];
                }
            }
            if let Some(g) = &g {
                if n_pend > 0 {
                    let cg = next_cp * g;
                    for i in 0..n_pend {
                        for c in 0..nxi {
                            sm[(n_sel + i, nu + c)] = cg[(i, c)];
                        }
                        for c in 0..nu {
                            sm[(n_sel + i, c)] = cg[(i, nxi + c)];
                        }
                    }
                }
            }
            // every stacked row to unit norm (rows of very different units: a row is
            // judged dependent against its own size, not the largest row's); the
            // right-hand sides and multipliers are scaled alike in `solve_vec`
            let mut sigma = vec![1.0; k];
            for i in 0..k {
                let nrm = sm.view((i, 0), (1, nu + nxi)).norm();
                if nrm > 0.0 && nrm.is_finite() {
                    sigma[i] = 1.0 / nrm;
                    for c in 0..nu + nxi {
                        sm[(i, c)] *= sigma[i];
                    }
                }
                sm[(i, nu + nxi + i)] = 1.0;
            }
            let scale = 1.0;
            // Householder with column pivoting on the input part
            let mut r = 0;
            while r < k.min(nu) {
                let (mut best, mut bc) = (0.0, 0);
                for c in 0..nu {
                    let nrm = sm.view((r, c), (k - r, 1)).norm();
                    if nrm > best {
                        best = nrm;
                        bc = c;
                    }
                }
                if best.is_nan() || best <= RANK_TOL * scale {
                    break;
                }
                reflect(&mut sm, bc, r);
                r += 1;
            }
            // rows r.. have no input part: pending (or zero rows)
            let t = sm.columns(nu + nxi, k).into_owned();
            let c_all = sm.columns(nu, nxi).into_owned();
            let d1 = sm.view((0, 0), (r, nu)).into_owned();
            let mut kept = Vec::new();
            let mut dropped = Vec::new();
            for i in r..k {
                if c_all.row(i).norm() > RANK_TOL * scale {
                    kept.push(i);
                } else {
                    dropped.push(i);
                }
            }
            let cp = DMatrix::from_fn(kept.len(), nxi, |i, c| c_all[(kept[i], c)]);
            // D1ᵀ = Q [R; 0]: D1⁺ = Q1 R⁻ᵀ, Z = Q2
            let mut qm = DMatrix::<f64>::zeros(nu, r + nu);
            for i in 0..nu {
                for j in 0..r {
                    qm[(i, j)] = d1[(j, i)];
                }
                qm[(i, r + i)] = 1.0;
            }
            for j in 0..r {
                reflect(&mut qm, j, j);
            }
            let rmat = qm.view((0, 0), (r, r)).into_owned();
            let rmax = (0..r).fold(0.0f64, |a, i| a.max(rmat[(i, i)].abs()));
            if (0..r).any(|i| rmat[(i, i)].is_nan() || rmat[(i, i)].abs() <= RANK_TOL * rmax) {
                return false;
            }
            let q = qm.columns(r, nu).transpose(); // Q (nu × nu)
            let q1 = q.columns(0, r).into_owned();
            let zu = q.columns(r, nu - r).into_owned();
            // D1⁺ = Q1 R⁻ᵀ
            let Some(rinv) = rmat.try_inverse() else {
                return false;
            };
            let dpinv = &q1 * rinv.transpose();
            let quu = qh.view((nxi, nxi), (nu, nu)).into_owned();
            let quxi = qh.view((nxi, 0), (nu, nxi)).into_owned();
            let qxixi = qh.view((0, 0), (nxi, nxi)).into_owned();
            let c1 = c_all.rows(0, r).into_owned();
            let lmat = -(&dpinv * &c1);
            // K = L − Z (ZᵀQ_uuZ)⁻¹ Zᵀ(Q_uu L + Q_uξ), by Cholesky solves (an explicit
            // inverse of the often badly conditioned reduced Hessian loses its accuracy)
            let (chol, ku) = if nu - r > 0 {
                let red = zu.transpose() * &quu * &zu;
                let red = 0.5 * (&red + red.transpose());
                let Some(ch) = red.cholesky() else {
                    return false;
                };
                let rhs = zu.transpose() * (&quu * &lmat + &quxi);
                let ku = &lmat - &zu * ch.solve(&rhs);
                (Some(ch), ku)
            } else {
                (None, lmat)
            };
            let mut pm = &qxixi
                + ku.transpose() * &quxi
                + quxi.transpose() * &ku
                + ku.transpose() * &quu * &ku;
            let pt = pm.transpose();
            pm = 0.5 * (&pm + pt);
            if !pm.iter().all(|x| x.is_finite()) || !ku.iter().all(|x| x.is_finite()) {
                return false;
            }
            self.fac[s] = Factor {
                sel,
                k,
                t,
                r,
                kept,
                dropped,
                dpinv,
                chol,
                zu,
                ku,
                quu,
                quxi,
                p: pm,
                cp,
                scale,
                sigma,
            };
        }
        self.dirty = None;
        true
    }

    /// Include (`on`) or leave out the inequality row `i` of the working set; the stages up to
    /// the row's own need a new factorisation.
    fn set_working(&mut self, i: usize, on: bool) {
        if self.in_w[i] != on {
            self.in_w[i] = on;
            let s = self.row_stage[i];
            self.dirty = Some(self.dirty.map_or(s, |d| d.max(s)));
        }
    }

    /// One backward-forward pass of the vector data for the current factorisation: `v`
    /// (every variable) and `y` (every row; zero off the working set). `homogeneous`: the
    /// data is a step direction (zero right-hand sides), so the consistency of zero rows
    /// is not checked.
    fn solve_vec(&mut self, homogeneous: bool) -> bool {
        let nn = self.stages.len() - 1;
        let mut ghat: Vec<DVector<f64>> = Vec::with_capacity(nn + 1);
        let mut kvec: Vec<DVector<f64>> = Vec::with_capacity(nn + 1);
        ghat.resize(nn + 1, DVector::zeros(0));
        kvec.resize(nn + 1, DVector::zeros(0));
        let mut next_p = DVector::<f64>::zeros(0);
        let mut next_dp = DVector::<f64>::zeros(0);
        for s in (0..=nn).rev() {
            let st = &self.stages[s];
            let f = &self.fac[s];
            let (nxi, nu) = (st.nxi, st.nu);
            let mut gh = self.data.g[s].clone();
            let c = &self.data.c[s];
            let mut dhat = DVector::<f64>::zeros(f.k);
            for (i, &row) in f.sel.iter().enumerate() {
                dhat[i] = self.data.d[row];
            }
            if s < nn {
                let pp = self.next_p_mat(s);
                let w = pp * c + &next_p;
                for i in 0..nxi {
                    gh[i] += st.a_hat.column(i).dot(&w);
                }
                for i in 0..nu {
                    gh[nxi + i] += st.b_hat.column(i).dot(&w);
                }
                let cpn = &self.fac[s + 1].cp;
                let cc = cpn * c;
                for i in 0..cpn.nrows() {
                    dhat[f.sel.len() + i] = next_dp[i] - cc[i];
                }
            }
            for (d, sg) in dhat.iter_mut().zip(&f.sigma) {
                *d *= sg;
            }
            let td = &f.t * &dhat;
            for &i in &f.dropped {
                if !homogeneous && td[i].abs() > 1e-9 * (f.scale + dhat.amax()) {
                    return false;
                }
            }
            let d1 = td.rows(0, f.r).into_owned();
            let l = &f.dpinv * &d1;
            let gu = gh.rows(nxi, nu).into_owned();
            let gxi = gh.rows(0, nxi).into_owned();
            let ku = match &f.chol {
                Some(ch) => &l - &f.zu * ch.solve(&(f.zu.transpose() * (&f.quu * &l + &gu))),
                None => l,
            };
            let pv = &gxi
                + f.ku.transpose() * &gu
                + (f.quxi.transpose() + f.ku.transpose() * &f.quu) * &ku;
            next_p = pv;
            next_dp = DVector::from_fn(f.kept.len(), |i, _| td[f.kept[i]]);
            ghat[s] = gh;
            kvec[s] = ku;
        }
        // forward
        let mut xi = DVector::<f64>::zeros(0);
        let mut nu_pend = DVector::<f64>::zeros(0);
        for s in 0..=nn {
            let st = &self.stages[s];
            let f = &self.fac[s];
            let (nxi, nu) = (st.nxi, st.nu);
            let u = &f.ku * &xi + &kvec[s];
            let gu = &f.quu * &u + &f.quxi * &xi + ghat[s].rows(nxi, nu);
            let eta1 = -(f.dpinv.transpose() * gu);
            let mut eta = DVector::<f64>::zeros(f.k);
            for i in 0..f.r {
                eta[i] = eta1[i];
            }
            for (i, &kk) in f.kept.iter().enumerate() {
                eta[kk] = nu_pend[i];
            }
            let mut etah = f.t.transpose() * eta;
            for (e, sg) in etah.iter_mut().zip(&f.sigma) {
                *e *= sg;
            }
            for (i, &row) in f.sel.iter().enumerate() {
                self.y[row] = etah[i];
            }
            for (loc, &v) in st.var_of.iter().enumerate() {
                if v == usize::MAX {
                    continue;
                }
                self.v[v] = if loc < nxi { xi[loc] } else { u[loc - nxi] };
            }
            if s < nn {
                nu_pend = etah.rows(f.sel.len(), f.k - f.sel.len()).into_owned();
                xi = &st.a_hat * &xi + &st.b_hat * &u + &self.data.c[s];
            }
        }
        for i in 0..self.n_rows {
            if !self.in_w[i] {
                self.y[i] = 0.0;
            }
        }
        self.v.iter().all(|x| x.is_finite()) && self.y.iter().all(|x| x.is_finite())
    }

    fn next_p_mat(&self, s: usize) -> &DMatrix<f64> {
        &self.fac[s + 1].p
    }
}

/// Householder reflection of rows `row0..` of `s` that zeroes `s[row0+1.., col]`, applied to
/// every column.
fn reflect(s: &mut DMatrix<f64>, col: usize, row0: usize) {
    let k = s.nrows();
    let norm = s.view((row0, col), (k - row0, 1)).norm();
    if norm == 0.0 {
        return;
    }
    let x0 = s[(row0, col)];
    let alpha = if x0 > 0.0 { -norm } else { norm };
    let mut v: Vec<f64> = (row0..k).map(|i| s[(i, col)]).collect();
    v[0] -= alpha;
    let vn2: f64 = v.iter().map(|x| x * x).sum();
    if vn2 == 0.0 {
        return;
    }
    let beta = 2.0 / vn2;
    for c in 0..s.ncols() {
        let mut d = 0.0;
        for (i, vi) in v.iter().enumerate() {
            d += vi * s[(row0 + i, c)];
        }
        let sc = beta * d;
        if sc != 0.0 {
            for (i, vi) in v.iter().enumerate() {
                s[(row0 + i, c)] -= sc * vi;
            }
        }
    }
    s[(row0, col)] = alpha;
    for i in row0 + 1..k {
        s[(i, col)] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tiny deterministic generator (no dependency for the unit test).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    /// A random horizon problem in the layout of `crate::mpc` (interleaved `u_j, x_{j+1}`,
    /// then `extra` border slacks), shifted stage costs coupling each stage with
    /// `(x_N, u_{N−1})`, and `rows_per_stage` random output rows per stage.
    fn random_problem(
        n: usize,
        m: usize,
        nn: usize,
        rows_per_stage: usize,
        seed: u64,
        hard: bool,
        reg: f64,
    ) -> (
        CscMatrix<f64>,
        Vec<f64>,
        CscMatrix<f64>,
        usize,
        Vec<f64>,
        HorizonShape,
    ) {
        let mut g = Lcg(seed);
        let sz = n + m;
        let extra = 2;
        let nv = nn * sz + extra;
        let u = |j: usize| j * sz;
        let x = |j: usize| (j - 1) * sz + m;
        let a = DMatrix::from_fn(n, n, |_, _| 0.5 * g.next());
        let b = DMatrix::from_fn(n, m, |_, _| g.next());
        let mut dense_p = DMatrix::<f64>::zeros(nv, nv);
        for j in 0..nn {
            // ζ_j = (x_j, u_j) − (x_N, u_{N−1}) with a random PSD weight
            let rank = if hard { 1 } else { sz };
            let f = DMatrix::from_fn(rank, sz, |_, _| g.next());
            let w = f.transpose() * &f;
            let mut idx: Vec<(usize, f64)> = Vec::new();
            let mut mmat = DMatrix::<f64>::zeros(sz, nv);
            for k in 0..n {
                if j > 0 {
                    mmat[(k, x(j) + k)] += 1.0;
                }
                if !hard {
                    mmat[(k, x(nn) + k)] -= 0.5;
                }
            }
            for k in 0..m {
                mmat[(n + k, u(j) + k)] += 1.0;
                if !hard {
                    mmat[(n + k, u(nn - 1) + k)] -= 0.5;
                }
            }
            idx.clear();
            dense_p += mmat.transpose() * w * mmat;
        }
        for i in 0..nv {
            dense_p[(i, i)] += reg;
        }
        // triplets of the upper triangle
        let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
        for c in 0..nv {
            for r in 0..=c {
                if dense_p[(r, c)] != 0.0 {
                    pi.push(r);
                    pj.push(c);
                    pv.push(dense_p[(r, c)]);
                }
            }
        }
        let p = CscMatrix::new_from_triplets(nv, nv, pi, pj, pv.clone());
        let pvals = p.nzval.clone();
        let (mut ai, mut aj, mut av) = (vec![], vec![], vec![]);
        let mut push = |i: usize, j: usize, v: f64| {
            if v != 0.0 {
                ai.push(i);
                aj.push(j);
                av.push(v);
            }
        };
        for j in 0..nn {
            for i in 0..n {
                push(j * n + i, x(j + 1) + i, 1.0);
                for k in 0..m {
                    push(j * n + i, u(j) + k, -b[(i, k)]);
                }
                if j > 0 {
                    for k in 0..n {
                        push(j * n + i, x(j) + k, -a[(i, k)]);
                    }
                }
            }
        }
        // terminal: (A − I) x_N + B u_{N−1} = 0 (none for the hard case)
        for i in 0..if hard { 0 } else { n } {
            let r = nn * n + i;
            for k in 0..n {
                push(r, x(nn) + k, a[(i, k)] - if i == k { 1.0 } else { 0.0 });
            }
            for k in 0..m {
                push(r, u(nn - 1) + k, b[(i, k)]);
            }
        }
        let n_eq = if hard { nn * n } else { (nn + 1) * n };
        let mut row = n_eq;
        for j in 0..nn {
            for _ in 0..rows_per_stage {
                for k in 0..m {
                    push(row, u(j) + k, g.next());
                }
                if j > 0 {
                    for k in 0..n {
                        push(row, x(j) + k, g.next());
                    }
                }
                row += 1;
            }
        }
        // border rows: x_N with the slacks
        for e in 0..extra {
            push(row, x(nn), 1.0);
            push(row, nn * sz + e, -1.0);
            row += 1;
        }
        let acsc = CscMatrix::new_from_triplets(row, nv, ai, aj, av);
        let shape = HorizonShape {
            n,
            m,
            horizon: nn,
            u: (0..nn).map(u).collect(),
            x: (0..=nn).map(|j| if j == 0 { 0 } else { x(j) }).collect(),
            dyn_rows: (0..nn).map(|j| j * n).collect(),
        };
        (p, pvals, acsc, n_eq, vec![0.0; 0], shape)
    }

    #[test]
    fn riccati_eqp_matches_the_dense_kkt_solve() {
        let mut checked = 0;
        for seed in 0..80u64 {
            let hard = seed >= 40;
            let mut g = Lcg(seed + 1000);
            let (n, m) = (
                2 + (seed as usize % 3),
                1 + (seed as usize % 2) + 2 * usize::from(seed % 7 == 0),
            );
            let nn = 2 + (seed as usize % 5);
            let rows = 1 + (seed as usize % 3);
            let (p, pvals, a, n_eq, _, shape) =
                random_problem(n, m, nn, rows, seed, hard, if hard { 1e-9 } else { 1e-3 });
            let nv = a.n;
            let scale: Vec<f64> = (0..nv)
                .map(|_| {
                    if hard {
                        10f64.powf(2.0 * g.next())
                    } else {
                        1.0 + 0.5 * g.next()
                    }
                })
                .collect();
            let mut st = StructuredQp::new(&p, &a, n_eq, &scale, &shape).expect("stage form");
            // scaled data
            let mut ps = pvals.clone();
            for c in 0..nv {
                for k in p.colptr[c]..p.colptr[c + 1] {
                    ps[k] *= scale[p.rowval[k]] * scale[c];
                }
            }
            let q: Vec<f64> = (0..nv).map(|_| g.next()).collect();
            let b: Vec<f64> = (0..a.m).map(|_| g.next()).collect();
            st.load(&ps, &q, &b).unwrap();
            // a random working set of at most m rows per stage keeps it regular
            st.in_w.iter_mut().for_each(|x| *x = false);
            for i in 0..n_eq {
                st.in_w[i] = true;
            }
            for i in n_eq..a.m {
                st.in_w[i] = g.next() > 0.3;
            }
            if !(st.factor() && st.solve_vec(false)) {
                continue;
            }
            let w: Vec<usize> = (0..a.m).filter(|&i| st.in_w[i]).collect();
            let k = w.len();
            let mut kkt = DMatrix::<f64>::zeros(nv + k, nv + k);
            let mut rhs = DVector::<f64>::zeros(nv + k);
            for c in 0..nv {
                for kk in p.colptr[c]..p.colptr[c + 1] {
                    let r = p.rowval[kk];
                    kkt[(r, c)] += ps[kk];
                    if r != c {
                        kkt[(c, r)] += ps[kk];
                    }
                }
                rhs[c] = -q[c];
            }
            for (i, &row) in w.iter().enumerate() {
                for &(v, av) in &st.a_rows[row] {
                    kkt[(nv + i, v)] = av;
                    kkt[(v, nv + i)] = av;
                }
                rhs[nv + i] = b[row];
            }
            let sol = kkt.clone().lu().solve(&rhs).unwrap();
            let res = (&kkt * &sol - &rhs).amax();
            if res > 1e-8 {
                continue; // the dense solve itself is unreliable (dependent rows)
            }
            checked += 1;
            let dv = (0..nv)
                .map(|i| (sol[i] - st.v[i]).abs())
                .fold(0.0, f64::max);
            assert!(
                dv < 1e-8 * (1.0 + sol.amax()),
                "seed {seed} n {n} m {m} N {nn}: primal gap {dv}"
            );
            let dyn_end = (nn - 1) * n;
            for (i, &row) in w.iter().enumerate() {
                if row < dyn_end {
                    continue;
                }
                let d = (sol[nv + i] - st.y[row]).abs();
                assert!(
                    d < 1e-7 * (1.0 + sol.amax()),
                    "seed {seed} n {n} m {m} N {nn}: row {row} dense {} ours {}",
                    sol[nv + i],
                    st.y[row]
                );
            }
        }
        assert!(checked >= 40, "only {checked} regular cases");
    }

    /// The whole QP (inequalities by the active-set method) against the dense reduced path
    /// on random stable systems: the shifted cost with a steady terminal set and border rows
    /// (the CT-TEMPC / TEMPC / CT-TMPC structure) and the unshifted, low-rank cost with a
    /// free terminal (CT-EMPC), each with a 1e-3 proximal term: the same objective to 1e-9,
    /// and the same solution to 1e-9 for the full-rank cost (the rank-one cost leaves
    /// directions held by the proximal term alone, conditioned ~1e7, where the two paths'
    /// rounding moves the point by ~1e-8 at the same cost).
    #[test]
    fn active_set_qp_matches_the_dense_reduced_path() {
        let mut both = 0;
        for seed in 0..60u64 {
            let hard = seed % 2 == 1;
            let mut g = Lcg(seed + 7000);
            let (n, m) = (2 + (seed as usize % 3), 1 + (seed as usize % 2));
            let nn = 2 + (seed as usize % 6);
            let rows = 1 + (seed as usize % 3);
            let (p, pvals, a, n_eq, _, shape) = random_problem(n, m, nn, rows, seed, hard, 1e-3);
            let nv = a.n;
            let scale: Vec<f64> = (0..nv).map(|_| 10f64.powf(0.5 * g.next())).collect();
            let mut ps = pvals.clone();
            for c in 0..nv {
                for k in p.colptr[c]..p.colptr[c + 1] {
                    ps[k] *= scale[p.rowval[k]] * scale[c];
                }
            }
            // a feasible point ṽ0: b = Ã ṽ0 on the equalities, + a margin on the rest
            let v0: Vec<f64> = (0..nv).map(|_| g.next()).collect();
            let mut b = vec![0.0; a.m];
            for c in 0..nv {
                for k in a.colptr[c]..a.colptr[c + 1] {
                    b[a.rowval[k]] += a.nzval[k] * scale[c] * v0[c];
                }
            }
            for bi in b.iter_mut().skip(n_eq) {
                *bi += 0.3 * g.next().abs();
            }
            let q: Vec<f64> = (0..nv).map(|_| 3.0 * g.next()).collect();
            let mut st = StructuredQp::new(&p, &a, n_eq, &scale, &shape).expect("stage form");
            let mut red =
                crate::qp::reduced::ReducedQp::new(&p, &a, n_eq, &scale).expect("dense form");
            let ours = st.solve(&ps, &q, &b).map(|(w, _)| w.to_vec());
            let dense = red.solve(&ps, &q, &b, true, None).map(|(w, _)| w.to_vec());
            let (Some(x1), Some(x2)) = (ours, dense) else {
                continue;
            };
            both += 1;
            let obj = |x: &[f64]| {
                let mut o = 0.0;
                for c in 0..nv {
                    o += q[c] * x[c];
                    for k in p.colptr[c]..p.colptr[c + 1] {
                        let r = p.rowval[k];
                        let f = if r == c { 0.5 } else { 1.0 };
                        o += f * ps[k] * x[r] * x[c];
                    }
                }
                o
            };
            let (j1, j2) = (obj(&x1), obj(&x2));
            assert!(
                (j1 - j2).abs() <= 1e-9 * (1.0 + j2.abs()),
                "seed {seed}: objective {j1} vs dense {j2}"
            );
            if !hard {
                let xmax = x2.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                for (u, v) in x1.iter().zip(&x2) {
                    assert!(
                        (u - v).abs() <= 1e-9 * (1.0 + xmax),
                        "seed {seed}: {u} vs {v}"
                    );
                }
            }
        }
        assert!(both >= 40, "only {both} QPs solved by both");
    }
}
