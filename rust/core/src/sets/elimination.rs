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
//! function of the base ([`BaseSupport`]) with as few LPs as possible: the points earlier
//! LPs found give a lower bound, the bounding box an upper one; where they do not decide,
//! the optimal basis of the best point is tested for the new objective (non-negative
//! multipliers: that vertex is a maximiser, and the value is exact without an LP); only
//! then is an LP solved, started at that point. The final redundancy removal gets, for
//! every row, the mean of the points found on its face as a witness, which proves most
//! facets without an LP (pass 2½ of `redundancy.rs`). (A ray pass between the steps, as in
//! [`Polytope::minimal`], cost more than the LPs it saved: 1.3–2.6× the whole elimination
//! on the benchmark's sources.)

use super::projection::sign_partition;
use super::Polytope;
use crate::check;
use crate::lp::{self, ActiveSet, Phase1, Status};
use crate::tolerances::{
    FM_MAX_PAIRS, FM_MAX_ROWS, FM_ZERO_TOL, LP_MULTIPLIER_TOL, LP_STATIONARY_TOL,
};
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

/// The support function of the base system, in its coordinates `cols`: of a polytope, or,
/// for the lifted system of a Minkowski sum `{(x, y) : x − y ∈ P, y ∈ Q}`, as
/// `h(c_x, c_y) = h_P(c_x) + h_Q(c_x + c_y)` (two LPs in `n` dimensions, not one in `2n`).
/// The points the LPs return are kept, with their optimal bases: their best value is a
/// lower bound of `h(c)`, and the basis of the best point, where optimal for `c`, gives
/// `h(c)` exactly; between them most queries are settled without an LP.
pub(super) struct BaseSupport<'a> {
    cols: Vec<usize>,
    /// A ball `B(centre, radius)` whose projection onto any coordinates lies in the base's
    /// projection onto them (`centre` in the coordinates `cols`).
    centre: Vec<f64>,
    radius: f64,
    /// The polytopes whose support functions add up to `h` (one, or `P` and `Q`).
    parts: Vec<Part<'a>>,
    /// The scale of the comparisons (the largest offset magnitude of the base).
    span: f64,
    tol: f64,
}

/// One polytope of [`BaseSupport`]: its LP state and the points found so far.
struct Part<'a> {
    p: std::borrow::Cow<'a, Polytope>,
    st: ActiveSet,
    /// Points of `p`, row-major.
    points: Vec<f64>,
    /// For each point, the `n` rows of its optimal basis `B` (`H_B x = h_B`), or
    /// `usize::MAX` in the first slot when it has none (an early stop, a face of lower
    /// dimension than a vertex).
    basis: Vec<usize>,
    /// For each point with a basis, `H_Bᵀ` row-major (`n × n`), to test the basis for
    /// optimality at a new objective without an LP.
    basis_t: Vec<f64>,
    c: Vec<f64>,
    /// The bounding box of `p` (`lo`, `hi`; infinite where `p` is unbounded).
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// The points a [`Part`] keeps at most (the lower bound costs one dot product per point).
const MAX_POINTS: usize = 256;

impl<'a> Part<'a> {
    /// The part of `p` with its bounding box `(lo, hi)`, or with the box found by `2 n`
    /// LPs.
    fn new(p: std::borrow::Cow<'a, Polytope>, bx: Option<(Vec<f64>, Vec<f64>)>) -> Result<Self> {
        let st = centre_state(&p)?;
        let n = p.dim();
        let known = bx.is_some();
        let (lo, hi) = bx.unwrap_or((vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n]));
        let mut part = Part {
            p,
            st,
            points: Vec::new(),
            basis: Vec::new(),
            basis_t: Vec::new(),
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
    fn lower(&self) -> (f64, usize) {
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
    fn value_at(&self, k: usize) -> Option<f64> {
        let n = self.c.len();
        if k == usize::MAX || n > 8 || self.basis[k * n] == usize::MAX {
            return None;
        }
        let rows = &self.basis[k * n..(k + 1) * n];
        let mut m = [0.0f64; 8 * 9];
        let mut y = [0.0f64; 8];
        // Gaussian elimination with partial pivoting on [H_Bᵀ | c] (n ≤ 8)
        let bt = &self.basis_t[k * n * n..(k + 1) * n * n];
        for i in 0..n {
            m[i * 9..i * 9 + n].copy_from_slice(&bt[i * n..(i + 1) * n]);
            m[i * 9 + n] = self.c[i];
        }
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&a, &b| m[a * 9 + col].abs().total_cmp(&m[b * 9 + col].abs()))
                .unwrap_or(col);
            if m[piv * 9 + col] == 0.0 {
                return None;
            }
            if piv != col {
                for j in 0..=n {
                    m.swap(piv * 9 + j, col * 9 + j);
                }
            }
            for r in col + 1..n {
                let f = m[r * 9 + col] / m[col * 9 + col];
                for j in col..=n {
                    m[r * 9 + j] -= f * m[col * 9 + j];
                }
            }
        }
        for i in (0..n).rev() {
            let mut s = m[i * 9 + n];
            for j in i + 1..n {
                s -= m[i * 9 + j] * y[j];
            }
            y[i] = s / m[i * 9 + i];
        }
        let cnorm = lp::dot(&self.c, &self.c).sqrt();
        if y[..n]
            .iter()
            .any(|v| !v.is_finite() || *v < -LP_MULTIPLIER_TOL * cnorm)
        {
            return None;
        }
        // the residual of H_Bᵀ y = c, from the unfactored rows: an ill-conditioned basis
        // whose solve lost the digits decides nothing
        let mut res = 0.0f64;
        let mut scale = 0.0f64;
        for i in 0..n {
            let mut r = -self.c[i];
            let mut a = self.c[i].abs();
            for j in 0..n {
                r += bt[i * n + j] * y[j];
                a += (bt[i * n + j] * y[j]).abs();
            }
            res = res.max(r.abs());
            scale = scale.max(a);
        }
        if res > LP_STATIONARY_TOL * scale.max(cnorm) {
            return None;
        }
        let b = self.p.h_vec.as_slice();
        Some(rows.iter().zip(&y[..n]).map(|(&i, &yi)| yi * b[i]).sum())
    }

