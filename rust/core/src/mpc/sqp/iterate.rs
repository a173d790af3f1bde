//! The Gauss–Newton SQP iteration (the method is described in the [`crate::mpc`] docs):
//! one QP per iteration on the convexified model, the first step taken whole, Armijo
//! backtracking after, and three ways to stop — a model certificate, a small step or
//! decrease after a tight QP, or a limit.

use std::time::Instant;

use super::{SqpOutcome, SqpWorkspace};
use crate::mpc::settings::SqpSettings;
use crate::mpc::solution::SolveStatus;
use crate::tolerances::{
    INTERMEDIATE_QP_TOL, KEEP_MODEL_CONTRACTION, KEEP_MODEL_MISMATCH, KEEP_MODEL_STEP,
    TIGHTEN_MISMATCH,
};

/// Armijo's sufficient-decrease constant: a step `α d` is accepted when
/// `f(v + α d) ≤ f(v) + ARMIJO_DECREASE · α ∇fᵀd`.
const ARMIJO_DECREASE: f64 = 1e-4;

/// Step halvings of one Armijo line search before the step counts as failed.
const ARMIJO_HALVINGS: usize = 30;

/// Where the iteration stands between QPs.
struct SqpState {
    /// The true objective at the current iterate `v`.
    f: f64,
    /// Whether `v` satisfies the constraints (every iterate after the first QP does).
    feasible: bool,
    /// Whether `g_model` holds the last QP's prediction at the current `v` (full step taken).
    have_model: bool,
    /// Whether that QP was solved at the tight tolerance.
    model_tight: bool,
    /// Set when a loose step could not decrease `f`: the rest runs tight.
    force_tight: bool,
    /// Interior-point (or active-set) iterations of every QP so far.
    qp_total: usize,
    /// Whether the last QP kept the model of the QP before it, and the model mismatch
    /// measured before the last QP (infinite when none was).
    kept_model: bool,
    last_mismatch: f64,
    /// The last QP's step in the scaled variables ([`Step::scaled`]).
    last_step: f64,
}

impl SqpState {
    fn outcome(&self, status: SolveStatus, iterations: usize) -> SqpOutcome {
        SqpOutcome {
            status,
            iterations,
            qp_iterations: self.qp_total,
        }
    }
}

/// The QP step `d = w − v` in numbers.
struct Step {
    /// `‖d‖∞`.
    dnorm: f64,
    /// `‖v‖∞`.
    vnorm: f64,
    /// The step in the scaled variables, `‖D⁻¹d‖∞ / (1 + ‖D⁻¹v‖∞)` (`D` the variable
    /// scaling: each variable's typical magnitude).
    scaled: f64,
    /// The directional derivative `∇fᵀd` (the predicted decrease is `−slope`).
    slope: f64,
}

