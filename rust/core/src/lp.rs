//! Small dense linear programs with exact (polished) answers.
//!
//! The set operations need many tiny LPs of the form
//!
//! ```text
//!     maximise  cᵀx   subject to  H x ≤ h,        x ∈ Rⁿ (free),
//! ```
//!
//! with `n` ≤ ~10 and `m` up to a few hundred rows. An interior-point method
//! leaves errors of order 1e-9 in the optimal value; here the LP is solved by a
//! dense **primal active-set (simplex) method** that walks over faces of the
//! feasible set and ends on an optimal face described by a working set `W` of
//! linearly independent active rows, with multipliers `y_W ≥ 0`,
//! `H_Wᵀ y_W = c`. The answer is then **polished**: the optimal point is the
//! exact solution of `H_W x = h_W` (nearest to the iterate) and the optimal
//! value is evaluated as `y_Wᵀ h_W`, which agrees with an exact computation to
//! rounding (about 1e-15 relative for well-conditioned vertices).
//!
//! * An infeasible LP returns a Farkas certificate `y ≥ 0`, `yᵀH = 0`,
//!   `yᵀh < 0` (from the multipliers of the phase-1 problem, which is the
//!   Chebyshev-ball LP `max r s.t. H_i x + ‖H_i‖ r ≤ h_i`).
//! * An unbounded LP returns a feasible point and a ray `d` with `H d ≤ 0`,
//!   `cᵀd > 0`.
//!
//! The method accepts a warm start (a feasible point and its active rows),
//! which the redundancy removal and batched support functions use. Degenerate
//! stalls switch to Bland's rule, which rules out cycling.

use crate::check;
use crate::tolerances::{
    LP_DEPENDENCE_TOL, LP_MULTIPLIER_TOL, LP_RATIO_DIRECTION_TOL, LP_RATIO_TIE_TOL,
    LP_STATIONARY_TOL,
};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// Status of one active-set run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Status {
    /// Optimal face reached; multipliers in the state are non-negative.
    Optimal,
    /// The objective is unbounded along the state's `ray`.
    Unbounded,
    /// The objective exceeded the caller's threshold at a feasible point.
    EarlyStop,
}

/// Working data of the active-set method: the iterate, its working set and
/// scratch space (kept between calls so that batches allocate nothing).
#[derive(Clone, Debug)]
pub(crate) struct ActiveSet {
    n: usize,
    /// Current (feasible) point.
    pub x: Vec<f64>,
    /// Working set: indices of active, linearly independent rows.
    pub w: Vec<usize>,
    /// Multipliers of the working-set rows at the last optimality check.
    pub y: Vec<f64>,
    /// Ray of unboundedness, valid after `Status::Unbounded`.
    pub ray: Vec<f64>,
    /// Length of the prefix of `w` whose rows `q`/`r` hold factored. Gram–Schmidt's column
    /// `k` depends on rows `0..=k` only, so a row pushed at the end or dropped at position
    /// `l` costs the columns from there on, not the whole working set (bit for bit the same
    /// factors as a full refactorisation).
    factored: usize,
    q: Vec<f64>,
    r: Vec<f64>,
    p: Vec<f64>,
    tmp: Vec<f64>,
}

