//! The guess of [`super::ReducedQp`]: the previous active set taken as equalities and the
//! equality-constrained QP solved by the null-space method (Householder QR of `G_Wᵀ`, cached
//! while the set is unchanged; Cholesky of the small reduced Hessian), then the KKT test that
//! accepts it as the optimum.

// dense index loops over small matrices read better than iterator chains here
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use crate::qp::kernels::{dot, gemv_acc};
use crate::tolerances::{GUESS_DEPENDENCE, GUESS_DUAL_TOL, GUESS_PIVOT, GUESS_PRIMAL_TOL};

/// Buffers of [`super::ReducedQp::try_guess`] (column-major, sized for `nz`).
pub(super) struct GuessWork {
    /// `G_Wᵀ`, overwritten by the Householder vectors (nz × k).
    pub(super) m: Vec<f64>,
    pub(super) beta: Vec<f64>,
    pub(super) rdiag: Vec<f64>,
    /// `Q2`, `H Q2` (nz × (nz − k)), the reduced Hessian ((nz − k)²).
    pub(super) q2: Vec<f64>,
    pub(super) hq2: Vec<f64>,
    pub(super) red: Vec<f64>,
    pub(super) tp: Vec<f64>,
    pub(super) tg: Vec<f64>,
    pub(super) phi: Vec<f64>,
    pub(super) theta: Vec<f64>,
    pub(super) y: Vec<f64>,
    /// The working set the factors above belong to, and whether they are complete.
    pub(super) set: Vec<usize>,
    pub(super) valid: bool,
    /// The reduced Hessian `H` (by its generation, [`super::ReducedQp`]'s count of
    /// refreshes) whose `Q2ᵀHQ2` for `set` is factored in `red`; None when `red` holds no
    /// usable factor.
    pub(super) red_of: Option<u64>,
}

impl GuessWork {
    pub(super) fn new(nz: usize) -> Self {
        Self {
            m: vec![0.0; nz * nz],
            beta: vec![0.0; nz],
            rdiag: vec![0.0; nz],
            q2: vec![0.0; nz * nz],
            hq2: vec![0.0; nz * nz],
            red: vec![0.0; nz * nz],
            tp: vec![0.0; nz],
            tg: vec![0.0; nz],
            phi: vec![0.0; nz],
            theta: vec![0.0; nz],
            y: vec![0.0; nz],
            set: Vec::with_capacity(nz),
            valid: false,
            red_of: None,
        }
    }
}

impl GuessWork {
    /// The size `k` of the working set the factors belong to.
    pub(super) fn k(&self) -> usize {
        self.set.len()
    }

    /// `M = G_Wᵀ` (nz × k) for the working set `set`, factored in place by Householder QR
    /// (`G_Wᵀ = Q R`), and `Q2 = Q [0; I]`. False when a row depends on the rows before it
    /// (or is zero): not a usable working set.
    pub(super) fn factor(&mut self, gt: &DMatrix<f64>, set: &[usize], nz: usize) -> bool {
        self.valid = false;
        self.red_of = None;
        let k = set.len();
        for (j, &row) in set.iter().enumerate() {
            self.m[j * nz..(j + 1) * nz].copy_from_slice(gt.column(row).as_slice());
        }
        for j in 0..k {
            let col = &self.m[j * nz..(j + 1) * nz];
            let full: f64 = col.iter().map(|x| x * x).sum::<f64>().sqrt();
            let tail: f64 = col[j..].iter().map(|x| x * x).sum::<f64>().sqrt();
            if tail.is_nan() || tail <= GUESS_DEPENDENCE * full {
                return false;
            }
            let alpha = if col[j] > 0.0 { -tail } else { tail };
            self.m[j * nz + j] -= alpha;
            let vnorm2: f64 = self.m[j * nz + j..(j + 1) * nz].iter().map(|x| x * x).sum();
            let beta = 2.0 / vnorm2;
            self.beta[j] = beta;
            self.rdiag[j] = alpha;
            for c in j + 1..k {
                let (left, right) = self.m.split_at_mut(c * nz);
                let v = &left[j * nz + j..(j + 1) * nz];
                let x = &mut right[j..nz];
                let sdot: f64 = v.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
                let sc = beta * sdot;
                for (xi, vi) in x.iter_mut().zip(v) {
                    *xi -= sc * vi;
                }
            }
        }
        for c in 0..nz - k {
            let q = &mut self.q2[c * nz..(c + 1) * nz];
            q.iter_mut().for_each(|x| *x = 0.0);
            q[k + c] = 1.0;
            householder_apply(&self.m, &self.beta, nz, k, q, false);
        }
        self.set.clear();
        self.set.extend_from_slice(set);
        self.valid = true;
        true
    }

