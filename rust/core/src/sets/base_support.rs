//! The support function of the base system of an elimination, answered with as few LPs as
//! possible: the touching tests of Fourier–Motzkin (`elimination.rs`) ask it whether
//! `h(c) ≥ limit` for every row a step forms, and its points give the final redundancy
//! removal a witness for each facet.
//!
//! Every LP's maximiser is kept with its optimal basis. A query is settled, cheapest first,
//! by the best value over the points (a lower bound), the bounding box (an upper bound),
//! the basis of the best point if it is optimal for the new objective (non-negative
//! multipliers: that vertex is a maximiser, and `yᵀh_B` the exact value), and only then by
//! an LP started at that point.

use super::Polytope;
use crate::lp::{self, ActiveSet, Phase1, Status};
use crate::tolerances::{LP_MULTIPLIER_TOL, LP_STATIONARY_TOL};
use crate::Result;
use nalgebra::{DMatrix, DVector, Dyn, LU};

/// The support function of the base system, in its coordinates `cols`: of a polytope, or,
/// for the lifted system of a Minkowski sum `{(x, y) : x − y ∈ P, y ∈ Q}`, as
/// `h(c_x, c_y) = h_P(c_x) + h_Q(c_x + c_y)` (two LPs in `n` dimensions, not one in `2n`).
/// The points the LPs return are kept, with their optimal bases: their best value is a
/// lower bound of `h(c)`, and the basis of the best point, where optimal for `c`, gives
/// `h(c)` exactly; between them most queries are settled without an LP.
pub(super) struct BaseSupport<'a> {
    pub(super) cols: Vec<usize>,
    /// A ball `B(centre, radius)` whose projection onto any coordinates lies in the base's
    /// projection onto them (`centre` in the coordinates `cols`).
    centre: Vec<f64>,
    radius: f64,
    /// The polytopes whose support functions add up to `h` (one, or `P` and `Q`).
    parts: Vec<Part<'a>>,
    /// The scale of the comparisons (the largest offset magnitude of the base).
    pub(super) span: f64,
    /// The relative tolerance of the comparisons (the base's redundancy tolerance).
    pub(super) tol: f64,
}

/// One polytope of [`BaseSupport`]: its LP state and the points found so far.
pub(super) struct Part<'a> {
    p: std::borrow::Cow<'a, Polytope>,
    st: ActiveSet,
    /// Points of `p`, row-major.
    points: Vec<f64>,
    /// For each point, the `n` rows of its optimal basis `B` (`H_B x = h_B`), or
    /// `usize::MAX` in the first slot when it has none (an early stop, a face of lower
    /// dimension than a vertex).
    basis: Vec<usize>,
    /// For each point with a basis, the LU factors of `H_Bᵀ`, computed when a query first
    /// tests that basis (then kept), to test it for optimality at a new objective without
    /// an LP.
    factors: Vec<Option<LU<f64, Dyn, Dyn>>>,
    /// Scratch for the multipliers of [`Self::value_at`].
    y: DVector<f64>,
    pub(super) c: Vec<f64>,
    /// The bounding box of `p` (`lo`, `hi`; infinite where `p` is unbounded).
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// The points a [`Part`] keeps at most (the lower bound costs one dot product per point).
const MAX_POINTS: usize = 256;

impl<'a> Part<'a> {
    /// The part of `p` with its bounding box `(lo, hi)`, or with the box found by `2 n`
    /// LPs.
    pub(super) fn new(
        p: std::borrow::Cow<'a, Polytope>,
        bx: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Result<Self> {
        let st = centre_state(&p)?;
        let n = p.dim();
        let known = bx.is_some();
        let (lo, hi) = bx.unwrap_or((vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n]));
        let mut part = Part {
            p,
            st,
            points: Vec::new(),
            basis: Vec::new(),
            factors: Vec::new(),
            y: DVector::zeros(n),
            c: vec![0.0; n],
            lo,
            hi,
        };
        for j in (0..n).filter(|_| !known) {
            for sign in [1.0, -1.0] {
                part.c.fill(0.0);
                part.c[j] = sign;
                let v = part.solve(None)?;
                if sign > 0.0 {
                    part.hi[j] = v;
                } else {
                    part.lo[j] = -v;
                }
            }
        }
        Ok(part)
    }

    /// An upper bound of `h(self.c)` from the bounding box.
    fn upper(&self) -> f64 {
        let mut s = 0.0;
        for j in 0..self.c.len() {
            let v = self.c[j];
            if v > 0.0 {
                s += v * self.hi[j];
            } else if v < 0.0 {
                s += v * self.lo[j];
            }
        }
        s
    }

    /// The best value of `self.c` over the points found so far (`−∞` without points) and
    /// the point that has it.
    pub(super) fn lower(&self) -> (f64, usize) {
        let mut best = (f64::NEG_INFINITY, usize::MAX);
        for (k, x) in self.points.chunks_exact(self.c.len()).enumerate() {
            let v = lp::dot(x, &self.c);
            if v > best.0 {
                best = (v, k);
            }
        }
        best
    }