impl SqpWorkspace {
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
    pub(in crate::mpc) fn sqp(
        &mut self,
        p: &[f64],
        settings: &SqpSettings,
        start_feasible: bool,
        clock: &Instant,
    ) -> SqpOutcome {
        let mut st = SqpState {
            f: self.objective_at_iterate(p),
            feasible: start_feasible,
            have_model: false,
            model_tight: false,
            force_tight: false,
            qp_total: 0,
            kept_model: false,
            last_mismatch: f64::INFINITY,
            last_step: f64::INFINITY,
        };
        let loose = INTERMEDIATE_QP_TOL.max(settings.qp_tol);
        let certify_tol = settings.tol.max(settings.qp_tol);
        for it in 1..=settings.max_iter {
            let mut mismatch = f64::INFINITY;
            if st.model_tight && st.have_model {
                // after a full step of a tight QP: the gradient first, and the model only if
                // the certificate or the confirming QP does not settle it
                self.gradient_at_iterate(p);
                mismatch = self.model_mismatch();
                if mismatch <= certify_tol {
                    return st.outcome(SolveStatus::Solved, it - 1);
                }
                if mismatch <= TIGHTEN_MISMATCH && self.confirmed(p, settings, &mut st) {
                    return st.outcome(SolveStatus::Solved, it);
                }
            }
            // a correction step keeps the last QP's P where that model predicted the
            // gradient at v well (the gradient is current: computed above); a second kept
            // model in a row only while the mismatch contracts
            let keep = st.model_tight
                && st.have_model
                && st.last_step <= KEEP_MODEL_STEP
                && mismatch <= KEEP_MODEL_MISMATCH
                && (!st.kept_model || mismatch <= KEEP_MODEL_CONTRACTION * st.last_mismatch);
            st.kept_model = keep;
            st.last_mismatch = mismatch;
            if !keep {
                // the model at v (where the gradient was computed above, the same values
                // again)
                self.assemble_gn_at_iterate(p);
            }
            if st.have_model && !st.model_tight {
                mismatch = self.model_mismatch();
            }
            // tight once the model is accurate (this QP is expected to be the last one)
            let tight = st.force_tight || mismatch <= TIGHTEN_MISMATCH;
            self.set_qp_tol(settings, if tight { settings.qp_tol } else { loose });
            self.linear_term_at_iterate();
            let (status, qp_it) = self.solve_qp(!keep);
            // only the first model of a warm start keeps the size of negative curvature
            self.abs_curvature = false;
            st.qp_total += qp_it;
            // an answer of the dense active-set method is exact (to rounding), i.e. tight
            let tight = tight || self.last_qp_exact;
            if status != SolveStatus::Solved {
                // a failure after a feasible iterate keeps that iterate (status says why)
                return st.outcome(status, it);
            }
            let step = self.qp_step();
            st.model_tight = tight;
            st.last_step = step.scaled;
            let f_old = st.f;
            if !st.feasible {
                // the first QP (from the shifted plan, maybe infeasible) is taken whole
                std::mem::swap(&mut self.v, &mut self.w);
                st.f = self.objective_at_iterate(p);
                st.feasible = true;
                st.have_model = true;
                if it == settings.max_iter {
                    return st.outcome(SolveStatus::MaxIterations, it);
                }
                continue;
            }
            let Some((alpha, f_new)) = self.armijo(p, st.f, step.slope) else {
                if keep {
                    // the kept model's step judged nothing: the model at v decides
                    st.have_model = false;
                    st.model_tight = false;
                    st.kept_model = false;
                    continue;
                }
                // no decrease possible: converged to QP accuracy, or stuck
                let converged = step.dnorm <= settings.tol.sqrt() * (1.0 + step.vnorm)
                    || -step.slope <= settings.tol * (1.0 + st.f.abs());
                if converged && !tight {
                    // a loose QP's step is only as good as its tolerance: retry tight
                    st.have_model = false;
                    st.model_tight = false;
                    st.force_tight = true;
                    continue;
                }
                let status = if converged {
                    SolveStatus::Solved
                } else {
                    SolveStatus::NumericalError
                };
                return st.outcome(status, it);
            };
            std::mem::swap(&mut self.v, &mut self.trial);
            st.f = f_new;
            st.have_model = alpha == 1.0;
            let small_step = step.dnorm <= settings.tol * (1.0 + step.vnorm);
            let small_decrease = (f_old - st.f) <= settings.tol * (1.0 + f_old.abs());
            // the predicted decrease −∇fᵀd measures stationarity where a flat direction of ℓ
            // (a cost blind to some variable) leaves the step itself at QP-noise level
            let stationary = -step.slope <= settings.tol * (1.0 + f_old.abs());
            if tight && (small_step || (stationary && !keep)) && small_decrease {
                return st.outcome(SolveStatus::Solved, it);
            }
            if clock.elapsed().as_secs_f64() > settings.time_limit_s {
                return st.outcome(SolveStatus::TimeLimit, it);
            }
        }
        st.outcome(SolveStatus::MaxIterations, settings.max_iter)
    }