/// `aᵀb`, one running sum (the LPs' decisions and the set code share this rounding).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl ActiveSet {
    /// A state at point `x` with an empty working set.
    pub fn new(x: Vec<f64>) -> Self {
        let n = x.len();
        ActiveSet {
            n,
            x,
            w: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            ray: vec![0.0; n],
            factored: 0,
            q: vec![0.0; n * n],
            r: vec![0.0; n * n],
            p: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }

    /// Re-start from point `x` with an empty working set.
    pub fn reset(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
        self.w.clear();
    }

    /// Gram–Schmidt QR of the working-set rows: `H_Wᵀ = Q R`, from the first row not yet
    /// factored on. Rows that are numerically dependent on earlier ones are dropped from `W`.
    fn factor(&mut self, a: &[f64]) {
        let n = self.n;
        // columns of Q and R are indexed like W (a dependent row leaves W), so k == idx
        let mut k = self.factored.min(self.w.len());
        let mut idx = k;
        while idx < self.w.len() {
            if k >= n {
                // at most n independent rows: the rest are dependent by counting
                self.w.truncate(idx);
                break;
            }
            let row = &a[self.w[idx] * n..(self.w[idx] + 1) * n];
            let norm0 = dot(row, row).sqrt();
            self.tmp.copy_from_slice(row);
            // two passes of modified Gram–Schmidt ("twice is enough")
            for l in 0..k {
                self.r[l * n + k] = 0.0;
            }
            for _ in 0..2 {
                for l in 0..k {
                    let ql = &self.q[l * n..(l + 1) * n];
                    let s = dot(ql, &self.tmp);
                    self.r[l * n + k] += s;
                    for (t, qv) in self.tmp.iter_mut().zip(ql) {
                        *t -= s * qv;
                    }
                }
            }
            let rkk = dot(&self.tmp, &self.tmp).sqrt();
            // a NaN residual (non-finite data) counts as dependent
            if rkk.is_nan() || rkk <= LP_DEPENDENCE_TOL * norm0.max(f64::MIN_POSITIVE) {
                self.w.remove(idx);
                continue;
            }
            self.r[k * n + k] = rkk;
            for (qv, t) in self.q[k * n..(k + 1) * n].iter_mut().zip(&self.tmp) {
                *qv = t / rkk;
            }
            k += 1;
            idx += 1;
        }
        self.factored = self.w.len();
    }

    /// Moves `x` onto the working-set hyperplanes: `x ← x + Q z`, `Rᵀ z = h_W − H_W x`.
    fn project(&mut self, a: &[f64], b: &[f64]) {
        let n = self.n;
        let k = self.w.len();
        // forward substitution Rᵀ z = δ  (R upper triangular, stored r[l*n + j] = R_{l j})
        for j in 0..k {
            let row = &a[self.w[j] * n..(self.w[j] + 1) * n];
            let mut s = b[self.w[j]] - dot(row, &self.x);
            for l in 0..j {
                s -= self.r[l * n + j] * self.tmp[l];
            }
            self.tmp[j] = s / self.r[j * n + j];
        }
        for l in 0..k {
            let z = self.tmp[l];
            for (xv, qv) in self.x.iter_mut().zip(&self.q[l * n..(l + 1) * n]) {
                *xv += z * qv;
            }
        }
    }

    /// `p = c − Q Qᵀ c` and the coefficients `Qᵀc` (in `tmp`).
    fn project_objective(&mut self, c: &[f64]) {
        let n = self.n;
        let k = self.w.len();
        self.p.copy_from_slice(c);
        for l in 0..k {
            self.tmp[l] = 0.0;
        }
        for _ in 0..2 {
            for l in 0..k {
                let ql = &self.q[l * n..(l + 1) * n];
                let s = dot(ql, &self.p);
                self.tmp[l] += s;
                for (pv, qv) in self.p.iter_mut().zip(ql) {
                    *pv -= s * qv;
                }
            }
        }
    }

    /// Multipliers: back substitution `R y = Qᵀ c` (with `Qᵀc` in `tmp`).
    fn multipliers(&mut self) {
        let n = self.n;
        let k = self.w.len();
        self.y.clear();
        self.y.resize(k, 0.0);
        for l in (0..k).rev() {
            let mut s = self.tmp[l];
            for j in l + 1..k {
                s -= self.r[l * n + j] * self.y[j];
            }
            self.y[l] = s / self.r[l * n + l];
        }
    }

    /// Polished objective value `y_Wᵀ h_W` (valid after `Status::Optimal`).
    pub fn value(&self, b: &[f64]) -> f64 {
        self.w.iter().zip(&self.y).map(|(&i, &yi)| yi * b[i]).sum()
    }

    /// Magnitude `Σ |y_i h_i|` of the terms of [`Self::value`] (its scale).
    pub fn value_scale(&self, b: &[f64]) -> f64 {
        self.w
            .iter()
            .zip(&self.y)
            .map(|(&i, &yi)| (yi * b[i]).abs())
            .sum()
    }

    /// Maximises `cᵀx` over `{x : a_i x ≤ b_i, i enabled}` from the current
    /// (feasible) state. `a` is row-major `m × n`. With `stop_above = Some(t)`
    /// the run stops as soon as a feasible iterate has `cᵀx > t`.
    ///
    /// # Errors
    /// [`Error::Solver`] when the iteration limit is hit (it should not be).
    pub fn maximize(
        &mut self,
        a: &[f64],
        b: &[f64],
        enabled: Option<&[bool]>,
        c: &[f64],
        stop_above: Option<f64>,
    ) -> Result<Status> {
        match enabled {
            None => self.run(a, b, RowSel::All, c, stop_above),
            Some(mask) => self.run(a, b, RowSel::Mask(mask), c, stop_above),
        }
    }

    /// As [`Self::maximize`] over the rows listed in `rows` only (cost per
    /// iteration proportional to `rows.len()`, not to `m`).
    pub fn maximize_rows(
        &mut self,
        a: &[f64],
        b: &[f64],
        rows: &[usize],
        c: &[f64],
        stop_above: Option<f64>,
    ) -> Result<Status> {
        self.run(a, b, RowSel::List(rows), c, stop_above)
    }

    fn run(
        &mut self,
        a: &[f64],
        b: &[f64],
        sel: RowSel<'_>,
        c: &[f64],
        stop_above: Option<f64>,
    ) -> Result<Status> {
        let n = self.n;
        let m = match sel {
            RowSel::List(l) => l.len(),
            _ => b.len(),
        };
        let cnorm = dot(c, c).sqrt();
        // the caller may have set `w` (a warm start): factor it whole
        self.factored = 0;
        match sel {
            RowSel::All => {}
            RowSel::Mask(en) => self.w.retain(|&i| en[i]),
            RowSel::List(l) => self.w.retain(|i| l.contains(i)),
        }
        let limit = 50 * (m + n) + 100;
        let mut degenerate = 0usize;
        // rows that entered but that the factorisation then dropped as dependent on the
        // working set: kept out of the ratio test until the iterate moves or the working set
        // loses a row. Without this, a row whose step component a_iᵀp lies between the
        // ratio test's and the factorisation's thresholds re-enters with t = 0 forever
        // (a degenerate vertex of a Minkowski sum did: 2050 iterations, then SolverError).
        let mut rejected: Vec<usize> = Vec::new();
        let mut entered: Option<usize> = None;
        for _ in 0..limit {
            let bland = degenerate > 2 * n + 5;
            self.factor(a);
            if let Some(i) = entered.take() {
                if !self.w.contains(&i) {
                    rejected.push(i);
                }
            }
            self.project(a, b);
            if let Some(t) = stop_above {
                if dot(c, &self.x) > t {
                    return Ok(Status::EarlyStop);
                }
            }
            self.project_objective(c);
            let pnorm = dot(&self.p, &self.p).sqrt();
            if pnorm <= LP_STATIONARY_TOL * cnorm || cnorm == 0.0 {
                self.multipliers();
                // choose a row to drop: most negative multiplier, or the lowest
                // index among negative ones under Bland's rule
                let ytol = LP_MULTIPLIER_TOL * cnorm.max(f64::MIN_POSITIVE);
                let mut drop: Option<usize> = None;
                for (l, &yl) in self.y.iter().enumerate() {
                    if yl < -ytol {
                        drop = match drop {
                            None => Some(l),
                            Some(d) => {
                                if bland {
                                    if self.w[l] < self.w[d] {
                                        Some(l)
                                    } else {
                                        Some(d)
                                    }
                                } else if yl < self.y[d] {
                                    Some(l)
                                } else {
                                    Some(d)
                                }
                            }
                        };
                    }
                }
                match drop {
                    None => return Ok(Status::Optimal),
                    Some(l) => {
                        self.w.remove(l);
                        self.factored = self.factored.min(l);
                        rejected.clear();
                        continue;
                    }
                }
            }
            // ratio test along d = p
            let dn = pnorm;
            let mut best: Option<(usize, f64, f64)> = None; // (row, t, a_i·d)
            for ii in 0..m {
                let i = match sel {
                    RowSel::All => ii,
                    RowSel::Mask(en) => {
                        if !en[ii] {
                            continue;
                        }
                        ii
                    }
                    RowSel::List(l) => l[ii],
                };
                let row = &a[i * n..(i + 1) * n];
                let ad = dot(row, &self.p);
                if ad <= LP_RATIO_DIRECTION_TOL * dn {
                    continue;
                }
                if self.w.contains(&i) || rejected.contains(&i) {
                    continue;
                }
                let slack = (b[i] - dot(row, &self.x)).max(0.0);
                let t = slack / ad;
                best = match best {
                    None => Some((i, t, ad)),
                    Some((bi, bt, bad)) => {
                        let tie = (t - bt).abs() <= LP_RATIO_TIE_TOL * (t.abs() + bt.abs())
                            || (t == 0.0 && bt == 0.0);
                        if tie {
                            if bland {
                                Some((bi, bt, bad))
                            } else if ad > bad {
                                Some((i, t, ad))
                            } else {
                                Some((bi, bt, bad))
                            }
                        } else if t < bt {
                            Some((i, t, ad))
                        } else {
                            Some((bi, bt, bad))
                        }
                    }
                };
            }
            match best {
                None => {
                    self.ray.copy_from_slice(&self.p);
                    return Ok(Status::Unbounded);
                }
                Some((i, t, _)) => {
                    if t == 0.0 {
                        degenerate += 1;
                    } else {
                        degenerate = 0;
                        rejected.clear();
                    }
                    for (xv, pv) in self.x.iter_mut().zip(&self.p) {
                        *xv += t * pv;
                    }
                    self.w.push(i);
                    entered = Some(i);
                }
            }
        }
        Err(Error::Solver {
            context: "dense active-set LP".into(),
            status: format!("iteration limit {limit} reached"),
        })
    }
}

