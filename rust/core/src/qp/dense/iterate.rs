//! The Goldfarb–Idnani iteration: the unconstrained start, the equality rows, the warm
//! start from a guessed active set, and the loop that adds the most violated row (with the
//! partial, dual and penalty steps on the way); see the parent module's docs.

use nalgebra::DMatrix;

use super::{norm2, row_of, DenseQp, QpData, QpStatus};
use crate::qp::kernels::{axpy, dot, gemv_acc};

impl DenseQp {
    /// The inactive, not ignored, violated row farthest from its half-space
    /// (violation over row norm; a zero row with `b < 0` comes first; the
    /// first of equal ones).
    ///
    /// Branch-free passes (scores, their maximum, its first index) instead of
    /// one scan with a data-dependent branch per row: the scan is done once per
    /// add over all `n_in` rows and its mispredictions dominated it.
    pub(super) fn most_violated(&mut self, b_in: &[f64], xn: f64) -> Option<usize> {
        let feas = self.tol.feasibility;
        // score = violation / ‖a_i‖ for candidates, −∞ otherwise (a NaN
        // violation, from overflow, scores +∞ and is picked)
        for (((((sc, &s), &bi), &nrm), &act), &ign) in self
            .score
            .iter_mut()
            .zip(&self.s)
            .zip(b_in)
            .zip(&self.row_norm)
            .zip(&self.is_active)
            .zip(&self.ignored)
        {
            let v = -s;
            let m = if nrm > 0.0 { v / nrm } else { f64::INFINITY };
            let m = if m.is_nan() { f64::INFINITY } else { m };
            let cand = !(act | ign) & (v > feas * (bi.abs() + nrm * xn) || v.is_nan());
            *sc = if cand { m } else { f64::NEG_INFINITY };
        }
        let mut acc = [f64::NEG_INFINITY; 4];
        let mut chunks = self.score.chunks_exact(4);
        for c in &mut chunks {
            for k in 0..4 {
                acc[k] = if c[k] > acc[k] { c[k] } else { acc[k] };
            }
        }
        let mut best = f64::NEG_INFINITY;
        for &v in acc.iter().chain(chunks.remainder()) {
            best = if v > best { v } else { best };
        }
        if best == f64::NEG_INFINITY {
            return None;
        }
        self.score.iter().position(|&v| v == best)
    }

    /// s = b_in − A_in x (reversed for the rows held at their penalty).
    pub(super) fn slacks(&mut self, a_in: &DMatrix<f64>, b_in: &[f64]) {
        self.s.copy_from_slice(b_in);
        if self.n_in == 0 {
            return;
        }
        let m = self.n_in;
        gemv_acc(
            -1.0,
            &a_in.as_slice()[..m * self.n],
            m,
            &self.x,
            &mut self.s,
        );
        if self.has_caps {
            for (s, &fl) in self.s.iter_mut().zip(&self.flip) {
                if fl {
                    *s = -*s;
                }
            }
        }
    }

    pub(super) fn run(&mut self, qp: QpData<'_>, guess: &[usize], max_iter: usize) -> QpStatus {
        self.start_penalties(qp);
        let status = self.iterate(qp, guess, max_iter);
        // a warm start whose guess was already optimal left a polished iterate
        let status = if status == QpStatus::Solved && !(self.warm_polished && self.iters == 0) {
            self.polish(qp)
        } else {
            status
        };
        self.finish(qp);
        let status = if status == QpStatus::Solved
            && !(self.obj.is_finite() && self.x.iter().all(|v| v.is_finite()))
        {
            QpStatus::NumericalError
        } else {
            status
        };
        self.status = status;
        status
    }

