//! Fourier–Motzkin elimination with Chernikov's rules: every row carries its *history*, the
//! set of rows of a base system whose non-negative combination it is, and the rows that
//! history proves redundant are dropped before any LP.
//!
//! Eliminating the variables `E` from `{x : A x ≤ b}` (the *base* system, `m` rows) gives
//! the projection `{x_K : yᵀA x ≤ yᵀb ∀ y ∈ C}` with the projection cone
//! `C = {y ≥ 0 : yᵀA_E = 0}`, and its extreme rays alone describe it. Every row that
//! elimination forms is `yᵀ(A, b)` for one `y ∈ C`, whose support is the union of the
//! histories it combined (multipliers are positive, nothing cancels). Two facts about the
//! pointed cone `C` decide extremality from supports alone:
//!
//! * an extreme ray is determined (up to scale) by its support, and it has at most
//!   `rank(A_E) + 1 ≤ |E| + 1` elements (**Chernikov's rule**): after `k` eliminations a
//!   combination of more than `k + 1` base rows is not extreme, so it is dropped, and it
//!   is not even formed (the test is a bitset union before the row's arithmetic);
//! * the extreme rays are the elements of minimal support (**Kohler's rule**): a row whose
//!   history strictly contains that of another row of the system is not extreme, and of
//!   rows with equal histories one is kept (an extreme support determines its row).
//!
//! A row that is not extreme is a positive combination of extreme ones, which stay: by the
//! argument of the double description method every extreme ray after a step combines
//! extreme rays before it (or is one, with a zero coefficient), and neither rule ever drops
//! an extreme ray. So each step keeps exactly the extreme rays of its cone, no LP is solved
//! between steps, and the system stays exact.
//!
//! Extreme rays are not facets in general (a degenerate vertex yields extreme rays whose
//! rows are redundant), so when a step is about to form more than [`FM_MAX_ROWS`] rows the
//! system is first made irredundant by LPs ([`Polytope::minimal`]) and that irredundant
//! system becomes the new base (histories reset to single rows, the count of eliminations
//! restarts): the rules then hold for it as they did for the first base. Only if the step
//! is still too large is it refused, with [`Error::EliminationTooLarge`]. The result is
//! made irredundant once, at the end.
//!
//! Apart from the rules, a row a step forms is kept only if it *touches* the projection
//! (`System::drop_untouching`; sound with the histories, see there), decided by the support
//! function of the base ([`BaseSupport`], `base_support.rs`) with as few LPs as possible:
//! the points earlier LPs found give a lower bound, the bounding box an upper one; where
//! they do not decide, the optimal basis of the best point is tested for the new objective
//! (non-negative multipliers: that vertex is a maximiser, and the value is exact without an
//! LP); only then is an LP solved, started at that point. The final redundancy removal gets, for
//! every row, the mean of the points found on its face as a witness, which proves most
//! facets without an LP (pass 2½ of `redundancy.rs`). (A ray pass between the steps, as in
//! [`Polytope::minimal`], cost more than the LPs it saved: 1.3–2.6× the whole elimination
//! on the benchmark's sources.)

use super::base_support::BaseSupport;
use super::projection::sign_partition;
use super::Polytope;
use crate::check;
use crate::tolerances::{FM_MAX_PAIRS, FM_MAX_ROWS, FM_ZERO_TOL};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// The rows of one elimination in progress: unit rows (row-major), offsets, histories.
struct System {
    /// Columns still present (original coordinate indices).
    cols: Vec<usize>,
    /// `m × cols.len()` unit rows, row-major.
    a: Vec<f64>,
    b: Vec<f64>,
    /// `m × words` bitsets over the rows of the base.
    hist: Vec<u64>,
    words: usize,
    /// Eliminations since the base was set.
    steps: usize,
    /// Rows formed by the last step (not yet tested against the base's support).
    new: Vec<bool>,
}

/// What one step found.
enum Step {
    /// The step was formed.
    Done,
    /// The step would form this many rows, more than [`FM_MAX_ROWS`] (nothing formed):
    /// `(positive, negative, zero, combined)`.
    TooLarge(usize, usize, usize, usize),
    /// A combination closed the set (a zero row with a negative offset).
    Empty,
}