    /// `h(self.c)` if the basis of point `k` is optimal for `self.c` (its multipliers
    /// `y`, `H_Bᵀ y = c`, are non-negative within the LP's own tolerance and solve that
    /// system to rounding): then the vertex is a maximiser and `h = yᵀh_B`, the value the
    /// LP would polish. `None` when it is not (or has no basis): an LP decides.
    pub(super) fn value_at(&mut self, k: usize) -> Option<f64> {
        let n = self.c.len();
        let rows = self.basis.get(k * n..(k + 1) * n)?;
        if rows[0] == usize::MAX {
            return None;
        }
        let a = &self.p.rows;
        let lu = self.factors[k]
            .get_or_insert_with(|| DMatrix::from_fn(n, n, |i, j| a[rows[j] * n + i]).lu());
        self.y.as_mut_slice().copy_from_slice(&self.c);
        if !lu.solve_mut(&mut self.y) {
            return None;
        }
        let y = self.y.as_slice();
        let cnorm = lp::dot(&self.c, &self.c).sqrt();
        if y.iter()
            .any(|v| !v.is_finite() || *v < -LP_MULTIPLIER_TOL * cnorm)
        {
            return None;
        }
        // the residual of H_Bᵀ y = c, from the unfactored rows: an ill-conditioned basis
        // whose solve lost the digits decides nothing
        let rows = &self.basis[k * n..(k + 1) * n];
        let a = &self.p.rows;
        let mut res = 0.0f64;
        let mut scale = 0.0f64;
        for i in 0..n {
            let mut r = -self.c[i];
            let mut s = self.c[i].abs();
            for (&row, &yj) in rows.iter().zip(y) {
                let t = a[row * n + i] * yj;
                r += t;
                s += t.abs();
            }
            res = res.max(r.abs());
            scale = scale.max(s);
        }
        if res > LP_STATIONARY_TOL * scale.max(cnorm) {
            return None;
        }
        let b = self.p.h_vec.as_slice();
        Some(rows.iter().zip(y).map(|(&i, &yi)| yi * b[i]).sum())
    }

    /// `h(self.c)` from the best point found so far if its basis is optimal, else by an
    /// LP started there ([`Self::solve`]); `lower` is [`Self::lower`]'s answer.
    pub(super) fn value(&mut self, lower: (f64, usize), stop: Option<f64>) -> Result<f64> {
        if lower.1 != usize::MAX {
            if let Some(v) = self.value_at(lower.1) {
                return Ok(v);
            }
            if let Some(t) = stop {
                if lower.0 > t {
                    return Ok(lower.0);
                }
            }
            let n = self.c.len();
            let k = lower.1;
            self.st.reset(&self.points[k * n..(k + 1) * n]);
            if self.basis[k * n] != usize::MAX {
                self.st.w.extend_from_slice(&self.basis[k * n..(k + 1) * n]);
            }
        }
        self.solve(stop)
    }

    /// `h(self.c)` by an LP (`+∞` if unbounded), stopping early above `stop` (then a value
    /// above `stop`, not `h`); the point found is kept.
    fn solve(&mut self, stop: Option<f64>) -> Result<f64> {
        let b = self.p.h_vec.as_slice();
        let v = match self.st.maximize(&self.p.rows, b, None, &self.c, stop)? {
            Status::Unbounded => {
                self.st.w.clear();
                return Ok(f64::INFINITY);
            }
            Status::EarlyStop => lp::dot(&self.st.x, &self.c),
            Status::Optimal => self.st.value(b),
        };
        let n = self.c.len();
        if self.points.len() < MAX_POINTS * n {
            self.points.extend_from_slice(&self.st.x);
            if v.is_finite() && self.st.w.len() == n && self.st.y.len() == n {
                self.basis.extend_from_slice(&self.st.w);
            } else {
                self.basis.push(usize::MAX);
                self.basis.extend(std::iter::repeat_n(0, n - 1));
            }
            self.factors.push(None);
        }
        Ok(v)
    }
}

impl<'a> BaseSupport<'a> {
    /// The support function of `p` (non-empty, bounding box `bx` if known), coordinates
    /// `cols`.
    pub(super) fn of(
        p: Polytope,
        bx: Option<(Vec<f64>, Vec<f64>)>,
        cols: Vec<usize>,
    ) -> Result<Self> {
        let span = p.h_vec.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let tol = p.tol.redundancy;
        let (centre, radius) = ball(&p);
        Ok(BaseSupport {
            cols,
            centre,
            radius,
            parts: vec![Part::new(std::borrow::Cow::Owned(p), bx)?],
            span,
            tol,
        })
    }

