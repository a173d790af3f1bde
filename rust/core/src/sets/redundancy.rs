//! Redundancy removal: [`Polytope::minimal`] and [`Polytope::minimal_indices`].
//!
//! In coordinates centred at the Chebyshev centre (so that results do not depend on
//! translation), four passes, cheapest first, each deciding some rows for good:
//!
//! 1. **duplicates**: rows with the same (normalised) normal, found by hashing; the one
//!    with the smallest offset stays;
//! 2. **bounding box**: a row that does not cut the bounding box of `P` is redundant;
//!    then, where the caller has them, **witnesses**: a known point of `P` on a row's
//!    plane and clear of every other row proves that row a facet (Fourier–Motzkin has
//!    such points from its LPs);
//! 3. **ray shooting** from the centre: a row first hit by a ray, with a margin to the
//!    second hit, is a facet (irredundant);
//! 4. **one LP per remaining row**, warm-started (at the row's witness if it has one), over
//!    a pool of rows grown by constraint generation.
//!
//! Every comparison uses the relative redundancy tolerance of
//! [`crate::tolerances::Tolerances`] against `max(|h_i'|, ρ)` (`h_i'` the offset from the
//! centre, `ρ` the Chebyshev radius), so that results do not depend on scale or row order.

use super::Polytope;
use crate::lp::{self, ActiveSet, Phase1, Status};
use crate::rng::SplitMix64;
use crate::tolerances::RAY_CERTIFICATE_TOL;
use crate::Result;
use nalgebra::{DMatrix, DVector};

/// A bounding box `(lo, hi)`, infinite where unbounded.
pub(super) type BoundingBox = (Vec<f64>, Vec<f64>);

impl Polytope {
    /// The polytope restricted to the rows `idx` (in that order).
    pub(crate) fn select_rows(&self, idx: &[usize]) -> Polytope {
        let n = self.dim();
        let mut hm = DMatrix::zeros(idx.len(), n);
        let mut hv = DVector::zeros(idx.len());
        for (r, &i) in idx.iter().enumerate() {
            hm.row_mut(r).copy_from(&self.h_mat.row(i));
            hv[r] = self.h_vec[i];
        }
        Self::from_normalised(hm, hv, self.tol)
    }

    /// Irredundant representation: the rows of [`Polytope::minimal_indices`],
    /// in their original order.
    ///
    /// # Errors
    /// As [`Polytope::minimal_indices`].
    pub fn minimal(&self) -> Result<Polytope> {
        let idx = self.minimal_indices()?;
        Ok(self.irredundant_subset(&idx))
    }

    /// The rows `idx` of an irredundant form of `P` (the same set): the result keeps `P`'s
    /// Chebyshev ball, so its phase-1 LP is not solved again.
    fn irredundant_subset(&self, idx: &[usize]) -> Polytope {
        let out = self.select_rows(idx);
        if let Some(ball) = self.phase1.get() {
            let _ = out.phase1.set(ball.clone());
        }
        out
    }

    /// Indices (ascending) of the rows an irredundant representation keeps.
    ///
    /// Row `i` is redundant when `max{H_i x : x satisfies the other kept rows}
    /// ≤ h_i + redundancy · s_i`, with `s_i = max(|h_i'|, ρ)` measured in
    /// coordinates centred at the Chebyshev centre (`h_i'` the offset there,
    /// `ρ` the Chebyshev radius). Of identical rows (same normal) the one with
    /// the smallest offset is kept (the first of those equal within the
    /// redundancy tolerance). An empty polytope has no irredundant form: it is an error
    /// carrying the Farkas certificate (whose support is an infeasible subsystem).
    ///
    /// # Errors
    /// [`Error::EmptySet`](crate::Error::EmptySet) with the certificate if `P` is empty;
    /// [`Error::Solver`](crate::Error::Solver) if an LP hits its iteration limit.
    pub fn minimal_indices(&self) -> Result<Vec<usize>> {
        let m = self.n_facets();
        if m == 0 {
            return Ok(vec![]);
        }
        let (center, radius) = self.inscribed_ball()?;
        Ok(self.irredundant_rows(&center, radius, true, &[])?.0)
    }

    /// The Chebyshev ball `(centre, radius)` redundancy removal starts from; an empty `P`
    /// has no irredundant form: an error carrying the Farkas certificate.
    fn inscribed_ball(&self) -> Result<(Vec<f64>, f64)> {
        match self.phase1()? {
            Phase1::Infeasible { certificate } => Err(crate::Error::EmptySet {
                context: "irredundant form of an empty polytope".into(),
                stage: None,
                facet: None,
                certificate: Some(certificate.clone()),
            }),
            Phase1::Feasible { center, radius } => Ok((center.clone(), *radius)),
        }
    }