    /// `h(self.c)` from the best point found so far if its basis is optimal, else by an
    /// LP started there ([`Self::solve`]); `lower` is [`Self::lower`]'s answer.
    fn value(&mut self, lower: (f64, usize), stop: Option<f64>) -> Result<f64> {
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
                let rows = &self.p.rows;
                self.basis.extend_from_slice(&self.st.w);
                for i in 0..n {
                    for &r in &self.st.w {
                        self.basis_t.push(rows[r * n + i]);
                    }
                }
            } else {
                self.basis.push(usize::MAX);
                self.basis.extend(std::iter::repeat_n(0, n - 1));
                self.basis_t.extend(std::iter::repeat_n(0.0, n * n));
            }
        }
        Ok(v)
    }
}

impl<'a> BaseSupport<'a> {
    /// The support function of `p` (non-empty, bounding box `bx` if known), coordinates
    /// `cols`.
    fn of(p: Polytope, bx: Option<(Vec<f64>, Vec<f64>)>, cols: Vec<usize>) -> Result<Self> {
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
    fn ball_in(&self, cols: &[usize]) -> (Vec<f64>, f64) {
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

    /// A point of the base (coordinates `cols`) on its face in direction `c`, as far as the
    /// points found so far show it: in each part the mean of the points within the
    /// tolerance of the best value of `c` (the mean of vertices of a face lies in its
    /// relative interior when they span it), combined as the lifted point
    /// `(p + q, q)` for a sum. `None` without points.
    fn face_point(&mut self, c: &[f64]) -> Option<Vec<f64>> {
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
        if let [one] = self.parts.as_mut_slice() {
            one.c.copy_from_slice(c);
            return mean(one);
        }
        let n = self.parts[0].c.len();
        self.parts[0].c.copy_from_slice(&c[..n]);
        for j in 0..n {
            self.parts[1].c[j] = c[j] + c[n + j];
        }
        let p = mean(&self.parts[0])?;
        let q = mean(&self.parts[1])?;
        let mut z: Vec<f64> = p.iter().zip(&q).map(|(a, b)| a + b).collect();
        z.extend_from_slice(&q);
        Some(z)
    }

    /// Whether `h(c) ≥ limit` (an unbounded direction reaches every limit).
    fn reaches(&mut self, c: &[f64], limit: f64) -> Result<bool> {
        if let [one] = self.parts.as_mut_slice() {
            one.c.copy_from_slice(c);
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
        let n = self.parts[0].c.len();
        self.parts[0].c.copy_from_slice(&c[..n]);
        for j in 0..n {
            self.parts[1].c[j] = c[j] + c[n + j];
        }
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
fn centre_state(p: &Polytope) -> Result<ActiveSet> {
    Ok(match p.phase1()? {
        Phase1::Feasible { center, .. } => ActiveSet::new(center.clone()),
        Phase1::Infeasible { .. } => ActiveSet::new(vec![0.0; p.dim()]),
    })
}

#[cfg(test)]
mod tests {
    //! The history path against the plain one (redundancy removal after every step, no
    //! histories) on seeded random, degenerate, unbounded and flat sources and on the lifted
    //! systems of Minkowski sums: a filter that dropped a true facet would leave the result
    //! larger, with fewer facets than the plain path's.
    use super::super::projection::eliminate;
    use super::*;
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
            let (m1, m2) = (pm.n_facets(), qm.n_facets());
            let mut hm = DMatrix::zeros(m1 + m2, 2 * n);
            let mut hv = DVector::zeros(m1 + m2);
            for r in 0..m1 {
                for j in 0..n {
                    hm[(r, j)] = pm.h_mat[(r, j)];
                    hm[(r, n + j)] = -pm.h_mat[(r, j)];
                }
                hv[r] = pm.h_vec[r];
            }
            for r in 0..m2 {
                for j in 0..n {
                    hm[(m1 + r, n + j)] = qm.h_mat[(r, j)];
                }
                hv[m1 + r] = qm.h_vec[r];
            }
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