    /// The Goldfarb–Idnani iterations, after the warm start from `guess`;
    /// leaves x, u, act, q.
    pub(super) fn iterate(&mut self, qp: QpData<'_>, guess: &[usize], max_iter: usize) -> QpStatus {
        self.start_unconstrained();
        if let Err(status) = self.add_equalities(qp) {
            return status;
        }
        let q_eq = self.q;
        if !(self.fixed_rows && self.rows_checked) {
            self.inequality_row_norms(qp.a_in);
            self.rows_checked = true;
        }
        if !guess.is_empty() {
            if let Err(status) = self.warm_start(qp, guess, q_eq) {
                return status;
            }
        }
        loop {
            self.slacks(qp.a_in, qp.b_in);
            let xn = norm2(&self.x);
            if !xn.is_finite() {
                return QpStatus::NumericalError;
            }
            let Some(p) = self.most_violated(qp.b_in, xn) else {
                return QpStatus::Solved;
            };
            if let Err(status) = self.make_active(qp, p, q_eq, max_iter) {
                return status;
            }
        }
    }

    /// Nothing active, `J = J₀` and `x = −J₀J₀ᵀf`, the unconstrained minimiser (`f` the
    /// linear term with the held rows' penalties, `f_eff`).
    pub(super) fn start_unconstrained(&mut self) {
        let n = self.n;
        let f = &self.f_eff;
        self.j.copy_from(&self.j0);
        self.q = 0;
        self.iters = 0;
        self.warm_added = 0;
        self.warm_dropped = 0;
        self.warm_polished = false;
        self.is_active.fill(false);
        self.ignored.fill(false);
        let js = self.j0.as_slice();
        self.x.fill(0.0);
        for k in 0..n {
            let c = dot(&js[k * n..(k + 1) * n], f);
            axpy(-c, &js[k * n..(k + 1) * n], &mut self.x);
        }
    }

    /// The equality rows, one after the other: full steps, free multipliers; a dependent
    /// consistent row (redundant equality) is skipped, a dependent inconsistent one makes
    /// the QP infeasible.
    pub(super) fn add_equalities(&mut self, qp: QpData<'_>) -> std::result::Result<(), QpStatus> {
        let (n_eq, tol) = (self.n_eq, self.tol);
        for (i, &bi) in qp.b_eq.iter().enumerate() {
            row_of(i, n_eq, qp.a_eq, qp.a_in, &mut self.np);
            let nrm = norm2(&self.np);
            for v in &mut self.np {
                *v = -*v;
            }
            let sp = bi + dot(&self.np, &self.x);
            let d2 = self.directions();
            if d2.sqrt() <= tol.dependence * self.j_frob * nrm {
                if sp.abs() <= tol.degenerate * (bi.abs() + nrm * norm2(&self.x)) {
                    continue; // redundant equality row
                }
                return Err(QpStatus::Infeasible);
            }
            let t = -sp / d2;
            axpy(t, &self.z, &mut self.x);
            let q = self.q;
            axpy(-t, &self.rv[..q], &mut self.u[..q]);
            if !self.add_constraint(i, t) {
                return Err(QpStatus::NumericalError);
            }
        }
        Ok(())
    }

    /// The 2-norms of the rows of `A_in`.
    pub(super) fn inequality_row_norms(&mut self, a_in: &DMatrix<f64>) {
        self.row_norm.fill(0.0);
        let m = self.n_in;
        if m > 0 {
            for col in a_in.as_slice().chunks_exact(m) {
                for (rn, a) in self.row_norm.iter_mut().zip(col) {
                    *rn += a * a;
                }
            }
        }
        for rn in &mut self.row_norm {
            *rn = rn.sqrt();
        }
    }