impl System {
    /// The system of `p` as a new base: every row its own history.
    fn base(p: &Polytope, cols: Vec<usize>) -> Self {
        let m = p.n_facets();
        let words = m.div_ceil(64).max(1);
        let mut hist = vec![0u64; m * words];
        for i in 0..m {
            hist[i * words + i / 64] |= 1u64 << (i % 64);
        }
        System {
            cols,
            a: p.rows.clone(),
            b: p.h_vec.as_slice().to_vec(),
            hist,
            words,
            steps: 0,
            new: vec![false; m],
        }
    }

    fn m(&self) -> usize {
        self.b.len()
    }

    fn d(&self) -> usize {
        self.cols.len()
    }

    fn h(&self, i: usize) -> &[u64] {
        &self.hist[i * self.words..(i + 1) * self.words]
    }

    /// The system as a polytope (its rows are unit rows already).
    fn polytope(&self, tol: crate::tolerances::Tolerances) -> Polytope {
        let (m, d) = (self.m(), self.d());
        let hm = DMatrix::from_row_slice(m, d, &self.a);
        Polytope::from_normalised(hm, DVector::from_column_slice(&self.b), tol)
    }

    /// The local index of the column to eliminate next (fewest `p·q` pairs), if any is left.
    fn choose(&self, keep: &[usize]) -> Option<usize> {
        let d = self.d();
        let mut best: Option<(usize, usize)> = None;
        for (c, col) in self.cols.iter().enumerate() {
            if keep.contains(col) {
                continue;
            }
            let (mut np, mut nn) = (0usize, 0usize);
            for r in 0..self.m() {
                let v = self.a[r * d + c];
                if v > FM_ZERO_TOL {
                    np += 1;
                } else if v < -FM_ZERO_TOL {
                    nn += 1;
                }
            }
            let cost = np * nn;
            if best.is_none_or(|(_, b)| cost < b) {
                best = Some((c, cost));
            }
        }
        best.map(|(c, _)| c)
    }

    /// Eliminates local column `c`: forms the rows free of it and the combinations that
    /// Chernikov's rule admits, then applies Kohler's rule. Nothing is formed if the count
    /// exceeds [`FM_MAX_ROWS`] (or the pairs to test exceed [`FM_MAX_PAIRS`]).
    fn eliminate(&mut self, c: usize, tol: crate::tolerances::Tolerances) -> Result<Step> {
        let (m, d, w) = (self.m(), self.d(), self.words);
        let (pos, neg, zero) = sign_partition(&self.a, m, d, c);
        let pairs = pos.len().saturating_mul(neg.len());
        let bound = (self.steps + 2) as u32; // |history| ≤ k + 1 after this step (k = steps + 1)
        let mut admitted: Vec<(usize, usize)> = Vec::new();
        if pairs <= FM_MAX_PAIRS {
            for &p in &pos {
                for &q in &neg {
                    let (hp, hq) = (self.h(p), self.h(q));
                    let mut cnt = 0u32;
                    for k in 0..w {
                        cnt += (hp[k] | hq[k]).count_ones();
                    }
                    if cnt <= bound {
                        admitted.push((p, q));
                    }
                }
                if admitted.len() + zero.len() > FM_MAX_ROWS {
                    break;
                }
            }
        }
        if pairs > FM_MAX_PAIRS || admitted.len() + zero.len() > FM_MAX_ROWS {
            let combined = if pairs > FM_MAX_PAIRS {
                pairs
            } else {
                admitted.len()
            };
            return Ok(Step::TooLarge(pos.len(), neg.len(), zero.len(), combined));
        }
        let rows = zero.len() + admitted.len();
        let dn = d - 1;
        let mut a = Vec::with_capacity(rows * dn);
        let mut b = Vec::with_capacity(rows);
        let mut hist = Vec::with_capacity(rows * w);
        let mut new = Vec::with_capacity(rows);
        for &r in &zero {
            new.push(false);
            for j in 0..d {
                if j != c {
                    a.push(self.a[r * d + j]);
                }
            }
            b.push(self.b[r]);
            hist.extend_from_slice(self.h(r));
        }
        let mut row = vec![0.0; dn];
        let mut terms = vec![0.0; dn];
        for &(p, q) in &admitted {
            let sp = 1.0 / self.a[p * d + c];
            let sq = -1.0 / self.a[q * d + c];
            let mut k = 0;
            for j in 0..d {
                if j != c {
                    let (u, v) = (sp * self.a[p * d + j], sq * self.a[q * d + j]);
                    row[k] = u + v;
                    terms[k] = u.abs() + v.abs();
                    k += 1;
                }
            }
            let off = sp * self.b[p] + sq * self.b[q];
            let off_scale = (sp * self.b[p]).abs() + (sq * self.b[q]).abs();
            // a combination that cancels to (almost) nothing is a zero row (as in
            // Polytope::build): no constraint, or an empty set
            let nrm = check::row_norm(row.iter());
            if nrm == 0.0 || nrm <= tol.zero_row * check::row_norm(terms.iter()) {
                if off < -tol.feasibility * off_scale {
                    return Ok(Step::Empty);
                }
                continue;
            }
            new.push(true);
            a.extend(row.iter().map(|v| v / nrm));
            b.push(off / nrm);
            let (hp, hq) = (self.h(p), self.h(q));
            hist.extend((0..w).map(|k| hp[k] | hq[k]));
        }
        check::no_overflow("Fourier–Motzkin elimination", a.iter())?;
        check::no_overflow("Fourier–Motzkin elimination", b.iter())?;
        self.a = a;
        self.b = b;
        self.hist = hist;
        self.new = new;
        self.cols.remove(c);
        self.steps += 1;
        self.drop_non_minimal_histories();
        Ok(Step::Done)
    }