    /// `θ_p = Q [R⁻ᵀ r_W; 0]`, a point on every working row.
    pub(super) fn particular_point(&mut self, set: &[usize], rhs: &[f64], nz: usize) {
        let k = self.k();
        for (j, &row) in set.iter().enumerate() {
            let mut sj = rhs[row];
            for i in 0..j {
                sj -= self.m[j * nz + i] * self.tp[i];
            }
            self.tp[j] = sj / self.rdiag[j];
        }
        self.tp[k..nz].iter_mut().for_each(|x| *x = 0.0);
        householder_apply(&self.m, &self.beta, nz, k, &mut self.tp[..nz], false);
    }

    /// `θ = θ_p + Q2 φ` with `φ` minimising the QP on the working rows: the reduced
    /// Hessian `Q2ᵀHQ2` (Cholesky) and `φ = −(Q2ᵀHQ2)⁻¹ Q2ᵀ(Hθ_p + f)`. False when a pivot
    /// is below [`GUESS_PIVOT`] relative to the largest diagonal entry. `h_gen` names `H`
    /// (see [`GuessWork::red_of`]): when `red` already holds the factor for this `H` and
    /// working set, only the two triangular solves are done.
    pub(super) fn null_space_step(&mut self, h: &[f64], h_gen: u64, f: &[f64], nz: usize) -> bool {
        if self.red_of == Some(h_gen) {
            self.resolve_null_space(h, f, nz);
            return true;
        }
        self.red_of = None;
        let nr = nz - self.k();
        for c in 0..nr {
            let q = &self.q2[c * nz..(c + 1) * nz];
            let out = &mut self.hq2[c * nz..(c + 1) * nz];
            out.iter_mut().for_each(|x| *x = 0.0);
            gemv_acc(1.0, h, nz, q, out);
        }
        for c in 0..nr {
            for r in 0..=c {
                self.red[c * nr + r] = dot(
                    &self.q2[r * nz..(r + 1) * nz],
                    &self.hq2[c * nz..(c + 1) * nz],
                );
            }
        }
        if !self.cholesky(nr) {
            return false;
        }
        self.red_of = Some(h_gen);
        self.resolve_null_space(h, f, nz);
        true
    }

    /// `θ = θ_p + Q2 φ` with `φ = −(Q2ᵀHQ2)⁻¹ Q2ᵀ(Hθ_p + f)` from the factor of the reduced
    /// Hessian in `red` and the particular point `θ_p`: the end of
    /// [`GuessWork::null_space_step`], and on its own for a new linear term `f` with the same
    /// `H`, working set and right-hand side (two triangular solves).
    pub(super) fn resolve_null_space(&mut self, h: &[f64], f: &[f64], nz: usize) {
        let nr = nz - self.k();
        // g = H θ_p + f
        self.tg[..nz].copy_from_slice(f);
        gemv_acc(1.0, h, nz, &self.tp[..nz], &mut self.tg[..nz]);
        for c in 0..nr {
            self.phi[c] = -dot(&self.q2[c * nz..(c + 1) * nz], &self.tg[..nz]);
        }
        self.cholesky_apply(nr);
        self.theta[..nz].copy_from_slice(&self.tp[..nz]);
        for c in 0..nr {
            let pc = self.phi[c];
            for (t, q) in self.theta.iter_mut().zip(&self.q2[c * nz..(c + 1) * nz]) {
                *t += q * pc;
            }
        }
    }