    /// [`Polytope::minimal`] and the bounding box `(lo, hi)` of `P` that its bounding-box
    /// pass computed (infinite where `P` is unbounded).
    ///
    /// # Errors
    /// As [`Polytope::minimal_indices`].
    pub(super) fn minimal_and_box(&self) -> Result<(Polytope, Vec<f64>, Vec<f64>)> {
        let n = self.dim();
        if self.n_facets() == 0 {
            return Ok((
                self.clone(),
                vec![f64::NEG_INFINITY; n],
                vec![f64::INFINITY; n],
            ));
        }
        let (center, radius) = self.inscribed_ball()?;
        let (idx, bx) = self.irredundant_rows(&center, radius, true, &[])?;
        let (mut lo, mut hi) = bx.unwrap_or((vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n]));
        for j in 0..n {
            lo[j] += center[j];
            hi[j] += center[j];
        }
        Ok((self.irredundant_subset(&idx), lo, hi))
    }

    /// [`Polytope::minimal_indices`] from a known ball `B(center, radius) ⊆ P`
    /// (`radius > 0`, not necessarily the largest: the tolerances are measured from it),
    /// without the bounding-box pass if `box_pass` is false (for rows known to touch `P`,
    /// which that pass never drops). With the pass, also the box it found, relative to
    /// `center`. `witnesses[i]`, where given, is a point of `P` believed to lie on the plane
    /// of row `i` in the relative interior of its face: if it does, with a margin, row `i`
    /// is a facet without an LP ([`Redundancy::certify_by_points`]; a wrong belief only
    /// costs the LP).
    ///
    /// # Errors
    /// [`Error::Solver`](crate::Error::Solver) if an LP hits its iteration limit.
    pub(super) fn irredundant_rows(
        &self,
        center: &[f64],
        radius: f64,
        box_pass: bool,
        witnesses: &[Option<Vec<f64>>],
    ) -> Result<(Vec<usize>, Option<BoundingBox>)> {
        let m = self.n_facets();
        let mut pass = Redundancy::new(self, center, radius);
        pass.drop_duplicates();
        let bx = if box_pass {
            Some(pass.drop_outside_box()?)
        } else {
            None
        };
        pass.certify_by_points(center, witnesses);
        if radius > 0.0 {
            pass.certify_by_rays();
        }
        pass.decide_by_lps(center, witnesses)?;
        Ok(((0..m).filter(|&i| pass.enabled[i]).collect(), bx))
    }
}

/// The state of one redundancy removal: rows relative to the Chebyshev centre, which rows
/// are still in (`enabled`) and which are decided for good.
struct Redundancy<'a> {
    /// Normalised rows, row-major (`m × n`).
    a: &'a [f64],
    /// Offsets relative to the Chebyshev centre.
    b: Vec<f64>,
    m: usize,
    n: usize,
    /// The Chebyshev radius (the largest offset for a flat or unbounded-radius `P`).
    rho: f64,
    /// The redundancy tolerance.
    tol: f64,
    enabled: Vec<bool>,
    decided: Vec<bool>,
}

impl<'a> Redundancy<'a> {
    fn new(p: &'a Polytope, center: &[f64], radius: f64) -> Self {
        let (m, n) = (p.n_facets(), p.dim());
        let a = p.rows.as_slice();
        let b: Vec<f64> = (0..m)
            .map(|i| p.h_vec[i] - lp::dot(&a[i * n..(i + 1) * n], center))
            .collect();
        let bmax = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let rho = if radius.is_finite() && radius > 0.0 {
            radius
        } else {
            bmax
        };
        Self {
            a,
            b,
            m,
            n,
            rho,
            tol: p.tol.redundancy,
            enabled: vec![true; m],
            decided: vec![false; m],
        }
    }