    /// Kohler's rule: drops every row whose history strictly contains another row's, and
    /// of rows with equal histories all but the first.
    fn drop_non_minimal_histories(&mut self) {
        let (m, w) = (self.m(), self.words);
        let count: Vec<u32> = (0..m)
            .map(|i| self.h(i).iter().map(|x| x.count_ones()).sum())
            .collect();
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by_key(|&i| (count[i], i));
        let mut alive = vec![true; m];
        // a row can only be contained in one with as many elements or more: compare each
        // row with the kept rows before it in (count, index) order
        let mut kept: Vec<usize> = Vec::with_capacity(m);
        for &i in &order {
            let hi = self.h(i);
            let covered = kept.iter().any(|&j| {
                let hj = &self.hist[j * w..(j + 1) * w];
                (0..w).all(|k| hj[k] & !hi[k] == 0)
            });
            if covered {
                alive[i] = false;
            } else {
                kept.push(i);
            }
        }
        if kept.len() < m {
            self.retain(&alive);
        }
    }

    /// For every row, a point of the projection on its plane from the points the base's
    /// LPs found ([`BaseSupport::face_point`]), in the coordinates `cols`: the witnesses
    /// that let the final redundancy removal certify most facets without an LP.
    fn face_points(&self, oracle: &mut BaseSupport<'_>) -> Vec<Option<Vec<f64>>> {
        let at = self.positions_in(oracle);
        let mut c = vec![0.0; oracle.cols.len()];
        (0..self.m())
            .map(|i| {
                self.lift_row(i, &at, &mut c);
                let z = oracle.face_point(&c)?;
                Some(at.iter().map(|&j| z[j]).collect())
            })
            .collect()
    }

    /// Where each column of the system sits among the oracle's coordinates.
    fn positions_in(&self, oracle: &BaseSupport<'_>) -> Vec<usize> {
        self.cols
            .iter()
            .map(|c| oracle.cols.iter().position(|b| b == c).unwrap_or(0))
            .collect()
    }

    /// Row `i` in the oracle's coordinates (zeros in the eliminated ones), into `c`; `at`
    /// from [`Self::positions_in`].
    fn lift_row(&self, i: usize, at: &[usize], c: &mut [f64]) {
        let d = self.d();
        c.fill(0.0);
        for (k, &j) in at.iter().enumerate() {
            c[j] = self.a[i * d + k];
        }
    }

    /// Keeps the rows `i` with `alive[i]`, in order.
    fn retain(&mut self, alive: &[bool]) {
        let (m, d, w) = (self.m(), self.d(), self.words);
        let mut k = 0;
        for i in (0..m).filter(|&i| alive[i]) {
            self.a.copy_within(i * d..(i + 1) * d, k * d);
            self.b[k] = self.b[i];
            self.hist.copy_within(i * w..(i + 1) * w, k * w);
            self.new[k] = self.new[i];
            k += 1;
        }
        self.a.truncate(k * d);
        self.b.truncate(k);
        self.hist.truncate(k * w);
        self.new.truncate(k);
    }