    /// The Cholesky factor of the reduced Hessian in `red` (upper, column-major `nr × nr`) in
    /// place; false at a pivot below [`GUESS_PIVOT`] relative to the largest diagonal entry.
    fn cholesky(&mut self, nr: usize) -> bool {
        let red = &mut self.red;
        let dmax = (0..nr).fold(0.0f64, |a, i| a.max(red[i * nr + i].abs()));
        for j in 0..nr {
            let mut d = red[j * nr + j];
            for i in 0..j {
                d -= red[j * nr + i] * red[j * nr + i];
            }
            if d.is_nan() || d <= GUESS_PIVOT * dmax {
                return false;
            }
            let d = d.sqrt();
            red[j * nr + j] = d;
            for c in j + 1..nr {
                let mut v = red[c * nr + j];
                for i in 0..j {
                    v -= red[j * nr + i] * red[c * nr + i];
                }
                red[c * nr + j] = v / d;
            }
        }
        true
    }

    /// `phi ← red⁻¹ phi` with the factor of [`GuessWork::cholesky`] in `red`.
    fn cholesky_apply(&mut self, nr: usize) {
        let (red, phi) = (&self.red, &mut self.phi);
        for j in 0..nr {
            let mut v = phi[j];
            for i in 0..j {
                v -= red[j * nr + i] * phi[i];
            }
            phi[j] = v / red[j * nr + j];
        }
        for j in (0..nr).rev() {
            let mut v = phi[j];
            for i in j + 1..nr {
                v -= red[i * nr + j] * phi[i];
            }
            phi[j] = v / red[j * nr + j];
        }
    }

    /// The working rows' multipliers: `R y = −(Qᵀ(Hθ + f))[..k]`.
    pub(super) fn multipliers(&mut self, h: &[f64], f: &[f64], nz: usize) {
        let k = self.k();
        self.tg[..nz].copy_from_slice(f);
        gemv_acc(1.0, h, nz, &self.theta, &mut self.tg[..nz]);
        householder_apply(&self.m, &self.beta, nz, k, &mut self.tg[..nz], true);
        for j in (0..k).rev() {
            let mut v = -self.tg[j];
            for c in j + 1..k {
                v -= self.m[c * nz + j] * self.y[c];
            }
            self.y[j] = v / self.rdiag[j];
        }
    }

    /// Whether `(θ, y)` is a KKT point of the reduced QP: finite, `0 ≤ y ≤ cap` to
    /// [`GUESS_DUAL_TOL`] and every row `G θ ≤ r` to [`GUESS_PRIMAL_TOL`] relative to the
    /// row's terms — except the rows `held` at their penalty, which must be violated or on
    /// their bound (`G θ ≥ r` to the same tolerance).
    pub(super) fn is_kkt_point(&self, qp: GuessData<'_>, nz: usize) -> bool {
        let GuessData {
            g,
            gt,
            rhs,
            cap,
            held,
        } = qp;
        let ys = &self.y[..self.k()];
        if ys.iter().any(|x| !x.is_finite()) || self.theta.iter().any(|x| !x.is_finite()) {
            return false;
        }
        let dual = self.dual_tol();
        if ys
            .iter()
            .zip(&self.set)
            .any(|(&y, &row)| y < -dual || y > cap[row] + dual)
        {
            return false;
        }
        let theta = &self.theta;
        (0..g.nrows()).all(|i| {
            let gcol = &gt.as_slice()[i * nz..(i + 1) * nz];
            let r = dot(gcol, theta) - rhs[i];
            // cheap accept first; the magnitude of the row's terms only near the bound
            if held.is_some_and(|h| h[i]) {
                r >= 0.0 || within_rounding(-r, rhs[i], gcol, theta)
            } else {
                r <= 0.0 || within_rounding(r, rhs[i], gcol, theta)
            }
        })
    }

