//! The factors of the Goldfarb–Idnani workspace and what is solved with them: the
//! Cholesky factor of `H` and `J₀ = L⁻ᵀ`, the directions `z = J₂d₂`, `r = R⁻¹d₁` of a row
//! being added, the Givens updates of `J` and `R` for an added or dropped row, the KKT solve
//! of the active set, the polish (with iterative refinement) and the final outputs.

use nalgebra::DMatrix;

use super::{row_of, DenseQp, QpData, QpStatus};
use crate::qp::kernels::{axpy, back_subst, dot, forward_subst_t, gemv_acc, givens, rotate_cols};

impl DenseQp {
    /// Cholesky H = LLᵀ in place, then J₀ = L⁻ᵀ. False when H is not PD.
    pub(super) fn factor(&mut self, h: &DMatrix<f64>) -> bool {
        let n = self.n;
        self.factored = false;
        self.h.copy_from(h);
        let thresh = n as f64 * f64::EPSILON;
        {
            let l = self.l.as_mut_slice();
            let hs = h.as_slice();
            for j in 0..n {
                l[j * n + j..(j + 1) * n].copy_from_slice(&hs[j * n + j..(j + 1) * n]);
            }
            // left-looking by columns
            for j in 0..n {
                let (left, right) = l.split_at_mut(j * n);
                let colj = &mut right[..n];
                for k in 0..j {
                    let ljk = left[k * n + j];
                    if ljk != 0.0 {
                        axpy(-ljk, &left[k * n + j..(k + 1) * n], &mut colj[j..]);
                    }
                }
                let hjj = hs[j * n + j];
                let piv = colj[j];
                if !(hjj > 0.0 && piv > thresh * hjj && piv.is_finite()) {
                    return false;
                }
                let ljj = piv.sqrt();
                colj[j] = ljj;
                let inv = 1.0 / ljj;
                for v in &mut colj[j + 1..] {
                    *v *= inv;
                }
            }
        }
        // X = L⁻¹ (lower) into j, column by column; J₀ = Xᵀ
        {
            let l = self.l.as_slice();
            let x = self.j.as_mut_slice();
            x.fill(0.0);
            for c in 0..n {
                let col = &mut x[c * n..(c + 1) * n];
                col[c] = 1.0;
                for k in c..n {
                    col[k] /= l[k * n + k];
                    let xk = col[k];
                    if xk != 0.0 {
                        let (_, rest) = col.split_at_mut(k + 1);
                        axpy(-xk, &l[k * n + k + 1..(k + 1) * n], rest);
                    }
                }
            }
        }
        let mut fro = 0.0;
        for c in 0..n {
            for i in 0..n {
                let v = self.j[(i, c)];
                self.j0[(c, i)] = v;
                fro += v * v;
            }
        }
        self.j_frob = fro.sqrt();
        if !self.j_frob.is_finite() {
            return false;
        }
        self.factored = true;
        true
    }

    /// From `np` (the normal of the row being added): `d = Jᵀnp`, `z = J₂d₂`,
    /// `rv = R⁻¹d₁`; returns `‖d₂‖²`.
    pub(super) fn directions(&mut self) -> f64 {
        let (n, q) = (self.n, self.q);
        let js = self.j.as_slice();
        for (k, dk) in self.d.iter_mut().enumerate() {
            *dk = dot(&js[k * n..(k + 1) * n], &self.np);
        }
        self.z.fill(0.0);
        gemv_acc(1.0, &js[q * n..], n, &self.d[q..], &mut self.z);
        let d2 = dot(&self.d[q..], &self.d[q..]);
        self.rv[..q].copy_from_slice(&self.d[..q]);
        back_subst(self.r.as_slice(), n, q, &mut self.rv);
        d2
    }

    /// Append `np` (whose `d = Jᵀnp` is current) to the active set with id
    /// and multiplier `up`. False if the new diagonal of R vanishes.
    pub(super) fn add_constraint(&mut self, id: usize, up: f64) -> bool {
        let (n, q) = (self.n, self.q);
        let js = self.j.as_mut_slice();
        for k in (q + 1..n).rev() {
            let (c, s, h) = givens(self.d[k - 1], self.d[k]);
            if h == 0.0 {
                continue;
            }
            self.d[k - 1] = h;
            self.d[k] = 0.0;
            rotate_cols(js, n, k - 1, c, s);
        }
        if self.d[q] == 0.0 || !self.d[q].is_finite() {
            return false;
        }
        self.r.as_mut_slice()[q * n..q * n + q + 1].copy_from_slice(&self.d[..=q]);
        self.u[q] = up;
        self.act[q] = id;
        self.q += 1;
        true
    }