    /// Drops the rows formed by the last step that do not touch the projection: `a x ≤ b`
    /// with `h(a) < b − redundancy · max(|b|, s)` (`h` the support function of the base,
    /// `a` lifted by zeros in its eliminated coordinates, `s` the oracle's scale). Sound with
    /// the histories: a touching combination is formed of touching rows only (module docs).
    fn drop_untouching(&mut self, oracle: &mut BaseSupport<'_>) -> Result<()> {
        let m = self.m();
        let at = self.positions_in(oracle);
        let mut c = vec![0.0; oracle.cols.len()];
        let mut alive = vec![true; m];
        for (i, keep) in alive.iter_mut().enumerate() {
            if !self.new[i] {
                continue;
            }
            self.lift_row(i, &at, &mut c);
            let limit = self.b[i] - oracle.tol * self.b[i].abs().max(oracle.span);
            *keep = oracle.reaches(&c, limit)?;
            self.new[i] = false;
        }
        if alive.iter().any(|&x| !x) {
            self.retain(&alive);
        }
        Ok(())
    }
}

/// Projects `p` onto `keep` by Fourier–Motzkin elimination of every other coordinate with
/// Chernikov's and Kohler's rules (module docs); irredundant. `p` is made irredundant first
/// unless `irredundant` says it is.
///
/// # Errors
/// [`Error::Solver`] if an LP fails; [`Error::EliminationTooLarge`] if a step would form
/// more than [`FM_MAX_ROWS`] rows even from an irredundant system; [`Error::Overflow`] if a
/// formed row is not representable.
pub(super) fn fourier_motzkin_with_histories(
    p: &Polytope,
    keep: &[usize],
    irredundant: bool,
    support: Option<BaseSupport<'_>>,
) -> Result<Polytope> {
    let tol = p.tol;
    let n = p.dim();
    let (start, bx) = if p.n_facets() > 0 && !irredundant {
        let (q, lo, hi) = p.minimal_and_box()?;
        (q, Some((lo, hi)))
    } else {
        (p.clone(), None)
    };
    let mut sys = System::base(&start, (0..n).collect());
    let mut oracle = match support {
        Some(o) => o,
        None => BaseSupport::of(start, bx, (0..n).collect())?,
    };
    // whether the current base is the irredundant form of the current system
    let mut fresh = true;
    while let Some(c) = sys.choose(keep) {
        let step = sys.eliminate(c, tol)?;
        let rebase = match step {
            Step::Done => {
                fresh = false;
                sys.drop_untouching(&mut oracle)?;
                false
            }
            Step::Empty => return Ok(Polytope::canonical_empty(keep.len(), tol)),
            Step::TooLarge(np, nn, nz, combined) => {
                if fresh {
                    // the base is irredundant already
                    return Err(Error::EliminationTooLarge {
                        dim: sys.d(),
                        rows: sys.m(),
                        positive: np,
                        negative: nn,
                        zero: nz,
                        combined,
                        limit: FM_MAX_ROWS,
                    });
                }
                true
            }
        };
        if rebase {
            let cur = sys.polytope(tol);
            if cur.is_empty()? {
                return Ok(Polytope::canonical_empty(keep.len(), tol));
            }
            let cols = std::mem::take(&mut sys.cols);
            let (base, lo, hi) = cur.minimal_and_box()?;
            sys = System::base(&base, cols.clone());
            oracle = BaseSupport::of(base, Some((lo, hi)), cols)?;
            fresh = true;
        }
    }
    let cur = sys.polytope(tol);
    let (centre, radius) = oracle.ball_in(&sys.cols);
    let out = if cur.n_facets() == 0 || fresh {
        cur
    } else if radius > 0.0 {
        // every row touches (drop_untouching): only facets are left to tell from the rest,
        // and the ball of the base, projected, lies in the result
        let witnesses = sys.face_points(&mut oracle);
        cur.select_rows(&cur.irredundant_rows(&centre, radius, false, &witnesses)?.0)
    } else if cur.is_empty()? {
        return Ok(Polytope::canonical_empty(keep.len(), tol));
    } else {
        cur.minimal()?
    };
    let order: Vec<usize> = keep
        .iter()
        .map(|k| sys.cols.iter().position(|c| c == k).unwrap_or(0))
        .collect();
    Ok(out.permuted(&order))
}