    /// The smallest step `t₁ = u_k / r_k` over the active inequalities (beyond the first
    /// `q_eq` columns) whose multiplier the dual step decreases, and the column `l` that
    /// blocks there (`usize::MAX` when none does).
    ///
    /// With penalties, also where a penalised active row's multiplier would grow past its
    /// weight; the flag says the column `l` blocks at its penalty (not at zero).
    pub(super) fn blocking_step(&self, q_eq: usize) -> (f64, usize, bool) {
        let mut t1 = f64::INFINITY;
        let mut l = usize::MAX;
        let mut at_cap = false;
        for k in q_eq..self.q {
            if self.rv[k] > 0.0 {
                let t = self.u[k] / self.rv[k];
                if t < t1 {
                    t1 = t;
                    l = k;
                    at_cap = false;
                }
            } else if self.has_caps && self.rv[k] < 0.0 {
                let cap = self.cap[self.act[k] - self.n_eq];
                let t = ((cap - self.u[k]) / -self.rv[k]).max(0.0);
                if t < t1 {
                    t1 = t;
                    l = k;
                    at_cap = true;
                }
            }
        }
        (t1, l, at_cap)
    }

    /// Step towards the violated inequality `p` until it is active (a full step) or seen
    /// to be a degenerate vertex, dropping the active rows that block on the way (partial
    /// steps, or pure dual steps when `p` depends on the active set).
    pub(super) fn make_active(
        &mut self,
        qp: QpData<'_>,
        p: usize,
        q_eq: usize,
        max_iter: usize,
    ) -> std::result::Result<(), QpStatus> {
        let (n_eq, tol) = (self.n_eq, self.tol);
        let b_in = qp.b_in;
        row_of(n_eq + p, n_eq, qp.a_eq, qp.a_in, &mut self.np);
        let sg = self.sign(p);
        for v in &mut self.np {
            *v *= -sg;
        }
        let nrm = self.row_norm[p];
        let cap_p = self.cap[p];
        let mut sp = self.s[p];
        let mut up = 0.0;
        let mut first = true;
        loop {
            if self.iters >= max_iter {
                return Err(QpStatus::MaxIterations);
            }
            self.iters += 1;
            let d2 = self.directions();
            let dependent = d2.sqrt() <= tol.dependence * self.j_frob * nrm;
            if first && dependent && -sp <= tol.degenerate * (b_in[p].abs() + nrm * norm2(&self.x))
            {
                // degenerate vertex seen through rounding: satisfied
                self.ignored[p] = true;
                self.iters -= 1;
                return Ok(());
            }
            first = false;
            let q = self.q;
            let (t1, l, at_cap) = self.blocking_step(q_eq);
            let t2 = if dependent {
                f64::INFINITY
            } else {
                (-sp / d2).max(0.0)
            };
            // p's own multiplier reaches its penalty (a hard row: never)
            let t3 = (cap_p - up).max(0.0);
            if l == usize::MAX && dependent && !t3.is_finite() {
                return Err(QpStatus::Infeasible);
            }
            if !(t1.is_finite() || t2.is_finite() || t3.is_finite())
                || t1.is_nan()
                || t2.is_nan()
                || t3.is_nan()
            {
                return Err(QpStatus::NumericalError);
            }
            if t3 < t1 && t3 < t2 {
                // p is held at its penalty: cheaper to pay for it than to satisfy it
                if !dependent {
                    axpy(t3, &self.z, &mut self.x);
                    self.ignored.fill(false);
                }
                axpy(-t3, &self.rv[..q], &mut self.u[..q]);
                self.flip_row(p);
                return Ok(());
            }
            if t2 <= t1 {
                // full step: p becomes active
                axpy(t2, &self.z, &mut self.x);
                axpy(-t2, &self.rv[..q], &mut self.u[..q]);
                up += t2;
                if !self.add_constraint(n_eq + p, up) {
                    return Err(QpStatus::NumericalError);
                }
                self.is_active[p] = true;
                self.ignored.fill(false);
                return Ok(());
            }
            // partial (or pure dual) step, then drop the blocking row
            if !dependent {
                axpy(t1, &self.z, &mut self.x);
                self.ignored.fill(false);
            }
            axpy(-t1, &self.rv[..q], &mut self.u[..q]);
            up += t1;
            let dropped = self.act[l] - n_eq;
            self.u[l] = if at_cap { self.cap[dropped] } else { 0.0 };
            self.is_active[dropped] = false;
            self.drop_constraint(l);
            if at_cap {
                // the blocking row's multiplier reached its penalty: held there
                self.flip_row(dropped);
            }
            sp = sg * b_in[p] + dot(&self.np, &self.x);
        }
    }