    /// Remove the active constraint at position `l` and retriangularise R.
    pub(super) fn drop_constraint(&mut self, l: usize) {
        let n = self.n;
        let q = self.q;
        let rs = self.r.as_mut_slice();
        for k in l..q - 1 {
            self.u[k] = self.u[k + 1];
            self.act[k] = self.act[k + 1];
            rs.copy_within((k + 1) * n..(k + 1) * n + k + 2, k * n);
        }
        let q = q - 1;
        self.q = q;
        let js = self.j.as_mut_slice();
        for jj in l..q {
            let (c, s, h) = givens(rs[jj * n + jj], rs[jj * n + jj + 1]);
            if h == 0.0 {
                continue;
            }
            rs[jj * n + jj] = h;
            rs[jj * n + jj + 1] = 0.0;
            for k in jj + 1..q {
                let (a, b) = (rs[k * n + jj], rs[k * n + jj + 1]);
                rs[k * n + jj] = c * a + s * b;
                rs[k * n + jj + 1] = c * b - s * a;
            }
            rotate_cols(js, n, jj, c, s);
        }
    }

    /// Solve `H x − N u = g`, `Nᵀx = hh` (N = normals of the active set) with
    /// the factors J, R: x → px, u → pu. Uses `d` as scratch.
    pub(super) fn kkt_solve(&mut self, g: &[f64], hh: &[f64]) {
        let (n, q) = (self.n, self.q);
        let js = self.j.as_slice();
        let rs = self.r.as_slice();
        for (k, dk) in self.d.iter_mut().enumerate() {
            *dk = dot(&js[k * n..(k + 1) * n], g);
        }
        // w₁ = R⁻ᵀ hh (in pu), u = R⁻¹(w₁ − (Jᵀg)₁)
        self.pu[..q].copy_from_slice(&hh[..q]);
        forward_subst_t(rs, n, q, &mut self.pu);
        self.px.fill(0.0);
        gemv_acc(1.0, &js[..q * n], n, &self.pu[..q], &mut self.px);
        gemv_acc(1.0, &js[q * n..], n, &self.d[q..], &mut self.px);
        for (pk, dk) in self.pu[..q].iter_mut().zip(&self.d[..q]) {
            *pk -= dk;
        }
        back_subst(rs, n, q, &mut self.pu);
    }

    /// Recompute x and the multipliers from the final active set, with one
    /// step of iterative refinement on the original data.
    pub(super) fn polish(&mut self, qp: QpData<'_>) -> QpStatus {
        self.solve_working_set(qp);
        self.refine_working_set(qp)
    }

    /// Sign of the row `id` (equality rows, then inequality rows) as the iteration sees it:
    /// −1 for a row held at its penalty (reversed).
    fn row_sign(&self, id: usize) -> f64 {
        if id >= self.n_eq {
            self.sign(id - self.n_eq)
        } else {
            1.0
        }
    }

    /// Right-hand side of the row `id` as the iteration sees it (reversed when held).
    fn row_rhs(&self, id: usize, b_eq: &[f64], b_in: &[f64]) -> f64 {
        if id < self.n_eq {
            b_eq[id]
        } else {
            self.row_sign(id) * b_in[id - self.n_eq]
        }
    }

    /// x and the multipliers of the working set from its factors, one KKT solve and no
    /// refinement: enough for the signs the warm start's drops are decided by (refining
    /// every set it passes through cost about a sixth of a change step's QP).
    pub(super) fn solve_working_set(&mut self, qp: QpData<'_>) {
        // the linear term is f with the held rows' penalties
        self.refresh_linear_term(qp);
        let q = self.q;
        // KKT in the normals n_k = −a_k: Hx − Nu = −f, Nᵀx = −b
        let mut g = std::mem::take(&mut self.rg);
        let mut hh = std::mem::take(&mut self.rh);
        for (gi, fi) in g.iter_mut().zip(&self.f_eff) {
            *gi = -fi;
        }
        for (hk, &id) in hh.iter_mut().zip(&self.act[..q]) {
            *hk = -self.row_rhs(id, qp.b_eq, qp.b_in);
        }
        self.kkt_solve(&g, &hh);
        self.u[..q].copy_from_slice(&self.pu[..q]);
        self.x.copy_from_slice(&self.px);
        self.rg = g;
        self.rh = hh;
    }

