//! The SQP workspace: one horizon QP built once (Hessian pattern, constraint matrix,
//! clarabel's problem, the reduced dense form) and solved many times.
//!
//! * this file: construction, variable scaling, settings, and one QP solve — the reduced
//!   active-set method first, its answer certified row by row, clarabel otherwise;
//! * `model.rs`: the Gauss–Newton model of the stage costs (objective, gradient, the
//!   convexified Hessian and its stage factors);
//! * `iterate.rs`: the SQP iteration itself (see the [`crate::mpc`] docs for the method).

// dense index loops over small matrices read better than iterator chains here
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, SupportedConeT};
use nalgebra::DMatrix;

use super::assembly::{active_components, add_local, Pattern, StageMap, Triplets};
use super::settings::{QpMethod, SqpSettings};
use super::solution::{map_clarabel_status, SolveStatus};
use crate::cost::ResidualCost;
use crate::error::{Error, Result};
use crate::qp::reduced::{ReducedQp, SoftSlacks};
use crate::qp::structured::{HorizonShape, StructuredQp};
use crate::tolerances::{ACTIVE_SET_FEAS_TOL, GN_REGULARISATION};

mod iterate;
mod model;

/// From this horizon on the stage-wise (Riccati) active-set QP solves before the dense
/// reduced one (see docs/benchmarks.md for the measured crossover).
const STRUCTURED_FROM_HORIZON: usize = 30;

/// What a [`SqpWorkspace`] is built from: the variables, their stage maps, the stage cost
/// and the constraint rows.
pub(in crate::mpc) struct SqpProblem {
    /// Number of variables.
    pub(in crate::mpc) nv: usize,
    /// The affine stage arguments `ζ_s` of the stage cost.
    pub(in crate::mpc) stages: Vec<StageMap>,
    /// The economic stage cost `ℓ(ζ, p)` (None: Tracking, or no stage cost).
    pub(in crate::mpc) econ: Option<ResidualCost>,
    /// A fixed quadratic stage weight `ℓ(ζ) = ζᵀWζ` (Tracking).
    pub(in crate::mpc) track_w: Option<DMatrix<f64>>,
    /// The linear part of the objective (slack penalties).
    pub(in crate::mpc) lin: Vec<f64>,
    /// The constraint matrix `A` (`A v + s = b`): `n_eq` equality rows first, then `n_ineq`
    /// inequality rows.
    pub(in crate::mpc) constraints: Triplets,
    pub(in crate::mpc) n_eq: usize,
    pub(in crate::mpc) n_ineq: usize,
    /// Where the stage variables sit, for the stage-wise (Riccati) QP solver (None: a
    /// problem without horizon structure, e.g. the steady target).
    pub(in crate::mpc) shape: Option<HorizonShape>,
    /// The soft problem's output slacks, eliminated by the reduced QP (None: a hard
    /// problem).
    pub(in crate::mpc) soft: Option<SoftSlacks>,
}

/// What one SQP (or one fixed QP) ended with.
pub(in crate::mpc) struct SqpOutcome {
    pub(in crate::mpc) status: SolveStatus,
    pub(in crate::mpc) iterations: usize,
    pub(in crate::mpc) qp_iterations: usize,
}