    /// The tolerance of the multipliers' signs and bounds, `GUESS_DUAL_TOL (1 + max |y|)`.
    fn dual_tol(&self) -> f64 {
        let ymax = self.y[..self.k()]
            .iter()
            .fold(0.0f64, |a, y| a.max(y.abs()));
        GUESS_DUAL_TOL * (1.0 + ymax)
    }
}

/// Whether a row's excess `e` over its bound `r_i` (at `θ`) is rounding: at most
/// [`GUESS_PRIMAL_TOL`] times the magnitude of the row's terms, `|r_i| + Σ |g_ij θ_j|`.
fn within_rounding(e: f64, rhs: f64, gcol: &[f64], theta: &[f64]) -> bool {
    let mag = rhs.abs()
        + gcol
            .iter()
            .zip(theta)
            .map(|(a, b)| (a * b).abs())
            .sum::<f64>();
    e <= GUESS_PRIMAL_TOL * mag
}

impl GuessWork {
    /// The primal-dual active-set update of a guess that failed [`GuessWork::is_kkt_point`]
    /// (no row held at its penalty): the working set less its rows with a negative
    /// multiplier, plus the rows `θ` violates, into `out` (ascending by row). Returns the
    /// number of rows dropped plus added (0: nothing would change).
    pub(super) fn pdas_set(&self, qp: GuessData<'_>, nz: usize, out: &mut Vec<usize>) -> usize {
        let GuessData { g, gt, rhs, .. } = qp;
        out.clear();
        let dual = self.dual_tol();
        let mut changes = 0;
        for (&y, &row) in self.y[..self.k()].iter().zip(&self.set) {
            if y < -dual {
                changes += 1;
            } else {
                out.push(row);
            }
        }
        let theta = &self.theta;
        for i in 0..g.nrows() {
            if self.set.contains(&i) {
                continue;
            }
            let gcol = &gt.as_slice()[i * nz..(i + 1) * nz];
            let r = dot(gcol, theta) - rhs[i];
            if r > 0.0 && !within_rounding(r, rhs[i], gcol, theta) {
                out.push(i);
                changes += 1;
            }
        }
        out.sort_unstable();
        changes
    }
}

/// What [`GuessWork::is_kkt_point`] checks against: the reduced rows `G` (and `Gᵀ`), their
/// right-hand sides, the multipliers' upper bounds (`+∞` for a hard row) and the rows held
/// at their penalty (None: no penalised rows).
#[derive(Clone, Copy)]
pub(super) struct GuessData<'a> {
    pub(super) g: &'a DMatrix<f64>,
    pub(super) gt: &'a DMatrix<f64>,
    pub(super) rhs: &'a [f64],
    pub(super) cap: &'a [f64],
    pub(super) held: Option<&'a [bool]>,
}

/// `x ← Q x` (or `Qᵀ x`) for `Q = H_0 H_1 … H_{k−1}`, the Householder reflections stored in
/// the columns of `m` (nz rows) with their `beta`: `Q x = H_0 (H_1 (… H_{k−1} x))`,
/// `Qᵀ x = H_{k−1} (… H_0 x)`.
pub(super) fn householder_apply(
    m: &[f64],
    beta: &[f64],
    nz: usize,
    k: usize,
    x: &mut [f64],
    transpose: bool,
) {
    let mut step = |j: usize| {
        let v = &m[j * nz + j..(j + 1) * nz];
        let xs = &mut x[j..nz];
        let sdot: f64 = v.iter().zip(xs.iter()).map(|(a, b)| a * b).sum();
        let sc = beta[j] * sdot;
        for (xi, vi) in xs.iter_mut().zip(v) {
            *xi -= sc * vi;
        }
    };
    if transpose {
        (0..k).for_each(&mut step);
    } else {
        (0..k).rev().for_each(&mut step);
    }
}