#[cfg(test)]
mod tests {
    //! The history path against the plain one (redundancy removal after every step, no
    //! histories) on seeded random, degenerate, unbounded and flat sources and on the lifted
    //! systems of Minkowski sums: a filter that dropped a true facet would leave the result
    //! larger, with fewer facets than the plain path's.
    use super::super::base_support::{centre_state, Part};
    use super::super::minkowski::lifted_sum_rows;
    use super::super::projection::eliminate;
    use super::*;
    use crate::lp::Status;
    use crate::rng::SplitMix64;

    /// The plain path: Fourier–Motzkin with [`Polytope::minimal`] after every step; `None`
    /// where it refuses by its row bound.
    fn plain(p: &Polytope, keep: &[usize]) -> Option<Polytope> {
        let mut cur = p.minimal().unwrap();
        let mut cols: Vec<usize> = (0..p.dim()).collect();
        loop {
            let d = cur.dim();
            let sys = System {
                cols: cols.clone(),
                a: cur.rows.clone(),
                b: cur.h_vec.as_slice().to_vec(),
                hist: vec![0; cur.n_facets()],
                words: 1,
                steps: 0,
                new: vec![false; cur.n_facets()],
            };
            let Some(c) = sys.choose(keep) else { break };
            assert_eq!(sys.d(), d);
            cur = match eliminate(&cur, c) {
                Err(Error::EliminationTooLarge { .. }) => return None,
                other => other.unwrap(),
            };
            cols.remove(c);
            if cur.n_facets() == 0 {
                continue;
            }
            if cur.is_empty().unwrap() {
                return Some(Polytope::canonical_empty(keep.len(), p.tol));
            }
            cur = cur.minimal().unwrap();
        }
        let order: Vec<usize> = keep
            .iter()
            .map(|k| cols.iter().position(|c| c == k).unwrap())
            .collect();
        Some(cur.permuted(&order))
    }

    /// The same rows (unit normals, offsets) up to order, within `1e-8` relative.
    fn assert_same(got: &Polytope, want: &Polytope, what: &str) {
        assert_eq!(
            got.n_facets(),
            want.n_facets(),
            "{what}: {} facets against the plain path's {}",
            got.n_facets(),
            want.n_facets()
        );
        let scale = 1.0 + want.h_vec.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for i in 0..want.n_facets() {
            let found = (0..got.n_facets()).any(|j| {
                (0..want.dim()).all(|k| (got.h_mat[(j, k)] - want.h_mat[(i, k)]).abs() <= 1e-8)
                    && (got.h_vec[j] - want.h_vec[i]).abs() <= 1e-8 * scale
            });
            assert!(found, "{what}: facet {i} of the plain path is missing");
        }
    }

    fn unit(rng: &mut SplitMix64, n: usize) -> Vec<f64> {
        let v: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let s = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.into_iter().map(|x| x / s).collect()
    }

