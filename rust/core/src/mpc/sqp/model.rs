//! The Gauss–Newton model of the stage costs: the objective, its gradient, and the
//! convexified Hessian with its per-stage factors `H_s = F_sᵀF_s` (for the reduced QP).

// dense index loops over small matrices read better than iterator chains here
#![allow(clippy::needless_range_loop)]

use super::SqpWorkspace;
use crate::cost::QuadraticResidual;
use crate::mpc::assembly::{add_local, StageMap};
use crate::mpc::jacobi::jacobi_eigen;
use crate::qp::kernels::sym_upper_mul_acc;

impl SqpWorkspace {
    /// Relative mismatch between the true gradient `∇f(v)` (in `grad`, just assembled) and the
    /// previous QP model's prediction `g_model`, in the scaled variables clarabel works in:
    /// `‖D (∇f − g_model)‖∞ / (1 + ‖D ∇f‖∞)`.
    pub(super) fn model_mismatch(&self) -> f64 {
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
    pub(super) fn objective(&mut self, v: &[f64], p: &[f64]) -> f64 {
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
    pub(in crate::mpc) fn stage_cost_value(&mut self, v: &[f64], p: &[f64]) -> f64 {
        let lin: f64 = self.lin.iter().zip(v).map(|(a, b)| a * b).sum();
        self.objective(v, p) - lin
    }

    /// `p_nz = p_const + μ I` (in the scaled variables): the part of P every stage cost
    /// shares. Clears the stage factors (they no longer describe `p_nz`).
    pub(super) fn reset_p_to_base(&mut self) {
        self.lowrank_valid = false;
        self.p.nzval.copy_from_slice(&self.p_const);
        for (&d, &sc) in self.diag_idx.iter().zip(&self.col_scale) {
            self.p.nzval[d] += self.mu / (sc * sc);
        }
    }

    /// `P = diag(d)` (the auxiliary QPs of the target: minimum-norm start, tie-break); `q`
    /// is zeroed. Clears the stage factors (they no longer describe `p_nz`).
    pub(in crate::mpc) fn set_diagonal_qp(&mut self, d: impl Fn(usize) -> f64) {
        self.lowrank_valid = false;
        self.p.nzval.iter_mut().for_each(|x| *x = 0.0);
        for (k, &dg) in self.diag_idx.iter().enumerate() {
            self.p.nzval[dg] = d(k);
        }
        self.q.iter_mut().for_each(|x| *x = 0.0);
    }

    /// grad = ∇f(v) alone (P, and its stage factors, are left as they are).
    pub(super) fn assemble_gradient(&mut self, v: &[f64], p: &[f64]) {
        self.grad.copy_from_slice(&self.lin);
        let Some(cost) = self.econ.as_ref() else {
            return;
        };
        for st in &self.stages {
            let nz = st.konst.len();
            st.zeta(v, &mut self.zeta[..nz]);
            for r in cost.residual_terms() {
                if r.weight() != 0.0 {
                    add_residual_gradient(
                        r,
                        st,
                        &self.zeta[..nz],
                        p,
                        &mut self.gz,
                        &mut self.gloc,
                        &mut self.grad,
                    );
                }
            }
        }
    }

    /// P values = p_const + μ I + the convexified Hessian at v; grad = ∇f(v).
    ///
    /// Per stage, in ζ-space: `H = 2 Σ_i w_i (∇r_i ∇r_iᵀ + 2 r_i Q_i)` (the exact Hessian of
    /// `ℓ`), projected onto the PSD cone by clipping negative eigenvalues. With affine residuals
    /// this is exactly Gauss–Newton; for products of affine outputs it keeps the positive
    /// curvature of `r_i Q_i`, which plain Gauss–Newton drops (and without which the iteration
    /// crawls along the curved level sets of `ω_e τ_eng`).
    ///
    /// With [`SqpWorkspace::abs_curvature`] (the first QP of a warm-started horizon solve on
    /// the dense path, the step taken without a line search) negative eigenvalues are replaced
    /// by their absolute values instead: a clipped direction is flat in the model, and a step
    /// that no line search shortens runs along it to the constraints. On the genset the pure economic controller
    /// CT-EMPC, whose stages have no tracking term, did that after reference changes and then
    /// spent 30–38 SQP iterations a step creeping back (17.7 a step on average over the 600
    /// visited states of the seeded loop; 5.4 with `|λ|` on the first model, at the same
    /// optima). Later models, which the line search guards, and cold starts keep the
    /// clipping: `|λ|` everywhere overstates curvature and converged more slowly, and into
    /// other local minima, on the random product-cost systems (docs/benchmarks.md).
    pub(super) fn assemble_gn(&mut self, v: &[f64], p: &[f64]) {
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
        for si in 0..self.stages.len() {
            self.stage_hessian(si, v, p);
            self.hrank[si] = if curved {
                self.convexify_and_factor(si)
            } else {
                self.affine_factor(si)
            };
            add_local(
                &mut self.p.nzval,
                &self.stages[si],
                &self.act,
                &self.hz,
                1.0,
            );
        }
        self.lowrank_valid = true;
    }

    /// Stage `si` at `v`: `ζ_s` into `zeta`, the exact stage Hessian
    /// `2 Σ_i w_i (∇r_i ∇r_iᵀ + 2 r_i Q_i)` on `act × act` into `hz`, and the stage's
    /// gradient `2 Σ_i w_i r_i ∇r_i` pulled back and added to `grad`.
    fn stage_hessian(&mut self, si: usize, v: &[f64], p: &[f64]) {
        let Some(cost) = self.econ.as_ref() else {
            return;
        };
        let st = &self.stages[si];
        let nz = st.konst.len();
        st.zeta(v, &mut self.zeta[..nz]);
        self.hz.fill(0.0);
        for r in cost.residual_terms() {
            let w = r.weight();
            if w == 0.0 {
                continue;
            }
            let ri = add_residual_gradient(
                r,
                st,
                &self.zeta[..nz],
                p,
                &mut self.gz,
                &mut self.gloc,
                &mut self.grad,
            );
            let qm = r.q_mat();
            for (i2, &k2) in self.act.iter().enumerate() {
                for (i1, &k1) in self.act.iter().enumerate() {
                    self.hz[(i1, i2)] +=
                        2.0 * w * (self.gz[k1] * self.gz[k2] + 2.0 * ri * qm[(k1, k2)]);
                }
            }
        }
    }

    /// Curved residuals: `hz ← V diag(max(λ, 0)) Vᵀ` (the PSD projection; `V diag(|λ|) Vᵀ`
    /// with [`SqpWorkspace::abs_curvature`]; rebuilt only when an eigenvalue is negative) and
    /// the factor rows `√λ_i v_iᵀ` of the modified eigenvalues, for the reduced QP; returns the
    /// rank.
    fn convexify_and_factor(&mut self, si: usize) -> usize {
        let na = self.act.len();
        let fac = &mut self.hfac[si * na * na..(si + 1) * na * na];
        self.eig_a.copy_from(&self.hz);
        jacobi_eigen(&mut self.eig_a, &mut self.eig_v, &mut self.eig_w);
        let indefinite = self.eig_w.iter().any(|&l| l < 0.0);
        if self.abs_curvature {
            for l in self.eig_w.iter_mut() {
                *l = l.abs();
            }
        }
        if indefinite {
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
        let mut rank = 0;
        for (i, &l) in self.eig_w.iter().enumerate() {
            if l > 0.0 {
                let sl = l.sqrt();
                for k in 0..na {
                    fac[rank * na + k] = sl * self.eig_v[(k, i)];
                }
                rank += 1;
            }
        }
        rank
    }

    /// Affine residuals: `H_s = 2 Σ_i w_i ∇r_i ∇r_iᵀ` exactly, so the factor rows of stage
    /// `si` are `√(2 w_i) ∇r_iᵀ` (at most |act| of them); returns the rank.
    fn affine_factor(&mut self, si: usize) -> usize {
        let Some(cost) = self.econ.as_ref() else {
            return 0;
        };
        let na = self.act.len();
        let nz = self.stages[si].konst.len();
        let fac = &mut self.hfac[si * na * na..(si + 1) * na * na];
        let mut rank = 0;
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
        rank
    }

    /// out = P v (P symmetric, stored upper).
    pub(super) fn p_times(&self, v: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        sym_upper_mul_acc(&self.p.colptr, &self.p.rowval, &self.p.nzval, v, out);
    }
}

/// One weighted residual's share of the gradient, `2 w r ∇r` pulled back from the stage's `ζ`
/// to the variables and added to `grad`; `∇r` is left in `gz` (the first `ζ.len()` entries).
/// Returns `r`.
fn add_residual_gradient(
    r: &QuadraticResidual,
    st: &StageMap,
    zeta: &[f64],
    p: &[f64],
    gz: &mut [f64],
    gloc: &mut [f64],
    grad: &mut [f64],
) -> f64 {
    let nz = zeta.len();
    let ri = r.eval_slice(zeta, p);
    r.gradient_into(zeta, &mut gz[..nz]);
    st.pull_back(&gz[..nz], gloc);
    let scale = 2.0 * r.weight() * ri;
    for (pos, &gl) in st.globals.iter().enumerate() {
        grad[gl] += scale * gloc[pos];
    }
    ri
}