/// The workspace of one horizon (or target) problem: the QP data built once — the Hessian
/// pattern, the constraint matrix, clarabel's problem and the reduced dense form — and
/// every buffer an SQP needs, so that a warm step allocates nothing.
pub(in crate::mpc) struct SqpWorkspace {
    nv: usize,
    pub(in crate::mpc) stages: Vec<StageMap>,
    econ: Option<ResidualCost>,
    /// Fixed quadratic stage weight (Tracking): ℓ(ζ) = ζᵀWζ.
    track_w: Option<DMatrix<f64>>,
    lin: Vec<f64>,
    /// `P` (upper triangle, CSC): the pattern built once, the values of the current QP.
    p: CscMatrix<f64>,
    /// The part of `P`'s values every QP shares (Tracking: the whole fixed `P`).
    p_const: Vec<f64>,
    diag_idx: Vec<usize>,
    mu: f64,
    /// The constraint matrix `A` (CSC, unscaled; rows `0..n_eq` are equalities).
    a: CscMatrix<f64>,
    n_eq: usize,
    n_ineq: usize,
    pub(in crate::mpc) b: Vec<f64>,
    /// Column scaling `D` of the QP: clarabel sees `ṽ = D⁻¹ v`, `A D ṽ + s = b`
    /// (see [`SqpWorkspace::set_scaling`]).
    col_scale: Vec<f64>,
    /// Scratch for the scaled P values, q and b handed to clarabel.
    p_scaled: Vec<f64>,
    q_scaled: Vec<f64>,
    b_scaled: Vec<f64>,
    solver: DefaultSolver<f64>,
    // scratch
    q: Vec<f64>,
    grad: Vec<f64>,
    pub(in crate::mpc) v: Vec<f64>,
    pub(in crate::mpc) w: Vec<f64>,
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
    pub(in crate::mpc) reduced: Option<ReducedQp>,
    /// The stage form of the QP (None: no horizon structure, or not wanted).
    structured: Option<StructuredQp>,
    shape: Option<HorizonShape>,
    soft: Option<SoftSlacks>,
    /// Which of the two active-set forms solves first (see [`QpMethod`]).
    prefer_structured: bool,
    /// The method the active-set forms were built for.
    qp_method: QpMethod,
    /// Per stage, the factor `F_s` (rank × |act|, row-major, `hrank[s]` rows) of the stage
    /// Hessian of the last [`SqpWorkspace::assemble_gn`], and whether `p_nz` is exactly
    /// `p_const + μ I + Σ_s M_sᵀF_sᵀF_sM_s` (every other writer of `p_nz`,
    /// [`SqpWorkspace::reset_p_to_base`] and [`SqpWorkspace::set_diagonal_qp`], clears it).
    hfac: Vec<f64>,
    hrank: Vec<usize>,
    lowrank_valid: bool,
    /// The next model takes the absolute values of the stage Hessians' negative eigenvalues
    /// instead of clipping them (see `assemble_gn`): set for the first QP of a warm-started
    /// horizon solve, the one step the SQP takes whole, when the reduced dense form answers
    /// first ([`SqpWorkspace::dense_first`]).
    pub(in crate::mpc) abs_curvature: bool,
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
    /// QPs clarabel solved since the last [`SqpWorkspace::take_clarabel_qps`] (a reduced
    /// answer rejected or abandoned, or no reduced form).
    clarabel_qps: usize,
    /// The last QP was answered by the reduced form's guess, with P unchanged since: the
    /// confirming QP may reuse its factors ([`SqpWorkspace::confirm_qp`]).
    confirmable: bool,
}

impl SqpWorkspace {
    /// Build the workspace and clarabel's problem; `stages`' pair indices are filled here.
    ///
    /// # Errors
    /// [`Error::Solver`] if clarabel rejects the problem.
    pub(in crate::mpc) fn new(problem: SqpProblem, settings: &SqpSettings) -> Result<Self> {
        let SqpProblem {
            nv,
            mut stages,
            econ,
            track_w,
            lin,
            constraints: trip,
            n_eq,
            n_ineq,
            shape,
            soft,
        } = problem;
        let nz_stage = stages.first().map_or(0, |s| s.konst.len());
        let act = active_components(nz_stage, econ.as_ref(), track_w.as_ref());
        let pat = hessian_pattern(nv, &mut stages, &act, track_w.as_ref());
        let diag_idx: Vec<usize> = (0..nv).map(|i| pat.index(i, i)).collect();
        let nnz = pat.rowval.len();
        let nzmax = stages.iter().map(|s| s.konst.len()).max().unwrap_or(0);
        let gmax = stages.iter().map(|s| s.globals.len()).max().unwrap_or(0);
        let m = n_eq + n_ineq;
        let a = CscMatrix::new_from_triplets(m, nv, trip.i, trip.j, trip.v);
        let a_row_empty = empty_rows(&a);
        let n_stages = stages.len();
        let n_act = act.len();
        let track_w_act = match track_w.as_ref() {
            Some(w) => DMatrix::from_fn(act.len(), act.len(), |i, j| w[(act[i], act[j])]),
            None => DMatrix::zeros(0, 0),
        };
        let mut ws = Self {
            nv,
            stages,
            econ,
            track_w,
            lin,
            p: CscMatrix::new(nv, nv, pat.colptr, pat.rowval, vec![0.0; nnz]),
            p_const: vec![0.0; nnz],
            diag_idx,
            mu: GN_REGULARISATION,
            a,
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
            structured: None,
            shape,
            soft,
            prefer_structured: false,
            qp_method: settings.qp_method,
            gz_rows: vec![0.0; m],
            row_mag: vec![0.0; m],
            a_row_empty,
            fixed_p_set: false,
            last_qp_exact: false,
            hfac: vec![0.0; n_stages * n_act * n_act],
            hrank: vec![0; n_stages],
            lowrank_valid: false,
            abs_curvature: false,
            eig_a: DMatrix::zeros(n_act, n_act),
            eig_v: DMatrix::zeros(n_act, n_act),
            eig_w: vec![0.0; n_act],
            clarabel_p_stale: false,
            clarabel_qps: 0,
            confirmable: false,
        };
        // constant P (Tracking: 2 Mᵀ W M per stage) and the initial values used for equilibration
        if ws.track_w.is_some() {
            for s in 0..ws.stages.len() {
                add_local(
                    &mut ws.p.nzval,
                    &ws.stages[s],
                    &ws.act,
                    &ws.track_w_act,
                    2.0,
                );
            }
            ws.p_const.copy_from_slice(&ws.p.nzval);
        } else {
            let v0 = vec![0.0; nv];
            let p0 = vec![0.0; ws.econ.as_ref().map_or(0, |c| c.n_params())];
            ws.assemble_gn(&v0, &p0);
        }
        ws.build_solver(settings)?;
        Ok(ws)
    }