    fn poly(rows: &[Vec<f64>], b: &[f64]) -> Polytope {
        let n = rows[0].len();
        let hm = DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]);
        Polytope::new(hm, DVector::from_column_slice(b)).unwrap()
    }

    /// The box `[−1, 1]ⁿ` with `extra` random cuts, some cutting corners, some redundant.
    fn cut_box(rng: &mut SplitMix64, n: usize, extra: usize) -> Polytope {
        let (mut rows, mut b) = (Vec::new(), Vec::new());
        for j in 0..n {
            for s in [1.0, -1.0] {
                let mut r = vec![0.0; n];
                r[j] = s;
                rows.push(r);
                b.push(1.0);
            }
        }
        for _ in 0..extra {
            let a = unit(rng, n);
            let l1: f64 = a.iter().map(|x| x.abs()).sum();
            let u = if rng.uniform() < 0.3 {
                1.2
            } else {
                0.55 + 0.35 * rng.uniform()
            };
            rows.push(a);
            b.push(u * l1);
        }
        poly(&rows, &b)
    }

    /// Degenerate sources: the cube, the cross-polytope, a rotated cube, a cube with
    /// repeated and rescaled rows, the product of two simplices.
    fn degenerate(rng: &mut SplitMix64, n: usize) -> Vec<(String, Polytope)> {
        let mut out = Vec::new();
        let cube = cut_box(rng, n, 0);
        out.push(("cube".to_string(), cube.clone()));
        let (mut rows, mut b) = (Vec::new(), Vec::new());
        for mask in 0..(1usize << n) {
            rows.push(
                (0..n)
                    .map(|j| if mask >> j & 1 == 1 { 1.0 } else { -1.0 })
                    .collect(),
            );
            b.push(1.0);
        }
        out.push(("cross-polytope".to_string(), poly(&rows, &b)));
        // a random rotation (Gram–Schmidt of random vectors) of the cube
        let mut q: Vec<Vec<f64>> = Vec::new();
        while q.len() < n {
            let mut v = unit(rng, n);
            for u in &q {
                let s: f64 = v.iter().zip(u).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(u).for_each(|(a, b)| *a -= s * b);
            }
            let s = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            q.push(v.into_iter().map(|x| x / s).collect());
        }
        let (mut rows, mut b) = (Vec::new(), Vec::new());
        for u in &q {
            rows.push(u.clone());
            rows.push(u.iter().map(|x| -x).collect());
            b.extend([0.5, 1.5]);
        }
        out.push(("rotated box".to_string(), poly(&rows, &b)));
        let (mut rows, mut b) = (Vec::new(), Vec::new());
        for i in 0..cube.n_facets() {
            let r: Vec<f64> = cube.h_mat.row(i).iter().copied().collect();
            rows.push(r.iter().map(|x| 3.0 * x).collect());
            b.push(3.0);
            rows.push(r);
            b.push(1.0);
        }
        out.push(("cube, rows repeated".to_string(), poly(&rows, &b)));
        // Δ_a × Δ_b: x ≥ 0 on both blocks, Σ block ≤ 1
        let k = n / 2;
        let (mut rows, mut b) = (Vec::new(), Vec::new());
        for j in 0..n {
            let mut r = vec![0.0; n];
            r[j] = -1.0;
            rows.push(r);
            b.push(0.0);
        }
        for (lo, hi) in [(0, k), (k, n)] {
            rows.push(
                (0..n)
                    .map(|j| if j >= lo && j < hi { 1.0 } else { 0.0 })
                    .collect(),
            );
            b.push(1.0);
        }
        out.push(("product of simplices".to_string(), poly(&rows, &b)));
        out
    }

    fn keeps(rng: &mut SplitMix64, n: usize) -> Vec<Vec<usize>> {
        let mut out = vec![vec![0], (0..n - 1).collect(), vec![n - 1, 0]];
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            perm.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        out.push(perm[..n.div_ceil(2)].to_vec());
        out
    }

    #[test]
    fn the_history_path_keeps_every_facet_of_the_plain_path() {
        let mut rng = SplitMix64(13);
        let mut cases: Vec<(String, Polytope)> = Vec::new();
        for n in 3..=7 {
            for extra in [2, n, 3 * n] {
                cases.push((
                    format!("{n}-D cut box +{extra}"),
                    cut_box(&mut rng, n, extra),
                ));
            }
            for (name, p) in degenerate(&mut rng, n) {
                cases.push((format!("{n}-D {name}"), p));
            }
        }
        // facet-rich: random unit normals, offsets 1
        for (n, m) in [(3, 30), (4, 24), (5, 20)] {
            let rows: Vec<Vec<f64>> = (0..m).map(|_| unit(&mut rng, n)).collect();
            cases.push((format!("{n}-D {m} facet-rich"), poly(&rows, &vec![1.0; m])));
        }
        // unbounded: the cut box without its upper bounds; flat: an equality pair
        let b = cut_box(&mut rng, 4, 4);
        let idx: Vec<usize> = (0..b.n_facets())
            .filter(|&i| b.h_mat[(i, 0)] < 0.5)
            .collect();
        cases.push(("4-D unbounded".to_string(), b.select_rows(&idx)));
        let mut rows: Vec<Vec<f64>> = (0..b.n_facets())
            .map(|i| b.h_mat.row(i).iter().copied().collect())
            .collect();
        let mut off: Vec<f64> = b.h_vec.iter().copied().collect();
        rows.push(vec![1.0, 1.0, 0.0, 0.0]);
        rows.push(vec![-1.0, -1.0, 0.0, 0.0]);
        off.extend([0.25, -0.25]);
        cases.push(("4-D flat".to_string(), poly(&rows, &off)));
        let mut compared = 0;
        for (name, p) in &cases {
            for keep in keeps(&mut rng, p.dim()) {
                let what = format!("{name} onto {keep:?}");
                let got = fourier_motzkin_with_histories(p, &keep, false, None);
                // the history path answers wherever the plain one does
                match (got, plain(p, &keep)) {
                    (Ok(got), Some(want)) => {
                        assert_same(&got, &want, &what);
                        compared += 1;
                    }
                    (Ok(_), None) => {}
                    (got, want) => panic!("{what}: {:?} against {}", got.err(), want.is_some()),
                }
            }
        }
        assert!(
            compared >= 4 * cases.len() - 4,
            "{compared} of {}",
            4 * cases.len()
        );
    }

    /// The value a [`Part`] gives from its cached bases (or its LP started at the best
    /// point) is the value of a cold LP, on random and degenerate polytopes (whose vertices
    /// have several bases, most of them not optimal), and the cache answers most queries
    /// once the part has seen a few directions.
    #[test]
    fn cached_bases_give_the_lp_value() {
        let mut rng = SplitMix64(2626);
        let (mut queries, mut by_cache) = (0usize, 0usize);
        for n in 2..=6 {
            let mut sources = vec![cut_box(&mut rng, n, 3 + n)];
            sources.extend(degenerate(&mut rng, n).into_iter().map(|(_, p)| p));
            for p in sources {
                let p = p.minimal().unwrap();
                let mut part = Part::new(std::borrow::Cow::Borrowed(&p), None).unwrap();
                let mut cold = centre_state(&p).unwrap();
                for k in 0..200 {
                    let c = unit(&mut rng, n);
                    part.c.copy_from_slice(&c);
                    let lower = part.lower();
                    if k >= 40 {
                        queries += 1;
                        by_cache += usize::from(part.value_at(lower.1).is_some());
                    }
                    let got = part.value(lower, None).unwrap();
                    let b = p.h_vec.as_slice();
                    let want = match cold.maximize(&p.rows, b, None, &c, None).unwrap() {
                        Status::Optimal => cold.value(b),
                        other => panic!("bounded polytope, LP says {other:?}"),
                    };
                    let scale = 1.0 + want.abs();
                    assert!(
                        (got - want).abs() <= 1e-12 * scale,
                        "{n}-D: cached {got} against the LP's {want}"
                    );
                }
            }
        }
        assert!(
            2 * by_cache > queries,
            "the cache answered {by_cache} of {queries} queries"
        );
    }

    #[test]
    fn minkowski_sums_by_histories_keep_every_facet_of_the_plain_path() {
        let mut rng = SplitMix64(1313);
        let mut pairs: Vec<(String, Polytope, Polytope)> = Vec::new();
        for n in 3..=5 {
            for _ in 0..3 {
                let (e1, e2) = (
                    2 + (rng.next_u64() % 8) as usize,
                    (rng.next_u64() % 5) as usize,
                );
                pairs.push((
                    format!("{n}-D random"),
                    cut_box(&mut rng, n, e1),
                    cut_box(&mut rng, n, e2),
                ));
            }
            let deg = degenerate(&mut rng, n);
            pairs.push((
                format!("{n}-D cube ⊕ cube"),
                deg[0].1.clone(),
                deg[0].1.clone(),
            ));
            pairs.push((
                format!("{n}-D cube ⊕ rotated"),
                deg[0].1.clone(),
                deg[2].1.clone(),
            ));
            pairs.push((
                format!("{n}-D cross ⊕ simplices"),
                deg[1].1.clone(),
                deg[4].1.clone(),
            ));
        }
        let total = pairs.len();
        let mut compared = 0;
        for (name, p, q) in &pairs {
            let n = p.dim();
            let got = p.minkowski_sum(q).unwrap();
            let (pm, qm) = (p.minimal().unwrap(), q.minimal().unwrap());
            let (hm, hv) = lifted_sum_rows(&pm, &qm);
            let lifted = Polytope::new(hm, hv).unwrap();
            let keep: Vec<usize> = (0..n).collect();
            if let Some(want) = plain(&lifted, &keep) {
                assert_same(&got, &want, name);
                compared += 1;
            }
        }
        assert!(compared + 2 >= total, "{compared} of {total} compared");
    }
}