    /// The guess phase of a warm start, after the equality rows (the first
    /// `q_eq` columns of R): the guessed rows are added as if they were
    /// equalities, then the most negative multiplier among them is dropped
    /// until none is negative. Leaves the G-I invariant (x minimises the QP with
    /// the active rows as equalities, u ≥ 0 on the active inequalities) with x
    /// and u recomputed from the factors; `Err` carries a breakdown status.
    pub(super) fn warm_start(
        &mut self,
        qp: QpData<'_>,
        guess: &[usize],
        q_eq: usize,
    ) -> std::result::Result<(), QpStatus> {
        let QpData { a_eq, a_in, .. } = qp;
        let (n, n_eq) = (self.n, self.n_eq);
        let tol = self.tol;
        // Only the factors depend on the order of the adds, not on x: the full
        // steps onto each row (multipliers free) end at the minimiser on the
        // whole set, which the polish below computes directly, so an add only
        // needs d = Jᵀn_p and the rotations.
        for &g in guess {
            if g >= self.n_in || self.is_active[g] || self.q >= n {
                continue;
            }
            row_of(n_eq + g, n_eq, a_eq, a_in, &mut self.np);
            let sg = self.sign(g);
            for v in &mut self.np {
                *v *= -sg;
            }
            let js = self.j.as_slice();
            for (k, dk) in self.d.iter_mut().enumerate() {
                *dk = dot(&js[k * n..(k + 1) * n], &self.np);
            }
            let d2 = dot(&self.d[self.q..], &self.d[self.q..]);
            if !d2.is_finite() {
                return Err(QpStatus::NumericalError);
            }
            if d2.sqrt() <= tol.dependence * self.j_frob * self.row_norm[g] {
                continue; // dependent on the rows already active
            }
            if !self.add_constraint(n_eq + g, 0.0) {
                return Err(QpStatus::NumericalError);
            }
            self.is_active[g] = true;
        }
        if self.q == q_eq {
            return Ok(()); // nothing added: the cold start's iterate stands
        }
        // the drops are decided on unrefined multipliers; the set they leave is confirmed
        // on refined ones (and dropping goes on if those disagree)
        let mut refined = false;
        self.solve_working_set(qp);
        loop {
            let mut l = usize::MAX;
            let mut worst = 0.0;
            for k in q_eq..self.q {
                if self.u[k] < worst {
                    worst = self.u[k];
                    l = k;
                }
            }
            // then a multiplier above its penalty: that row is held at its penalty
            let mut over = false;
            if l == usize::MAX && self.has_caps {
                let mut worst = 0.0;
                for k in q_eq..self.q {
                    let excess = self.u[k] - self.cap[self.act[k] - n_eq];
                    if excess > worst {
                        worst = excess;
                        l = k;
                        over = true;
                    }
                }
            }
            if l == usize::MAX {
                if refined {
                    break;
                }
                // x and the multipliers of this set, refined
                if self.refine_working_set(qp) != QpStatus::Solved {
                    return Err(QpStatus::NumericalError);
                }
                refined = true;
                continue;
            }
            refined = false;
            let row = self.act[l] - n_eq;
            self.is_active[row] = false;
            self.drop_constraint(l);
            if over {
                self.flip_row(row);
            }
            self.warm_dropped += 1;
            // x and the multipliers on the remaining working set
            self.solve_working_set(qp);
        }
        self.warm_added = self.q - q_eq;
        self.warm_polished = true;
        Ok(())
    }
}