    fn row(&self, i: usize) -> &'a [f64] {
        &self.a[i * self.n..(i + 1) * self.n]
    }

    /// The slack a comparison on row `i` accepts: `tol · max(|h_i'|, ρ)`.
    fn thresh(&self, i: usize) -> f64 {
        self.tol * self.b[i].abs().max(self.rho)
    }

    fn drop(&mut self, i: usize) {
        self.enabled[i] = false;
        self.decided[i] = true;
    }

    /// Pass 1: of rows with the same normal (rounded to a 2⁻⁴⁰ grid) keep the smallest
    /// offset, the first of those equal within the tolerance. The rows are sorted by their
    /// rounded normals (then by index), so each group of equal normals is met in index order.
    fn drop_duplicates(&mut self) {
        let (m, n) = (self.m, self.n);
        let keys: Vec<i64> = self
            .a
            .iter()
            .map(|v| (v * 1_099_511_627_776.0).round() as i64)
            .collect();
        let key = |i: usize| &keys[i * n..(i + 1) * n];
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_unstable_by(|&i, &j| key(i).cmp(key(j)).then(i.cmp(&j)));
        let mut g = 0;
        while g < m {
            let mut end = g + 1;
            while end < m && key(order[end]) == key(order[g]) {
                end += 1;
            }
            // the kept row of the group so far, as the hashing pass kept it
            let mut j = order[g];
            for &i in &order[g + 1..end] {
                if self.b[i] < self.b[j] - self.thresh(j) {
                    self.drop(j);
                    j = i;
                } else {
                    self.drop(i);
                }
            }
            g = end;
        }
    }

    /// Pass 2: a row strictly inside the bounding box of the enabled rows is never active
    /// on `P` (the box was computed with row `i` present, so touching proves nothing).
    fn drop_outside_box(&mut self) -> Result<BoundingBox> {
        let n = self.n;
        let mut lo = vec![f64::NEG_INFINITY; n];
        let mut hi = vec![f64::INFINITY; n];
        let mut st = ActiveSet::new(vec![0.0; n]);
        let mut c = vec![0.0; n];
        // the vertices found so far (row-major) with their working sets (`n` slots each,
        // `usize::MAX` past the end): each LP starts at the best of them for its objective
        // (the previous LP's end is often the far side of the box)
        let mut points: Vec<f64> = Vec::with_capacity(2 * n * n);
        let mut sets: Vec<usize> = Vec::with_capacity(2 * n * n);
        for j in 0..n {
            for (sign, target) in [(1.0, &mut hi), (-1.0, &mut lo)] {
                c.fill(0.0);
                c[j] = sign;
                let best = points
                    .chunks_exact(n)
                    .enumerate()
                    .max_by(|(_, p), (_, q)| (sign * p[j]).total_cmp(&(sign * q[j])));
                if let Some((k, x)) = best {
                    st.reset(x);
                    let w = &sets[k * n..(k + 1) * n];
                    st.w.extend(w.iter().copied().take_while(|&i| i != usize::MAX));
                }
                let v = match st.maximize(self.a, &self.b, Some(&self.enabled), &c, None)? {
                    Status::Unbounded => {
                        st.w.clear();
                        f64::INFINITY
                    }
                    _ => {
                        points.extend_from_slice(&st.x);
                        sets.extend_from_slice(&st.w);
                        sets.extend(std::iter::repeat_n(usize::MAX, n - st.w.len()));
                        st.value(&self.b)
                    }
                };
                target[j] = sign * v;
            }
        }
        for i in 0..self.m {
            if self.decided[i] {
                continue;
            }
            let row = self.row(i);
            let mut bm = 0.0;
            for j in 0..n {
                let v = if row[j] > 0.0 {
                    row[j] * hi[j]
                } else if row[j] < 0.0 {
                    row[j] * lo[j]
                } else {
                    0.0
                };
                bm += v;
            }
            if bm.is_finite() && bm < self.b[i] - self.thresh(i) {
                self.drop(i);
            }
        }
        Ok((lo, hi))
    }

    /// Pass 2½: row `i` is a facet if its witness `z` (a point of `P`, absolute
    /// coordinates) lies on the row's plane within the row's threshold and strictly inside
    /// every other enabled row, with room for the step `z' = z + δ aᵢ`,
    /// `δ = max(bᵢ − aᵢz, 0) + 2·thresh(i)`: `z'` then satisfies every other row by more
    /// than its threshold and violates row `i` by more than its own, so removing row `i`
    /// enlarges `P` beyond the tolerance (the LP of pass 4 would find such a point). A
    /// duplicate of row `i` (dropped by pass 1 unless it is row `i` itself) is the only
    /// row whose plane can hold a relative-interior point of a facet.
    fn certify_by_points(&mut self, center: &[f64], witnesses: &[Option<Vec<f64>>]) {
        let (m, n) = (self.m, self.n);
        let mut zc = vec![0.0; n];
        for (i, w) in witnesses.iter().enumerate().take(m) {
            let Some(z) = w else { continue };
            if self.decided[i] || !self.enabled[i] {
                continue;
            }
            for j in 0..n {
                zc[j] = z[j] - center[j];
            }
            let ai = self.row(i);
            let gap = self.b[i] - lp::dot(ai, &zc);
            if gap.abs() > self.thresh(i) {
                continue;
            }
            let delta = gap.max(0.0) + 2.0 * self.thresh(i);
            let clear = (0..m).all(|k| {
                k == i
                    || !self.enabled[k]
                    || self.b[k]
                        - lp::dot(self.row(k), &zc)
                        - delta * lp::dot(self.row(k), ai).max(0.0)
                        > self.thresh(k)
            });
            if clear {
                self.decided[i] = true;
            }
        }
    }

    /// Pass 3: rays from the centre along every undecided normal, then as many seeded
    /// random ones; the row a ray hits first, with a margin to the second hit, is a facet.
    fn certify_by_rays(&mut self) {
        let (m, n) = (self.m, self.n);
        let enabled: Vec<usize> = (0..m).filter(|&i| self.enabled[i]).collect();
        // the rays' dot products with every enabled row, a matrix product per batch
        let rows = DMatrix::from_fn(enabled.len(), n, |k, j| self.a[enabled[k] * n + j]);
        let normals: Vec<usize> = (0..m).filter(|&i| !self.decided[i]).collect();
        let dirs = DMatrix::from_fn(n, normals.len(), |j, r| self.a[normals[r] * n + j]);
        self.certify_by_hits(&enabled, &(&rows * dirs));
        if enabled.iter().all(|&i| self.decided[i]) {
            return;
        }
        let mut rng = SplitMix64(0x5eed_5e75_u64 ^ (m as u64) << 7 ^ n as u64);
        let dirs = DMatrix::from_fn(n, m, |_, _| rng.normal());
        self.certify_by_hits(&enabled, &(&rows * dirs));
    }

    /// Ray shooting for a batch of rays, given `hits[(k, r)]`, the dot product of enabled
    /// row `enabled[k]` with ray `r`: the row a ray hits first, with a margin to the second
    /// hit, is a facet.
    fn certify_by_hits(&mut self, enabled: &[usize], hits: &DMatrix<f64>) {
        for r in 0..hits.ncols() {
            let col = hits.column(r);
            let (t1, k1, t2) = first_two_hits(
                enabled
                    .iter()
                    .enumerate()
                    .map(|(k, &i)| (k, col[k], self.b[i])),
            );
            if k1 == usize::MAX {
                continue;
            }
            let i = enabled[k1];
            if !self.decided[i] && (t2 - t1) * col[k1] > 4.0 * self.thresh(i) {
                self.decided[i] = true;
            }
        }
    }

    /// Pass 4: one LP per remaining row, rows considered in index order. The LP runs over a
    /// pool of rows (the certified facets plus rows added by constraint generation), which
    /// is sound both ways: a maximum over the pool ≤ limit proves redundancy (the pool
    /// relaxes the other rows), and a pool point beyond the limit that satisfies every
    /// enabled row proves irredundancy. Violated rows join the pool. Each LP starts at the
    /// row's witness where it has one (a point of `P` near the row's plane, so near the
    /// limit), else at the centre.
    fn decide_by_lps(&mut self, center: &[f64], witnesses: &[Option<Vec<f64>>]) -> Result<()> {
        let (m, n) = (self.m, self.n);
        let mut pool: Vec<bool> = (0..m).map(|i| self.decided[i] && self.enabled[i]).collect();
        let mut mask = vec![false; m];
        let mut list: Vec<usize> = Vec::with_capacity(m);
        let mut st = ActiveSet::new(vec![0.0; n]);
        let zero = vec![0.0; n];
        let mut start = vec![0.0; n];
        for i in 0..m {
            if self.decided[i] {
                continue;
            }
            self.enabled[i] = false;
            let c = self.row(i);
            let limit = self.b[i] + self.thresh(i);
            let redundant = loop {
                list.clear();
                for k in 0..m {
                    mask[k] = pool[k] && self.enabled[k];
                    if mask[k] {
                        list.push(k);
                    }
                }
                match witnesses.get(i) {
                    Some(Some(z)) => {
                        for j in 0..n {
                            start[j] = z[j] - center[j];
                        }
                        st.reset(&start);
                    }
                    _ => st.reset(&zero),
                }
                let status = st.maximize_rows(self.a, &self.b, &list, c, Some(limit))?;
                if status == Status::Optimal && st.value(&self.b) <= limit {
                    break true;
                }
                match self.most_violated_outside(&st, status, &mask) {
                    None => break false,
                    Some(k) => pool[k] = true,
                }
            };
            self.enabled[i] = !redundant;
            if !redundant {
                pool[i] = true;
            }
        }
        Ok(())
    }

    /// The enabled row outside the pool (`mask`) that the LP's point (or ray, when
    /// unbounded) violates most, relative to its threshold; `None` when the candidate
    /// satisfies every enabled row (it certifies irredundancy).
    fn most_violated_outside(
        &self,
        st: &ActiveSet,
        status: Status,
        mask: &[bool],
    ) -> Option<usize> {
        let mut worst: Option<(usize, f64)> = None;
        for (k, &pooled) in mask.iter().enumerate() {
            if !self.enabled[k] || pooled {
                continue;
            }
            let row = self.row(k);
            let viol = if status == Status::Unbounded {
                lp::dot(row, &st.ray)
            } else {
                (lp::dot(row, &st.x) - self.b[k]) / self.thresh(k).max(f64::MIN_POSITIVE)
            };
            let bad = if status == Status::Unbounded {
                viol > RAY_CERTIFICATE_TOL * lp::dot(&st.ray, &st.ray).sqrt()
            } else {
                viol > 0.0
            };
            if bad && worst.is_none_or(|(_, v)| viol > v) {
                worst = Some((k, viol));
            }
        }
        worst.map(|(k, _)| k)
    }
}