/// Which rows an active-set run sees.
#[derive(Clone, Copy)]
enum RowSel<'a> {
    All,
    Mask(&'a [bool]),
    List(&'a [usize]),
}

/// Outcome of the phase-1 (Chebyshev ball) problem.
#[derive(Clone, Debug)]
pub(crate) enum Phase1 {
    /// A point and the radius of the largest ball around it (`+inf` when the
    /// set contains arbitrarily large balls).
    Feasible {
        /// Centre (a Chebyshev centre when `radius` is finite).
        center: Vec<f64>,
        /// Radius (≥ 0, possibly `+inf`).
        radius: f64,
    },
    /// Empty: Farkas certificate over all rows (zeros on disabled rows).
    Infeasible {
        /// y ≥ 0, yᵀH = 0, yᵀh < 0.
        certificate: Vec<f64>,
    },
}

/// Solves `max r s.t. H_i x + ‖H_i‖ r ≤ h_i` for row-major `a` (`m × n`,
/// rows expected of unit norm) over the enabled rows. `feas_tol` is the
/// relative emptiness tolerance.
pub(crate) fn phase1(
    a: &[f64],
    b: &[f64],
    n: usize,
    enabled: Option<&[bool]>,
    feas_tol: f64,
) -> Result<Phase1> {
    let m = b.len();
    let n1 = n + 1;
    let mut aug = vec![0.0; m * n1];
    let mut rmin = f64::INFINITY;
    for i in 0..m {
        let row = &a[i * n..(i + 1) * n];
        let nrm = dot(row, row).sqrt();
        aug[i * n1..i * n1 + n].copy_from_slice(row);
        aug[i * n1 + n] = nrm;
        let on = enabled.map(|e| e[i]).unwrap_or(true);
        if on && nrm > 0.0 {
            rmin = rmin.min(b[i] / nrm);
        } else if on && b[i] < 0.0 {
            let mut cert = vec![0.0; m];
            cert[i] = 1.0;
            return Ok(Phase1::Infeasible { certificate: cert });
        }
    }
    if !rmin.is_finite() {
        // no (non-zero) rows: the whole space
        return Ok(Phase1::Feasible {
            center: vec![0.0; n],
            radius: f64::INFINITY,
        });
    }
    let mut x0 = vec![0.0; n1];
    x0[n] = rmin;
    let mut st = ActiveSet::new(x0);
    let mut c = vec![0.0; n1];
    c[n] = 1.0;
    match st.maximize(&aug, b, enabled, &c, None)? {
        Status::Optimal | Status::EarlyStop => {
            let r = st.value(b);
            let scale = st.value_scale(b);
            if r < -feas_tol * scale {
                let mut cert = vec![0.0; m];
                for (&i, &yi) in st.w.iter().zip(&st.y) {
                    cert[i] = yi.max(0.0);
                }
                return Ok(Phase1::Infeasible { certificate: cert });
            }
            let center = st.x[..n].to_vec();
            Ok(Phase1::Feasible {
                center,
                radius: r.max(0.0),
            })
        }
        Status::Unbounded => {
            let dr = st.ray[n];
            let r = st.x[n];
            let xscale = st.x[..n].iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let bscale = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let t = if dr > 0.0 {
                ((-r).max(0.0) + xscale.max(bscale)) / dr
            } else {
                0.0
            };
            let center: Vec<f64> = (0..n).map(|j| st.x[j] + t * st.ray[j]).collect();
            Ok(Phase1::Feasible {
                center,
                radius: f64::INFINITY,
            })
        }
    }
}

/// Outcome of [`maximize`].
#[derive(Clone, Debug, PartialEq)]
pub enum LpOutcome {
    /// Optimal solution, polished onto its active rows.
    Optimal {
        /// Maximiser (exact solution of the active rows).
        x: DVector<f64>,
        /// Optimal value `y_Wᵀ h_W`.
        value: f64,
        /// Indices of the active rows defining the optimal face.
        active: Vec<usize>,
        /// Full dual vector `y ≥ 0` (length `m`) with `Hᵀ y = c`.
        multipliers: DVector<f64>,
    },
    /// The objective is unbounded above.
    Unbounded {
        /// A feasible point.
        point: DVector<f64>,
        /// A ray `d` with `H d ≤ 0` and `cᵀd > 0`.
        ray: DVector<f64>,
    },
    /// The constraints are inconsistent.
    Infeasible {
        /// Farkas certificate `y ≥ 0`, `yᵀH = 0`, `yᵀh < 0` (length `m`).
        certificate: DVector<f64>,
    },
}

/// Maximises `cᵀx` subject to `H x ≤ h` (dense, `H` is `m × n`), exactly.
///
/// Rows are normalised internally, each in its own scale (multipliers are reported for the
/// rows as given); exactly zero rows with `h_i ≥ 0` are ignored, a zero row with `h_i < 0`
/// makes the problem infeasible. Feasibility is decided with the relative
/// tolerance `1e-9` of [`crate::tolerances::Tolerances::default`].
///
/// # Errors
/// [`Error::DimensionMismatch`] for inconsistent shapes or `n = 0`,
/// [`Error::NonFinite`] for NaN/inf entries, [`Error::Overflow`] if a normalised offset
/// or the optimum is not representable, [`Error::Solver`] if the iteration limit is hit.
pub fn maximize(h_mat: &DMatrix<f64>, h_vec: &DVector<f64>, c: &DVector<f64>) -> Result<LpOutcome> {
    let (m, n) = h_mat.shape();
    if n == 0 {
        return Err(Error::dim("H", "at least one column", format!("({m}, 0)")));
    }
    check::length("h", h_vec.len(), m)?;
    check::length("c", c.len(), n)?;
    check::finite_matrix("H", h_mat)?;
    check::finite("h", h_vec.as_slice())?;
    check::finite("c", c.as_slice())?;
    let tol = crate::tolerances::Tolerances::default();
    let mut a = vec![0.0; m * n];
    let mut b = vec![0.0; m];
    let mut norms = vec![0.0; m];
    let mut enabled = vec![true; m];
    for i in 0..m {
        // each row in its own scale: only an exactly zero row is a zero row
        let nrm = check::row_norm(h_mat.row(i).iter());
        norms[i] = nrm;
        if nrm == 0.0 {
            enabled[i] = false;
            if h_vec[i] < 0.0 {
                let mut cert = DVector::zeros(m);
                cert[i] = 1.0;
                return Ok(LpOutcome::Infeasible { certificate: cert });
            }
            continue;
        }
        for j in 0..n {
            a[i * n + j] = h_mat[(i, j)] / nrm;
        }
        b[i] = h_vec[i] / nrm;
    }
    check::no_overflow("LP (normalised offsets)", &b)?;
    match phase1(&a, &b, n, Some(&enabled), tol.feasibility)? {
        Phase1::Infeasible { certificate } => {
            let cert = DVector::from_iterator(
                m,
                (0..m).map(|i| {
                    if enabled[i] {
                        certificate[i] / norms[i]
                    } else {
                        0.0
                    }
                }),
            );
            Ok(LpOutcome::Infeasible { certificate: cert })
        }
        Phase1::Feasible { center, .. } => {
            let mut st = ActiveSet::new(center);
            let cs: Vec<f64> = c.iter().copied().collect();
            match st.maximize(&a, &b, Some(&enabled), &cs, None)? {
                Status::Unbounded => Ok(LpOutcome::Unbounded {
                    point: DVector::from_vec(st.x.clone()),
                    ray: DVector::from_vec(st.ray.clone()),
                }),
                _ => {
                    let value = st.value(&b);
                    check::no_overflow("LP optimum", std::iter::once(&value).chain(&st.x))?;
                    let mut y = DVector::zeros(m);
                    for (&i, &yi) in st.w.iter().zip(&st.y) {
                        y[i] = yi.max(0.0) / norms[i];
                    }
                    Ok(LpOutcome::Optimal {
                        x: DVector::from_vec(st.x.clone()),
                        value,
                        active: st.w.clone(),
                        multipliers: y,
                    })
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// The factors the LP updates incrementally (a row dropped at `l` refactors from `l`, a
    /// row pushed refactors only its column) are bit for bit those of a whole refactorisation
    /// of the final working set, after runs that warm start from each other's working sets.
    #[test]
    fn incremental_factors_equal_a_full_refactorisation() {
        let mut rng = SplitMix64(2025);
        for n in [2usize, 3, 5, 8] {
            let m = 6 * n;
            let mut a = vec![0.0; m * n];
            let mut b = vec![0.0; m];
            for i in 0..m {
                let row = rng.unit(n);
                a[i * n..(i + 1) * n].copy_from_slice(row.as_slice());
                b[i] = rng.range(0.5, 1.5);
            }
            let mut st = ActiveSet::new(vec![0.0; n]);
            let mut checked = 0;
            for _ in 0..40 {
                let c = rng.unit(n);
                let status = st.maximize(&a, &b, None, c.as_slice(), None).unwrap();
                assert_eq!(status, Status::Optimal);
                let k = st.w.len();
                let (q, r) = (st.q.clone(), st.r.clone());
                st.factored = 0;
                st.factor(&a);
                assert_eq!(st.w.len(), k);
                for col in 0..k {
                    assert_eq!(q[col * n..(col + 1) * n], st.q[col * n..(col + 1) * n]);
                    for l in 0..=col {
                        assert_eq!(r[l * n + col].to_bits(), st.r[l * n + col].to_bits());
                    }
                }
                checked += k;
            }
            assert!(
                checked >= 40 * (n - 1),
                "too few working-set rows checked: {checked}"
            );
        }
    }
}