    /// Iterative refinement of the working set's x and multipliers (those of
    /// [`DenseQp::solve_working_set`], with the linear term it refreshed): residuals on the
    /// original data, solve, correct — once, or three times with rows held at their penalty
    /// (their ρ a_i make the linear term large beside the answer's scale, and an
    /// ill-conditioned H turns that into an error well above rounding).
    pub(super) fn refine_working_set(&mut self, qp: QpData<'_>) -> QpStatus {
        let QpData { a_eq, a_in, .. } = qp;
        let (n, n_eq, q) = (self.n, self.n_eq, self.q);
        let mut g = std::mem::take(&mut self.rg);
        let mut hh = std::mem::take(&mut self.rh);
        let passes = if self.flip.iter().any(|&h| h) { 3 } else { 1 };
        let mut ok = true;
        for _ in 0..passes {
            // rg = −f − Hx − Σ u_k a_k ;  rh_k = a_kᵀx − b_k
            for (gi, fi) in g.iter_mut().zip(&self.f_eff) {
                *gi = -fi;
            }
            {
                let hs = self.h.as_slice();
                for c in 0..n {
                    // H symmetric: use the lower triangle, column c and row c
                    let xc = self.x[c];
                    let col = &hs[c * n..(c + 1) * n];
                    // diagonal and below
                    g[c] -= col[c] * xc;
                    for i in c + 1..n {
                        g[i] -= col[i] * xc;
                        g[c] -= col[i] * self.x[i];
                    }
                }
            }
            for (k, hk) in hh.iter_mut().enumerate().take(q) {
                let id = self.act[k];
                row_of(id, n_eq, a_eq, a_in, &mut self.np);
                let sg = self.row_sign(id);
                axpy(-sg * self.u[k], &self.np, &mut g);
                *hk = sg * dot(&self.np, &self.x) - self.row_rhs(id, qp.b_eq, qp.b_in);
            }
            self.kkt_solve(&g, &hh);
            if self.px.iter().chain(&self.pu[..q]).any(|v| !v.is_finite()) {
                ok = false;
                break;
            }
            axpy(1.0, &self.px, &mut self.x);
            for k in 0..q {
                self.u[k] += self.pu[k];
            }
        }
        self.rg = g;
        self.rh = hh;
        if !ok {
            return QpStatus::NumericalError;
        }
        QpStatus::Solved
    }

    /// Multipliers, active list, objective and violation from the state.
    pub(super) fn finish(&mut self, qp: QpData<'_>) {
        let QpData {
            f,
            a_eq,
            b_eq,
            a_in,
            b_in,
        } = qp;
        let (n, n_eq) = (self.n, self.n_eq);
        self.y_eq.fill(0.0);
        self.y_in.fill(0.0);
        self.active.clear();
        for k in 0..self.q {
            let id = self.act[k];
            if id < n_eq {
                self.y_eq[id] = self.u[k];
            } else {
                let i = id - n_eq;
                // a reversed (held) row's multiplier is ρ_i less the reversed row's
                self.y_in[i] = if self.flip[i] {
                    self.cap[i] - self.u[k]
                } else {
                    self.u[k]
                };
                self.active.push(i);
            }
        }
        self.active.sort_unstable();
        self.penalised.clear();
        if self.has_caps {
            for i in 0..self.n_in {
                if self.flip[i] && !self.is_active[i] {
                    self.y_in[i] = self.cap[i];
                    self.penalised.push(i);
                }
            }
        }
        // objective ½xᵀHx + fᵀx from the lower triangle
        let hs = self.h.as_slice();
        let mut quad = 0.0;
        for c in 0..n {
            let col = &hs[c * n..(c + 1) * n];
            let xc = self.x[c];
            quad += 0.5 * col[c] * xc * xc + xc * dot(&col[c + 1..], &self.x[c + 1..]);
        }
        self.obj = quad + dot(f, &self.x);
        // violation of the hard rows; the penalised rows' violations are paid for
        self.slacks(a_in, b_in);
        let mut viol: f64 = 0.0;
        for i in 0..self.n_in {
            let s = if self.flip[i] { -self.s[i] } else { self.s[i] };
            if self.cap[i].is_finite() {
                self.obj += self.cap[i] * (-s).max(0.0);
            } else {
                viol = viol.max(-s);
            }
        }
        for i in 0..n_eq {
            let mut ax = 0.0;
            for c in 0..n {
                ax += a_eq[(i, c)] * self.x[c];
            }
            viol = viol.max((ax - b_eq[i]).abs());
        }
        self.viol = viol;
    }
}