    /// The support function of the lifted system of `P ⊕ Q` (both non-empty, dimension
    /// `n`, with their bounding boxes; coordinates `(x, y)`), whose offsets have the scale
    /// `span`.
    pub(super) fn minkowski(
        p: &'a Polytope,
        p_box: (Vec<f64>, Vec<f64>),
        q: &'a Polytope,
        q_box: (Vec<f64>, Vec<f64>),
        span: f64,
    ) -> Result<Self> {
        let n = p.dim();
        // B(c_P, r_P) ⊕ B(c_Q, r_Q) = B(c_P + c_Q, r_P + r_Q) ⊆ P ⊕ Q: the point
        // (x, y) = (c_P + c_Q, c_Q) of the lifted system, with x the kept coordinates
        let ((cp, rp), (cq, rq)) = (ball(p), ball(q));
        let mut centre: Vec<f64> = cp.iter().zip(&cq).map(|(a, b)| a + b).collect();
        centre.extend_from_slice(&cq);
        Ok(BaseSupport {
            cols: (0..2 * n).collect(),
            centre,
            radius: rp + rq,
            parts: vec![
                Part::new(std::borrow::Cow::Borrowed(p), Some(p_box))?,
                Part::new(std::borrow::Cow::Borrowed(q), Some(q_box))?,
            ],
            span,
            tol: p.tol.redundancy,
        })
    }

    /// The ball of the base, projected onto the coordinates `cols`.
    pub(super) fn ball_in(&self, cols: &[usize]) -> (Vec<f64>, f64) {
        let c = cols
            .iter()
            .map(|k| {
                self.cols
                    .iter()
                    .position(|b| b == k)
                    .map_or(0.0, |j| self.centre[j])
            })
            .collect();
        (c, self.radius)
    }

    /// Sets each part's objective for the direction `c` of the base: `c` itself, or for a
    /// sum `c_x` on `P` and `c_x + c_y` on `Q`.
    fn set_objective(&mut self, c: &[f64]) {
        if let [one] = self.parts.as_mut_slice() {
            one.c.copy_from_slice(c);
            return;
        }
        let n = self.parts[0].c.len();
        self.parts[0].c.copy_from_slice(&c[..n]);
        for j in 0..n {
            self.parts[1].c[j] = c[j] + c[n + j];
        }
    }

    /// A point of the base (coordinates `cols`) on its face in direction `c`, as far as the
    /// points found so far show it: in each part the mean of the points within the
    /// tolerance of the best value of `c` (the mean of vertices of a face lies in its
    /// relative interior when they span it), combined as the lifted point
    /// `(p + q, q)` for a sum. `None` without points.
    pub(super) fn face_point(&mut self, c: &[f64]) -> Option<Vec<f64>> {
        let tol = self.tol;
        let span = self.span;
        let mean = |part: &Part<'_>| -> Option<Vec<f64>> {
            let n = part.c.len();
            let (best, k) = part.lower();
            if k == usize::MAX || !best.is_finite() {
                return None;
            }
            let floor = best - tol * best.abs().max(span);
            let mut z = vec![0.0; n];
            let mut count = 0usize;
            for x in part.points.chunks_exact(n) {
                if lp::dot(x, &part.c) >= floor {
                    for (zj, xj) in z.iter_mut().zip(x) {
                        *zj += xj;
                    }
                    count += 1;
                }
            }
            let inv = 1.0 / count as f64;
            Some(z.into_iter().map(|v| v * inv).collect())
        };
        self.set_objective(c);
        if let [one] = self.parts.as_slice() {
            return mean(one);
        }
        let p = mean(&self.parts[0])?;
        let q = mean(&self.parts[1])?;
        let mut z: Vec<f64> = p.iter().zip(&q).map(|(a, b)| a + b).collect();
        z.extend_from_slice(&q);
        Some(z)
    }

    /// Whether `h(c) ≥ limit` (an unbounded direction reaches every limit).
    pub(super) fn reaches(&mut self, c: &[f64], limit: f64) -> Result<bool> {
        self.set_objective(c);
        if let [one] = self.parts.as_mut_slice() {
            let lower = one.lower();
            if lower.0 >= limit {
                return Ok(true);
            }
            if one.upper() < limit {
                return Ok(false);
            }
            return Ok(one.value(lower, Some(limit))? >= limit);
        }
        // h_P(c_x) + h_Q(c_x + c_y)
        let (lp, lq) = (self.parts[0].lower(), self.parts[1].lower());
        if lp.0 + lq.0 >= limit {
            return Ok(true);
        }
        if self.parts[0].upper() + self.parts[1].upper() < limit {
            return Ok(false);
        }
        let hp = self.parts[0].value(lp, None)?;
        if hp == f64::INFINITY {
            return Ok(true);
        }
        Ok(hp + self.parts[1].value(lq, Some(limit - hp))? >= limit)
    }
}

/// The Chebyshev ball of `p` (radius 0 for an empty `p`).
fn ball(p: &Polytope) -> (Vec<f64>, f64) {
    match p.phase1() {
        Ok(Phase1::Feasible { center, radius }) => (center.clone(), *radius),
        _ => (vec![0.0; p.dim()], 0.0),
    }
}

/// An LP state at the Chebyshev centre of `p` (non-empty).
pub(super) fn centre_state(p: &Polytope) -> Result<ActiveSet> {
    Ok(match p.phase1()? {
        Phase1::Feasible { center, .. } => ActiveSet::new(center.clone()),
        Phase1::Infeasible { .. } => ActiveSet::new(vec![0.0; p.dim()]),
    })
}