/// Where a ray from an interior point first leaves the polytope, given `(row, aᵢᵀd, bᵢ)` for
/// its rows (`bᵢ` the offset from the point): the first hit `t₁ = bᵢ / aᵢᵀd` over the rows
/// with `aᵢᵀd > 0`, its row (`usize::MAX` if none) and the second hit `t₂`. A row hit first
/// with a margin to the second is a facet (ray shooting).
fn first_two_hits(rows: impl Iterator<Item = (usize, f64, f64)>) -> (f64, usize, f64) {
    let (mut t1, mut k1, mut t2) = (f64::INFINITY, usize::MAX, f64::INFINITY);
    for (i, ad, bi) in rows {
        if ad <= 0.0 {
            continue;
        }
        let t = bi / ad;
        if t < t1 {
            t2 = t1;
            t1 = t;
            k1 = i;
        } else if t < t2 {
            t2 = t;
        }
    }
    (t1, k1, t2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cube `[−1, 1]³` and the row `x + y + z ≤ 3`, which touches it at the vertex
    /// `(1, 1, 1)` only (redundant).
    fn cube_with_touching_row() -> Polytope {
        let mut rows: Vec<f64> = Vec::new();
        let mut b = Vec::new();
        for j in 0..3 {
            for s in [1.0, -1.0] {
                let mut r = [0.0; 3];
                r[j] = s;
                rows.extend_from_slice(&r);
                b.push(1.0);
            }
        }
        rows.extend_from_slice(&[1.0, 1.0, 1.0]);
        b.push(3.0);
        Polytope::new(
            DMatrix::from_row_slice(7, 3, &rows),
            DVector::from_column_slice(&b),
        )
        .unwrap()
    }

    #[test]
    fn a_witness_certifies_a_facet_and_never_a_row_that_only_touches() {
        let p = cube_with_touching_row();
        let centre = [0.0; 3];
        // row 0 is x ≤ 1: (1, 0.2, −0.3) lies in the relative interior of its facet; the
        // touching row's only points of P are the vertex (1, 1, 1), on three other planes
        let mut witnesses: Vec<Option<Vec<f64>>> = vec![None; 7];
        witnesses[0] = Some(vec![1.0, 0.2, -0.3]);
        witnesses[6] = Some(vec![1.0, 1.0, 1.0]);
        let mut pass = Redundancy::new(&p, &centre, 1.0);
        pass.certify_by_points(&centre, &witnesses);
        assert!(pass.decided[0], "the facet's witness certifies it");
        assert!(!pass.decided[6], "a vertex certifies no row through it");
        // a witness off the plane (inside P) certifies nothing
        witnesses[0] = Some(vec![0.9, 0.2, -0.3]);
        let mut pass = Redundancy::new(&p, &centre, 1.0);
        pass.certify_by_points(&centre, &witnesses);
        assert!(!pass.decided[0]);
        // and with the witnesses the whole removal still drops the touching row
        witnesses[0] = Some(vec![1.0, 0.2, -0.3]);
        let (rows, _) = p.irredundant_rows(&centre, 1.0, false, &witnesses).unwrap();
        assert_eq!(rows, vec![0, 1, 2, 3, 4, 5]);
    }
}