    /// The confirming QP (see [`SqpWorkspace::confirm_qp`]) at an iterate where the model
    /// predicted the gradient to [`TIGHTEN_MISMATCH`]: true when its step meets the stopping
    /// rule of a tight QP (small, or stationary, with a small decrease) and has been taken.
    /// False leaves `v`, `f` and the model's prediction as they were (a QP is then solved
    /// on the model assembled at `v`).
    fn confirmed(&mut self, p: &[f64], settings: &SqpSettings, st: &mut SqpState) -> bool {
        self.linear_term_at_iterate();
        let Some(qp_it) = self.confirm_qp() else {
            return false;
        };
        let step = self.step_numbers();
        let small_step = step.dnorm <= settings.tol * (1.0 + step.vnorm);
        let stationary = -step.slope <= settings.tol * (1.0 + st.f.abs());
        if !(small_step || stationary) {
            return false;
        }
        let (accepted, f_new) = match self.armijo(p, st.f, step.slope) {
            Some((_, f_new)) => (true, f_new),
            None => (false, st.f),
        };
        if st.f - f_new > settings.tol * (1.0 + st.f.abs()) {
            return false;
        }
        st.qp_total += qp_it;
        if accepted {
            std::mem::swap(&mut self.v, &mut self.trial);
            st.f = f_new;
        }
        true
    }

    /// grad = ∇f at the iterate `v` (the model's P is kept).
    fn gradient_at_iterate(&mut self, p: &[f64]) {
        let v = std::mem::take(&mut self.v);
        self.assemble_gradient(&v, p);
        self.v = v;
    }

    /// The true objective at the iterate `v`.
    fn objective_at_iterate(&mut self, p: &[f64]) -> f64 {
        let v = std::mem::take(&mut self.v);
        let f = self.objective(&v, p);
        self.v = v;
        f
    }

    /// The Gauss–Newton model at the iterate `v` (`P`'s values and `∇f`).
    fn assemble_gn_at_iterate(&mut self, p: &[f64]) {
        let v = std::mem::take(&mut self.v);
        self.assemble_gn(&v, p);
        self.v = v;
    }

    /// The QP's linear term in the absolute variable: `q = ∇f − P v`.
    fn linear_term_at_iterate(&mut self) {
        let mut pv = std::mem::take(&mut self.trial);
        self.p_times(&self.v, &mut pv);
        for i in 0..self.nv {
            self.q[i] = self.grad[i] - pv[i];
        }
        self.trial = pv;
    }

    /// The step `d = w − v` to the QP's solution, and the model's gradient at `w`,
    /// `g_model = ∇f(v) + P d`, for the next iteration's mismatch test.
    fn qp_step(&mut self) -> Step {
        let step = self.step_numbers();
        let mut d = std::mem::take(&mut self.g_model);
        for i in 0..self.nv {
            d[i] = self.w[i] - self.v[i];
        }
        let mut pd = std::mem::take(&mut self.trial);
        self.p_times(&d, &mut pd);
        for i in 0..self.nv {
            d[i] = self.grad[i] + pd[i];
        }
        self.trial = pd;
        self.g_model = d;
        step
    }

    /// The numbers of the step `d = w − v`.
    fn step_numbers(&self) -> Step {
        let mut dnorm: f64 = 0.0;
        let mut vnorm: f64 = 0.0;
        let mut slope = 0.0;
        let (mut ds, mut vs): (f64, f64) = (0.0, 0.0);
        for i in 0..self.nv {
            let d = self.w[i] - self.v[i];
            dnorm = dnorm.max(d.abs());
            vnorm = vnorm.max(self.v[i].abs());
            slope += self.grad[i] * d;
            ds = ds.max((d / self.col_scale[i]).abs());
            vs = vs.max((self.v[i] / self.col_scale[i]).abs());
        }
        Step {
            dnorm,
            vnorm,
            scaled: ds / (1.0 + vs),
            slope,
        }
    }

    /// Armijo backtracking on the true objective along `v → w` (convex combinations of
    /// feasible points stay feasible). On success the accepted point is in `trial` and the
    /// step length and objective there are returned.
    fn armijo(&mut self, p: &[f64], f: f64, slope: f64) -> Option<(f64, f64)> {
        let mut alpha = 1.0;
        let mut trial = std::mem::take(&mut self.trial);
        let mut accepted = None;
        for _ in 0..ARMIJO_HALVINGS {
            for i in 0..self.nv {
                trial[i] = self.v[i] + alpha * (self.w[i] - self.v[i]);
            }
            let f_new = self.objective(&trial, p);
            if f_new <= f + ARMIJO_DECREASE * alpha * slope {
                accepted = Some((alpha, f_new));
                break;
            }
            alpha *= 0.5;
        }
        self.trial = trial;
        accepted
    }
}