    /// (Re)build the clarabel solver for the current column scaling (P's initial values are
    /// the current ones). Rows are not scaled: the constraint residuals clarabel drives to
    /// its tolerance stay in the model's own units, so `max_violation` does not grow by the
    /// variable scales (row scaling on top of clarabel's own equilibration gave 1e-6 rad/s
    /// terminal-equality residuals in ω_t on the genset instance).
    fn build_solver(&mut self, settings: &SqpSettings) -> Result<()> {
        let (nv, m) = (self.nv, self.b.len());
        let mut a_scaled = self.a.nzval.clone();
        for c in 0..nv {
            for k in self.a.colptr[c]..self.a.colptr[c + 1] {
                a_scaled[k] *= self.col_scale[c];
            }
        }
        let a = CscMatrix::new(
            m,
            nv,
            self.a.colptr.clone(),
            self.a.rowval.clone(),
            a_scaled,
        );
        self.scale_data();
        let p = CscMatrix::new(
            nv,
            nv,
            self.p.colptr.clone(),
            self.p.rowval.clone(),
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
        self.qp_method = settings.qp_method;
        self.build_reduced(settings.qp_method);
        Ok(())
    }

    /// Whether the reduced dense form is tried first (the stage form is not preferred). The
    /// first-model `|λ|` is used only then: on the stage form (long horizons) a changed first
    /// model sent one change step's QP to 1196 dual iterations against 86 (CT-TEMPC, N = 60).
    pub(in crate::mpc) fn dense_first(&self) -> bool {
        self.reduced.is_some() && !self.prefer_structured
    }

    /// (Re)build the reduced dense form of the QP for the current scaling (none for
    /// [`QpMethod::Clarabel`], or when it would be too large) and declare its stages.
    fn build_reduced(&mut self, method: QpMethod) {
        let horizon = self.shape.as_ref().map_or(0, |s| s.horizon);
        let (dense, staged) = match method {
            QpMethod::ActiveSet => (true, true),
            QpMethod::Dense => (true, false),
            QpMethod::Structured => (false, true),
            QpMethod::Clarabel => (false, false),
        };
        self.reduced = if dense {
            ReducedQp::new(&self.p, &self.a, self.n_eq, &self.col_scale, self.soft)
        } else {
            None
        };
        self.structured = match (&self.shape, staged) {
            (Some(shape), true) => {
                StructuredQp::new(&self.p, &self.a, self.n_eq, &self.col_scale, shape)
            }
            _ => None,
        };
        self.prefer_structured = self.structured.is_some()
            && (self.reduced.is_none() || horizon >= STRUCTURED_FROM_HORIZON);
        self.declare_stages();
    }

    /// Forget the active-set methods' warm-start guesses (a cold start).
    pub(in crate::mpc) fn clear_guess(&mut self) {
        if let Some(red) = self.reduced.as_mut() {
            red.clear_guess();
        }
        if let Some(st) = self.structured.as_mut() {
            st.clear_guess();
        }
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
            .flat_map(|c| (self.p.colptr[c]..self.p.colptr[c + 1]).map(move |k| (c, k)))
            .map(|(c, k)| self.p_const[k] * self.col_scale[self.p.rowval[k]] * self.col_scale[c])
            .collect();
        red.set_stages(stage_b, &p_const, self.mu);
    }

    /// Use the column scaling `D = diag(scale)` (every entry finite and > 0); rebuilds the
    /// solver only when some entry changes by more than a factor 2, so repeated calls with
    /// similar data cost nothing.
    pub(in crate::mpc) fn set_scaling(
        &mut self,
        scale: &[f64],
        settings: &SqpSettings,
    ) -> Result<()> {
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
            for k in self.p.colptr[c]..self.p.colptr[c + 1] {
                self.p_scaled[k] = self.p.nzval[k] * d[self.p.rowval[k]] * d[c];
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

    pub(in crate::mpc) fn update_settings(&mut self, settings: &SqpSettings) {
        // only tolerances and limits change: always an allowed update
        let _ = self.solver.update_settings(settings.clarabel());
        self.qp_tol_now = settings.qp_tol;
        if settings.qp_method != self.qp_method {
            self.qp_method = settings.qp_method;
            self.build_reduced(settings.qp_method);
        }
    }

    /// Hand clarabel the QP tolerance `tol` (a no-op when it already holds it).
    pub(in crate::mpc) fn set_qp_tol(&mut self, settings: &SqpSettings, tol: f64) {
        if self.qp_tol_now != tol {
            let s = SqpSettings {
                qp_tol: tol,
                ..*settings
            };
            let _ = self.solver.update_settings(s.clarabel());
            self.qp_tol_now = tol;
        }
    }

    /// Whether `w` satisfies every row of `A w + s = b, s ∈ cones` to rounding level:
    /// `|r_i|` (equalities) or `r_i` (inequalities) `≤ tol · (|b_i| + Σ_j |a_ij| (|w_j| + D_j))`,
    /// the size of the terms the row sums, each variable counted at least at its typical
    /// magnitude `D_j` (the column scaling). A per-row relative test: rows of very different
    /// magnitudes, ω_t ~ 1e4 rad/s beside ṁ_f ~ 1e-2 kg/s, are each held to their own scale.
    /// The floor `D_j` is the scale the QP is solved in: the reduced method computes the
    /// scaled `w_j / D_j`, so its rounding in `w_j` is relative to `D_j`, not to `|w_j|`.
    /// Without it a dynamics row whose terms all sit near zero (a state at its operating
    /// point) was held to 1e-9 of ~1e-6, i.e. 1e-15 absolute, below the rounding of a
    /// correct answer (residuals of 1e-13 were rejected and the QP handed to clarabel).
    fn rows_hold(&mut self, tol: f64) -> bool {
        let (ax, mag) = (&mut self.gz_rows, &mut self.row_mag);
        ax.iter_mut().for_each(|x| *x = 0.0);
        mag.iter_mut().for_each(|x| *x = 0.0);
        for c in 0..self.nv {
            let wc = self.w[c];
            let floor = wc.abs() + self.col_scale[c];
            for k in self.a.colptr[c]..self.a.colptr[c + 1] {
                let a = self.a.nzval[k];
                ax[self.a.rowval[k]] += a * wc;
                mag[self.a.rowval[k]] += a.abs() * floor;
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

    /// Replace the economic stage cost by one of the same dimension and parameters that
    /// reaches the same components of `ζ` (the Hessian pattern stays). Otherwise nothing is
    /// replaced and the cost is handed back: the caller then builds a new workspace.
    pub(in crate::mpc) fn replace_cost(
        &mut self,
        cost: ResidualCost,
    ) -> std::result::Result<(), ResidualCost> {
        let nz = self.stages.first().map_or(0, |s| s.konst.len());
        let same = self
            .econ
            .as_ref()
            .is_some_and(|old| old.dim() == cost.dim() && old.n_params() == cost.n_params())
            && active_components(nz, Some(&cost), None) == self.act;
        if !same {
            return Err(cost);
        }
        self.econ = Some(cost);
        self.lowrank_valid = false;
        Ok(())
    }

    /// The number of QPs clarabel solved since the last call (and reset it).
    pub(in crate::mpc) fn take_clarabel_qps(&mut self) -> usize {
        std::mem::take(&mut self.clarabel_qps)
    }

    /// Solve the QP with the current P values (`p_nz`) and `q`. The solution lands in `w`.
    ///
    /// The reduced dense active-set method first (when built, see [`QpMethod`]); its answer
    /// is accepted only if every original row holds to [`ACTIVE_SET_FEAS_TOL`] relative to
    /// its own terms ([`SqpWorkspace::rows_hold`]), otherwise clarabel solves the same QP.
    pub(in crate::mpc) fn solve_qp(&mut self, update_p: bool) -> (SolveStatus, usize) {
        self.scale_data();
        self.last_qp_exact = false;
        self.confirmable = false;
        for structured in [self.prefer_structured, !self.prefer_structured] {
            let got = if structured {
                match self.structured.as_mut() {
                    Some(st) => st.solve(&self.p_scaled, &self.q_scaled, &self.b),
                    None => continue,
                }
            } else {
                match self.reduced.as_mut() {
                    Some(red) => {
                        let lowrank = self
                            .lowrank_valid
                            .then_some((self.hfac.as_slice(), self.hrank.as_slice()));
                        red.solve(&self.p_scaled, &self.q_scaled, &self.b, update_p, lowrank)
                    }
                    None => continue,
                }
            };
            if let Some((ws, iters)) = got {
                for ((w, x), d) in self.w.iter_mut().zip(ws).zip(&self.col_scale) {
                    *w = x * d;
                }
                if update_p {
                    self.clarabel_p_stale = true;
                }
                if self.w.iter().all(|x| x.is_finite()) && self.rows_hold(ACTIVE_SET_FEAS_TOL) {
                    self.last_qp_exact = true;
                    self.confirmable = !structured
                        && self
                            .reduced
                            .as_ref()
                            .is_some_and(ReducedQp::answered_by_guess);
                    return (SolveStatus::Solved, iters);
                }
            }
        }
        self.clarabel_qps += 1;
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

    /// The confirming QP of an SQP whose model is accurate: the last QP's P (not re-assembled
    /// at `v`) with the linear term of `v`, solved by reusing the factors of the last answer's
    /// working set ([`ReducedQp::resolve_linear`]). Any positive definite P gives the same
    /// verdict on stationarity: the answer is `w = v` (to rounding) exactly when `v` is a KKT
    /// point. Some(iterations) with the answer in `w`; None when it does not apply (the last
    /// QP was not answered by the dense method's guess, or its working set is no longer
    /// optimal): the caller then assembles the model at `v` and solves in full.
    pub(super) fn confirm_qp(&mut self) -> Option<usize> {
        if !std::mem::take(&mut self.confirmable) {
            return None;
        }
        self.scale_data();
        let red = self.reduced.as_mut()?;
        let (ws, iters) = red.resolve_linear(&self.p_scaled, &self.q_scaled)?;
        for ((w, x), d) in self.w.iter_mut().zip(ws).zip(&self.col_scale) {
            *w = x * d;
        }
        if self.w.iter().all(|x| x.is_finite()) && self.rows_hold(ACTIVE_SET_FEAS_TOL) {
            self.last_qp_exact = true;
            self.confirmable = true;
            Some(iters)
        } else {
            None
        }
    }

    /// The pure QP (fixed P): q = lin + Σ_s 2 Mᵀ W konst_s. Result in `v`.
    pub(in crate::mpc) fn solve_fixed_qp(&mut self) -> SqpOutcome {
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
}

/// `P`'s upper CSC pattern: the diagonal plus, per stage, every pair of variables two active
/// components of `ζ` reach (the stage Hessian is dense on `act × act` at worst, and a fixed
/// Tracking weight reaches only its own nonzeros). Fills each stage's pair indices.
fn hessian_pattern(
    nv: usize,
    stages: &mut [StageMap],
    act: &[usize],
    track_w: Option<&DMatrix<f64>>,
) -> Pattern {
    let mut entries: Vec<(usize, usize)> = (0..nv).map(|i| (i, i)).collect();
    let reach = |k1: usize, k2: usize| match track_w {
        Some(w) => w[(k1, k2)] != 0.0 || w[(k2, k1)] != 0.0,
        None => true,
    };
    let stage_pairs = |st: &StageMap| {
        let mut pairs = Vec::new();
        for &k1 in act {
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
    for st in stages.iter() {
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
    pat
}

/// The rows of `a` without a single nonzero.
fn empty_rows(a: &CscMatrix<f64>) -> Vec<bool> {
    let mut empty = vec![true; a.m];
    for (&r, &v) in a.rowval.iter().zip(&a.nzval) {
        if v != 0.0 {
            empty[r] = false;
        }
    }
    empty
}
