//! H-polytopes and zonotopes.
//!
//! * [`Polytope`]: `P = {x ∈ Rⁿ : H x ≤ h}` with rows of `H` of unit 2-norm.
//!   Its support function `h_P(a) = max{aᵀx : x ∈ P}` is an LP, solved by the
//!   dense active-set method of [`crate::lp`] and polished onto the active rows,
//!   so values are exact to rounding; `h_P(a) = +∞` along unbounded directions
//!   and `−∞` for an empty `P`.
//! * [`Zonotope`]: `Z = {c + G ξ : ‖ξ‖∞ ≤ 1}` with the closed-form support
//!   function `h_Z(a) = aᵀc + ‖Gᵀa‖₁`.
//!
//! The Pontryagin difference of `P` and any set `Q` is
//! `P ⊖ Q = {z : z + q ∈ P ∀ q ∈ Q} = {z : H_i z ≤ h_i − h_Q(H_i) ∀ i}`,
//! exact for every `Q`, including those that do not contain the origin
//! (`[0, 2] ⊖ {1} = [−1, 1]`).
//!
//! Redundancy removal ([`Polytope::minimal`]) removes duplicate rows by
//! hashing the (normalised) rows, discards rows that do not cut the bounding
//! box, certifies rows as irredundant by ray shooting from the Chebyshev centre
//! (a row first hit by a ray, with a margin to the second hit, is a facet), and
//! decides the remaining rows with one warm-started LP each. All decisions use
//! the relative tolerances of [`Tolerances`], in coordinates centred at the
//! Chebyshev centre, so that results do not depend on scale, translation or
//! row order.

use crate::check;
use crate::lp::{self, ActiveSet, Phase1, Status};
use crate::tolerances::{
    Tolerances, COMPLEMENT_TOL, CROSS_PRODUCT_TOL, GENERATOR_RANK_TOL, RAY_CERTIFICATE_TOL,
    SINGULAR_MAP_TOL, ZERO_GENERATOR_TOL,
};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;
use std::sync::OnceLock;

/// Sets with a support function `h(a) = sup{aᵀx : x in the set}`.
pub trait SupportFunction {
    /// Dimension of the ambient space.
    fn dim(&self) -> usize;
    /// `h(a)` for each row `a` of `directions` (`k × dim`). For a polytope,
    /// `+inf` along unbounded directions and `−inf` if the set is empty.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `directions` does not have `dim`
    /// columns, [`Error::NonFinite`] for NaN/inf entries.
    fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>>;
}

/// A borrowed polytope or zonotope, for functions that accept either.
#[derive(Clone, Copy, Debug)]
pub enum SetRef<'a> {
    /// An H-polytope.
    Polytope(&'a Polytope),
    /// A zonotope.
    Zonotope(&'a Zonotope),
}

impl SupportFunction for SetRef<'_> {
    fn dim(&self) -> usize {
        match self {
            SetRef::Polytope(p) => p.dim(),
            SetRef::Zonotope(z) => z.dim(),
        }
    }
    fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>> {
        match self {
            SetRef::Polytope(p) => p.support(directions),
            SetRef::Zonotope(z) => z.support(directions),
        }
    }
}

fn check_directions(directions: &DMatrix<f64>, n: usize) -> Result<()> {
    if directions.ncols() != n {
        return Err(Error::dim(
            "directions",
            format!("(k, {n})"),
            format!("{:?}", directions.shape()),
        ));
    }
    check::finite_matrix("directions", directions)
}

/// An H-polytope `{x ∈ Rⁿ : H x ≤ h}` (possibly unbounded or empty).
///
/// Rows of `H` are kept at unit 2-norm (offsets are then distances). The
/// object is an immutable value; results of the Chebyshev-ball LP (used as
/// the feasible start of every other LP) are cached inside.
#[derive(Clone, Debug)]
pub struct Polytope {
    h_mat: DMatrix<f64>,
    h_vec: DVector<f64>,
    rows: Vec<f64>,
    tol: Tolerances,
    phase1: OnceLock<Phase1>,
}

impl Polytope {
    /// `{x : H x ≤ h}` with default [`Tolerances`].
    ///
    /// Rows are normalised to unit 2-norm. A zero row (norm below
    /// `zero_row` times the largest row norm) is dropped if `0 ≤ h_i` (within
    /// `feasibility · max_j |h_j|`); otherwise the polytope is empty and is
    /// stored as the canonical infeasible system `x₀ ≤ −1, −x₀ ≤ −1`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `H` has no columns or `h` has the wrong
    /// length, [`Error::NonFinite`] for NaN/inf entries.
    pub fn new(h_mat: DMatrix<f64>, h_vec: DVector<f64>) -> Result<Self> {
        Self::with_tolerances(h_mat, h_vec, Tolerances::default())
    }

    /// As [`Polytope::new`] with explicit tolerances.
    ///
    /// # Errors
    /// As [`Polytope::new`], and [`Error::InvalidArgument`] for invalid tolerances.
    pub fn with_tolerances(
        h_mat: DMatrix<f64>,
        h_vec: DVector<f64>,
        tol: Tolerances,
    ) -> Result<Self> {
        tol.validate()?;
        let (m, n) = h_mat.shape();
        if n == 0 {
            return Err(Error::dim("H", "(m, n) with n ≥ 1", format!("({m}, 0)")));
        }
        if h_vec.len() != m {
            return Err(Error::dim(
                "h",
                format!("length {m} (rows of H)"),
                format!("length {}", h_vec.len()),
            ));
        }
        check::finite_matrix("H", &h_mat)?;
        check::finite("h", h_vec.as_slice())?;
        Ok(Self::build(&h_mat, &h_vec, tol))
    }

    /// Normalises rows and handles zero rows; inputs already validated.
    /// Offsets may be `+inf` (row dropped) or `−inf` (empty).
    fn build(h_mat: &DMatrix<f64>, h_vec: &DVector<f64>, tol: Tolerances) -> Self {
        let (m, n) = h_mat.shape();
        let norms: Vec<f64> = (0..m).map(|i| h_mat.row(i).norm()).collect();
        let maxnorm = norms.iter().copied().fold(0.0, f64::max);
        let hscale = h_vec
            .iter()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |s, v| s.max(v.abs()));
        let mut keep = Vec::with_capacity(m);
        let mut empty = false;
        for i in 0..m {
            let hi = h_vec[i];
            if hi == f64::INFINITY {
                continue;
            }
            if hi == f64::NEG_INFINITY {
                empty = true;
                break;
            }
            if norms[i] == 0.0 || norms[i] <= tol.zero_row * maxnorm {
                if hi < -tol.feasibility * hscale {
                    empty = true;
                    break;
                }
                continue;
            }
            keep.push(i);
        }
        if empty {
            return Self::canonical_empty(n, tol);
        }
        let k = keep.len();
        let mut hm = DMatrix::zeros(k, n);
        let mut hv = DVector::zeros(k);
        for (r, &i) in keep.iter().enumerate() {
            let nrm = norms[i];
            for j in 0..n {
                hm[(r, j)] = h_mat[(i, j)] / nrm;
            }
            hv[r] = h_vec[i] / nrm;
        }
        Self::from_normalised(hm, hv, tol)
    }

    fn from_normalised(h_mat: DMatrix<f64>, h_vec: DVector<f64>, tol: Tolerances) -> Self {
        let (m, n) = h_mat.shape();
        let mut rows = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                rows[i * n + j] = h_mat[(i, j)];
            }
        }
        Polytope {
            h_mat,
            h_vec,
            rows,
            tol,
            phase1: OnceLock::new(),
        }
    }

    fn canonical_empty(n: usize, tol: Tolerances) -> Self {
        let mut hm = DMatrix::zeros(2, n);
        hm[(0, 0)] = 1.0;
        hm[(1, 0)] = -1.0;
        Self::from_normalised(hm, DVector::from_vec(vec![-1.0, -1.0]), tol)
    }

    /// The whole space `Rⁿ` (no rows).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `n = 0`.
    pub fn universe(n: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::dim("n", "n ≥ 1", "0"));
        }
        Ok(Self::from_normalised(
            DMatrix::zeros(0, n),
            DVector::zeros(0),
            Tolerances::default(),
        ))
    }

    /// The box `{x : lo ≤ x ≤ hi}` (rows `e_j ≤ hi_j`, then `−e_j ≤ −lo_j`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for different or zero lengths,
    /// [`Error::NonFinite`] for NaN/inf, [`Error::InvalidArgument`] if some
    /// `lo_j > hi_j`.
    pub fn from_box(lo: &DVector<f64>, hi: &DVector<f64>) -> Result<Self> {
        check_box(lo, hi)?;
        let n = lo.len();
        let mut hm = DMatrix::zeros(2 * n, n);
        let mut hv = DVector::zeros(2 * n);
        for j in 0..n {
            hm[(j, j)] = 1.0;
            hv[j] = hi[j];
            hm[(n + j, j)] = -1.0;
            hv[n + j] = -lo[j];
        }
        Ok(Self::from_normalised(hm, hv, Tolerances::default()))
    }

    /// Ambient dimension `n`.
    pub fn dim(&self) -> usize {
        self.h_mat.ncols()
    }
    /// Number of rows `m`.
    pub fn n_facets(&self) -> usize {
        self.h_mat.nrows()
    }
    /// Normals `H` (`m × n`, unit rows).
    pub fn normals(&self) -> &DMatrix<f64> {
        &self.h_mat
    }
    /// Offsets `h` (`m`).
    pub fn offsets(&self) -> &DVector<f64> {
        &self.h_vec
    }
    /// The tolerances this polytope decides with.
    pub fn tolerances(&self) -> &Tolerances {
        &self.tol
    }
    /// A copy with other tolerances.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for invalid tolerances.
    pub fn with_new_tolerances(&self, tol: Tolerances) -> Result<Self> {
        tol.validate()?;
        Ok(Self::from_normalised(
            self.h_mat.clone(),
            self.h_vec.clone(),
            tol,
        ))
    }

    pub(crate) fn row_major(&self) -> &[f64] {
        &self.rows
    }

    pub(crate) fn phase1(&self) -> Result<&Phase1> {
        if let Some(p) = self.phase1.get() {
            return Ok(p);
        }
        let p = lp::phase1(
            &self.rows,
            self.h_vec.as_slice(),
            self.dim(),
            None,
            self.tol.feasibility,
        )?;
        Ok(self.phase1.get_or_init(|| p))
    }

    /// Support function `h_P(a)` for each row `a` of `directions` (`k × n`),
    /// polished to the exact vertex value. `+inf` for unbounded directions,
    /// `−inf` for every direction if `P` is empty.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`] for bad directions;
    /// [`Error::Solver`] if the LP hits its iteration limit.
    pub fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>> {
        check_directions(directions, self.dim())?;
        let k = directions.nrows();
        let n = self.dim();
        let mut out = DVector::zeros(k);
        let center = match self.phase1()? {
            Phase1::Infeasible { .. } => {
                out.fill(f64::NEG_INFINITY);
                return Ok(out);
            }
            Phase1::Feasible { center, .. } => center,
        };
        let mut st = ActiveSet::new(center.clone());
        let mut c = vec![0.0; n];
        let b = self.h_vec.as_slice();
        for r in 0..k {
            for j in 0..n {
                c[j] = directions[(r, j)];
            }
            out[r] = match st.maximize(&self.rows, b, None, &c, None)? {
                Status::Unbounded => {
                    // the iterate stays feasible: keep it as the next warm start
                    st.w.clear();
                    f64::INFINITY
                }
                _ => st.value(b),
            };
        }
        Ok(out)
    }

    /// `h_P(a)` and a maximiser (the polished optimal vertex or a point of the
    /// optimal face). `(+inf, None)` if unbounded, `(−inf, None)` if empty.
    ///
    /// # Errors
    /// As [`Polytope::support`].
    pub fn support_with_maximizer(
        &self,
        direction: &DVector<f64>,
    ) -> Result<(f64, Option<DVector<f64>>)> {
        let n = self.dim();
        check::vector("direction", direction.as_slice(), n)?;
        let center = match self.phase1()? {
            Phase1::Infeasible { .. } => return Ok((f64::NEG_INFINITY, None)),
            Phase1::Feasible { center, .. } => center,
        };
        let mut st = ActiveSet::new(center.clone());
        let b = self.h_vec.as_slice();
        match st.maximize(&self.rows, b, None, direction.as_slice(), None)? {
            Status::Unbounded => Ok((f64::INFINITY, None)),
            _ => Ok((st.value(b), Some(DVector::from_vec(st.x.clone())))),
        }
    }

    /// The Pontryagin difference `P ⊖ Q = {z : z + q ∈ P ∀ q ∈ Q}`, exactly:
    /// offsets `h_i − h_Q(H_i)`, normals unchanged. Correct for any `Q`
    /// (also when `0 ∉ Q`). `Q` empty gives `Rⁿ`; a `Q` unbounded along some
    /// normal gives the (canonical) empty set. The result may be empty: check
    /// [`Polytope::is_empty`].
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if the dimensions differ.
    pub fn pontryagin_difference(&self, q: &dyn SupportFunction) -> Result<Polytope> {
        check::dimension("Q", q.dim(), self.dim())?;
        if self.n_facets() == 0 {
            return Ok(self.clone());
        }
        let hq = q.support(&self.h_mat)?;
        if hq.iter().any(|v| *v == f64::NEG_INFINITY) {
            return Ok(Self::from_normalised(
                DMatrix::zeros(0, self.dim()),
                DVector::zeros(0),
                self.tol,
            ));
        }
        if hq.iter().any(|v| *v == f64::INFINITY) {
            return Ok(Self::canonical_empty(self.dim(), self.tol));
        }
        Ok(Self::from_normalised(
            self.h_mat.clone(),
            &self.h_vec - hq,
            self.tol,
        ))
    }

    /// Intersection `P ∩ Q` (rows stacked, `P`'s first; no redundancy removal).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if the dimensions differ.
    pub fn intersect(&self, other: &Polytope) -> Result<Polytope> {
        let n = self.dim();
        check::dimension("other", other.dim(), n)?;
        let (m1, m2) = (self.n_facets(), other.n_facets());
        let mut hm = DMatrix::zeros(m1 + m2, n);
        hm.rows_mut(0, m1).copy_from(&self.h_mat);
        hm.rows_mut(m1, m2).copy_from(&other.h_mat);
        let mut hv = DVector::zeros(m1 + m2);
        hv.rows_mut(0, m1).copy_from(&self.h_vec);
        hv.rows_mut(m1, m2).copy_from(&other.h_vec);
        Ok(Self::from_normalised(hm, hv, self.tol))
    }

    /// Preimage `{x ∈ Rᵏ : M x + t ∈ P}` for `M` of shape `n × k`: rows
    /// `H M`, offsets `h − H t` (renormalised; zero rows handled as in
    /// [`Polytope::new`]).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong shapes, [`Error::NonFinite`].
    pub fn preimage(&self, m: &DMatrix<f64>, t: &DVector<f64>) -> Result<Polytope> {
        let n = self.dim();
        if m.nrows() != n || m.ncols() == 0 {
            return Err(Error::dim(
                "M",
                format!("({n}, k) with k ≥ 1"),
                format!("{:?}", m.shape()),
            ));
        }
        if t.len() != n {
            return Err(Error::dim(
                "t",
                format!("length {n}"),
                format!("length {}", t.len()),
            ));
        }
        check::finite_matrix("M", m)?;
        check::finite("t", t.as_slice())?;
        let hm = &self.h_mat * m;
        let hv = &self.h_vec - &self.h_mat * t;
        Ok(Self::build(&hm, &hv, self.tol))
    }

    /// Image `{M x : x ∈ P}` for square invertible `M`: rows `H M⁻¹`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `M` is `n × n`; [`Error::NonFinite`];
    /// [`Error::InvalidArgument`] if `M` is singular (reciprocal condition
    /// number below `1e-13`), since the image is then lower dimensional.
    pub fn image(&self, m: &DMatrix<f64>) -> Result<Polytope> {
        let n = self.dim();
        check::matrix("M", m, n, n)?;
        let sv = m.clone().singular_values();
        let smax = sv.max();
        let smin = sv.min();
        if smax == 0.0 || smin <= SINGULAR_MAP_TOL * smax {
            return Err(Error::invalid(
                "M",
                format!("image needs an invertible matrix (singular values {smin:e} .. {smax:e}); use Zonotope::map for singular maps"),
            ));
        }
        let inv = m
            .clone()
            .try_inverse()
            .ok_or_else(|| Error::invalid("M", "matrix is not invertible"))?;
        let hm = &self.h_mat * inv;
        Ok(Self::build(&hm, &self.h_vec, self.tol))
    }

    /// Translate: `P + t = {x + t : x ∈ P}` (offsets `h + H t`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`].
    pub fn translate(&self, t: &DVector<f64>) -> Result<Polytope> {
        let n = self.dim();
        check::vector("t", t.as_slice(), n)?;
        Ok(Self::from_normalised(
            self.h_mat.clone(),
            &self.h_vec + &self.h_mat * t,
            self.tol,
        ))
    }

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
        Ok(self.select_rows(&idx))
    }

    /// Indices (ascending) of the rows an irredundant representation keeps.
    ///
    /// Row `i` is redundant when `max{H_i x : x satisfies the other kept rows}
    /// ≤ h_i + redundancy · s_i`, with `s_i = max(|h_i'|, ρ)` measured in
    /// coordinates centred at the Chebyshev centre (`h_i'` the offset there,
    /// `ρ` the Chebyshev radius). Of identical rows (same normal) the one with
    /// the smallest offset is kept (the first of those equal within the
    /// redundancy tolerance). For an empty
    /// polytope the rows of the Farkas certificate (an infeasible subsystem)
    /// are returned.
    ///
    /// # Errors
    /// [`Error::Solver`] if an LP hits its iteration limit.
    pub fn minimal_indices(&self) -> Result<Vec<usize>> {
        let m = self.n_facets();
        let n = self.dim();
        if m == 0 {
            return Ok(vec![]);
        }
        let (center, radius) = match self.phase1()? {
            Phase1::Infeasible { certificate } => {
                return Ok((0..m).filter(|&i| certificate[i] > 0.0).collect());
            }
            Phase1::Feasible { center, radius } => (center.clone(), *radius),
        };
        let a = &self.rows;
        // offsets relative to the centre
        let b: Vec<f64> = (0..m)
            .map(|i| self.h_vec[i] - lp_dot(&a[i * n..(i + 1) * n], &center))
            .collect();
        let bmax = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let rho = if radius.is_finite() && radius > 0.0 {
            radius
        } else {
            bmax
        };
        let tol = self.tol.redundancy;
        let thresh = |i: usize| tol * b[i].abs().max(rho);
        let mut enabled = vec![true; m];
        let mut decided = vec![false; m];

        // 1. duplicates by hashing the quantised unit normals
        let mut seen: HashMap<Vec<i64>, usize> = HashMap::with_capacity(m);
        for i in 0..m {
            let key: Vec<i64> = a[i * n..(i + 1) * n]
                .iter()
                .map(|v| (v * 1_099_511_627_776.0).round() as i64)
                .collect();
            match seen.get_mut(&key) {
                None => {
                    seen.insert(key, i);
                }
                Some(j) => {
                    // keep the smaller offset; of equal ones (within tolerance) the first
                    if b[i] < b[*j] - thresh(*j) {
                        enabled[*j] = false;
                        decided[*j] = true;
                        *j = i;
                    } else {
                        enabled[i] = false;
                        decided[i] = true;
                    }
                }
            }
        }

        // 2. bounding-box pre-filter (box relative to the centre)
        let mut lo = vec![f64::NEG_INFINITY; n];
        let mut hi = vec![f64::INFINITY; n];
        {
            let mut st = ActiveSet::new(vec![0.0; n]);
            let mut c = vec![0.0; n];
            for j in 0..n {
                for (sign, target) in [(1.0, &mut hi), (-1.0, &mut lo)] {
                    c.fill(0.0);
                    c[j] = sign;
                    let v = match st.maximize(a, &b, Some(&enabled), &c, None)? {
                        Status::Unbounded => {
                            st.w.clear();
                            f64::INFINITY
                        }
                        _ => st.value(&b),
                    };
                    target[j] = sign * v;
                }
            }
        }
        for i in 0..m {
            if decided[i] {
                continue;
            }
            let row = &a[i * n..(i + 1) * n];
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
            // strictly inside: the row is never active on P (the box was
            // computed with row i present, so touching proves nothing)
            if bm.is_finite() && bm < b[i] - thresh(i) {
                enabled[i] = false;
                decided[i] = true;
            }
        }

        // 3. ray shooting from the centre: first hit with a margin ⇒ facet
        if radius > 0.0 {
            let mut rng = SplitMix(0x5eed_5e75_u64 ^ (m as u64) << 7 ^ n as u64);
            let mut d = vec![0.0; n];
            for ray in 0..2 * m {
                if ray < m {
                    if decided[ray] {
                        continue;
                    }
                    d.copy_from_slice(&a[ray * n..(ray + 1) * n]);
                } else {
                    for v in d.iter_mut() {
                        *v = rng.normal();
                    }
                }
                let (mut t1, mut k1, mut t2) = (f64::INFINITY, usize::MAX, f64::INFINITY);
                for i in 0..m {
                    if !enabled[i] {
                        continue;
                    }
                    let ad = lp_dot(&a[i * n..(i + 1) * n], &d);
                    if ad <= 0.0 {
                        continue;
                    }
                    let t = b[i] / ad;
                    if t < t1 {
                        t2 = t1;
                        t1 = t;
                        k1 = i;
                    } else if t < t2 {
                        t2 = t;
                    }
                }
                if k1 != usize::MAX && !decided[k1] {
                    let ad = lp_dot(&a[k1 * n..(k1 + 1) * n], &d);
                    if (t2 - t1) * ad > 4.0 * thresh(k1) {
                        decided[k1] = true;
                    }
                }
            }
        }

        // 4. one LP per remaining row, rows considered in index order. The LP
        //    runs over a pool of rows (the certified facets plus rows added by
        //    constraint generation), which is sound both ways: a maximum over
        //    the pool ≤ limit proves redundancy (the pool relaxes the other
        //    rows), and a pool point beyond the limit that satisfies every
        //    enabled row proves irredundancy. Violated rows join the pool.
        let mut pool: Vec<bool> = (0..m).map(|i| decided[i] && enabled[i]).collect();
        let mut mask = vec![false; m];
        let mut list: Vec<usize> = Vec::with_capacity(m);
        let mut st = ActiveSet::new(vec![0.0; n]);
        let zero = vec![0.0; n];
        for i in 0..m {
            if decided[i] {
                continue;
            }
            enabled[i] = false;
            let c = &a[i * n..(i + 1) * n];
            let limit = b[i] + thresh(i);
            let redundant = loop {
                list.clear();
                for k in 0..m {
                    mask[k] = pool[k] && enabled[k];
                    if mask[k] {
                        list.push(k);
                    }
                }
                st.reset(&zero);
                let status = st.maximize_rows(a, &b, &list, c, Some(limit))?;
                if status == Status::Optimal && st.value(&b) <= limit {
                    break true;
                }
                // candidate certificate: the point (or ray) must satisfy every enabled row
                let mut worst: Option<(usize, f64)> = None;
                for k in 0..m {
                    if !enabled[k] || mask[k] {
                        continue;
                    }
                    let row = &a[k * n..(k + 1) * n];
                    let viol = if status == Status::Unbounded {
                        lp_dot(row, &st.ray)
                    } else {
                        (lp_dot(row, &st.x) - b[k]) / thresh(k).max(f64::MIN_POSITIVE)
                    };
                    let bad = if status == Status::Unbounded {
                        viol > RAY_CERTIFICATE_TOL * lp_dot(&st.ray, &st.ray).sqrt()
                    } else {
                        viol > 0.0
                    };
                    if bad && worst.is_none_or(|(_, v)| viol > v) {
                        worst = Some((k, viol));
                    }
                }
                match worst {
                    None => break false,
                    Some((k, _)) => pool[k] = true,
                }
            };
            enabled[i] = !redundant;
            if !redundant {
                pool[i] = true;
            }
        }
        Ok((0..m).filter(|&i| enabled[i]).collect())
    }

    /// Chebyshev centre and radius: the largest ball `{c + u : ‖u‖₂ ≤ r}` in
    /// `P` (radius `+inf` with some interior point if `P` contains arbitrarily
    /// large balls; radius 0 for a flat, non-empty `P`). The radius is the
    /// polished LP value.
    ///
    /// # Errors
    /// [`Error::EmptySet`] with the Farkas certificate if `P` is empty;
    /// [`Error::Solver`] if the LP fails.
    pub fn chebyshev_center(&self) -> Result<(DVector<f64>, f64)> {
        match self.phase1()? {
            Phase1::Feasible { center, radius } => Ok((DVector::from_vec(center.clone()), *radius)),
            Phase1::Infeasible { certificate } => Err(Error::EmptySet {
                context: "Chebyshev centre of an empty polytope".into(),
                stage: None,
                facet: None,
                certificate: Some(certificate.clone()),
            }),
        }
    }

    /// Whether `P` is empty (Chebyshev radius below `−feasibility · s`).
    ///
    /// # Errors
    /// [`Error::Solver`] if the LP fails.
    pub fn is_empty(&self) -> Result<bool> {
        Ok(matches!(self.phase1()?, Phase1::Infeasible { .. }))
    }

    /// Farkas certificate `y ≥ 0`, `yᵀH = 0`, `yᵀh < 0` if `P` is empty,
    /// `None` otherwise.
    ///
    /// # Errors
    /// [`Error::Solver`] if the LP fails.
    pub fn emptiness_certificate(&self) -> Result<Option<DVector<f64>>> {
        Ok(match self.phase1()? {
            Phase1::Infeasible { certificate } => Some(DVector::from_vec(certificate.clone())),
            Phase1::Feasible { .. } => None,
        })
    }

    /// Whether `P` is bounded (the empty set is bounded).
    ///
    /// # Errors
    /// [`Error::Solver`] if an LP fails.
    pub fn is_bounded(&self) -> Result<bool> {
        if self.is_empty()? {
            return Ok(true);
        }
        let n = self.dim();
        let mut dirs = DMatrix::zeros(2 * n, n);
        for j in 0..n {
            dirs[(j, j)] = 1.0;
            dirs[(n + j, j)] = -1.0;
        }
        Ok(self.support(&dirs)?.iter().all(|v| v.is_finite()))
    }

    /// For each row `x` of `points` (`k × n`): `H_i x ≤ h_i + tol · s_i` for
    /// all `i`, with `s_i = max(|h_i|, Σ_j |H_ij x_j|)` (scale-invariant).
    /// `tol` defaults to [`Tolerances::containment`].
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`], and
    /// [`Error::InvalidArgument`] for a negative or non-finite `tol`.
    pub fn contains(&self, points: &DMatrix<f64>, tol: Option<f64>) -> Result<Vec<bool>> {
        let n = self.dim();
        if points.ncols() != n {
            return Err(Error::dim(
                "points",
                format!("(k, {n})"),
                format!("{:?}", points.shape()),
            ));
        }
        check::finite_matrix("points", points)?;
        let tol = tol.unwrap_or(self.tol.containment);
        if !tol.is_finite() || tol < 0.0 {
            return Err(Error::invalid(
                "tol",
                format!("must be finite and ≥ 0, got {tol}"),
            ));
        }
        let m = self.n_facets();
        let mut out = Vec::with_capacity(points.nrows());
        for r in 0..points.nrows() {
            let mut inside = true;
            for i in 0..m {
                let row = &self.rows[i * n..(i + 1) * n];
                let mut s = 0.0;
                let mut mag = 0.0;
                for j in 0..n {
                    let v = row[j] * points[(r, j)];
                    s += v;
                    mag += v.abs();
                }
                let hi = self.h_vec[i];
                if s - hi > tol * hi.abs().max(mag) {
                    inside = false;
                    break;
                }
            }
            out.push(inside);
        }
        Ok(out)
    }

    /// Whether `other ⊆ P`: `h_other(H_i) ≤ h_i + containment · max(|h_i|, |h_other(H_i)|)`
    /// for every row. An empty `other` is contained in everything.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`]; errors of `other.support`.
    pub fn contains_set(&self, other: &dyn SupportFunction) -> Result<bool> {
        check::dimension("other", other.dim(), self.dim())?;
        if self.n_facets() == 0 {
            return Ok(true);
        }
        let hs = other.support(&self.h_mat)?;
        if hs.iter().any(|v| *v == f64::NEG_INFINITY) {
            return Ok(true);
        }
        let t = self.tol.containment;
        Ok(hs
            .iter()
            .zip(self.h_vec.iter())
            .all(|(&v, &h)| v <= h + t * h.abs().max(v.abs())))
    }

    /// Bounding box `(lo, hi)` (polished LP values).
    ///
    /// # Errors
    /// [`Error::EmptySet`] (with certificate) if empty, [`Error::Unbounded`]
    /// if some coordinate is unbounded.
    pub fn bounding_box(&self) -> Result<(DVector<f64>, DVector<f64>)> {
        if let Some(cert) = self.emptiness_certificate()? {
            return Err(Error::EmptySet {
                context: "bounding box of an empty polytope".into(),
                stage: None,
                facet: None,
                certificate: Some(cert.iter().copied().collect()),
            });
        }
        let n = self.dim();
        let mut dirs = DMatrix::zeros(2 * n, n);
        for j in 0..n {
            dirs[(j, j)] = 1.0;
            dirs[(n + j, j)] = -1.0;
        }
        let s = self.support(&dirs)?;
        if let Some(j) = s.iter().position(|v| !v.is_finite()) {
            return Err(Error::Unbounded {
                context: format!("bounding box: coordinate {} is unbounded", j % n),
            });
        }
        Ok((
            DVector::from_fn(n, |j, _| -s[n + j]),
            DVector::from_fn(n, |j, _| s[j]),
        ))
    }
}

impl SupportFunction for Polytope {
    fn dim(&self) -> usize {
        Polytope::dim(self)
    }
    fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>> {
        Polytope::support(self, directions)
    }
}

#[inline]
fn lp_dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Deterministic generator for the ray-shooting directions.
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

fn check_box(lo: &DVector<f64>, hi: &DVector<f64>) -> Result<()> {
    if lo.is_empty() {
        return Err(Error::dim("lo", "length n ≥ 1", "length 0"));
    }
    if lo.len() != hi.len() {
        return Err(Error::dim(
            "hi",
            format!("length {}", lo.len()),
            format!("length {}", hi.len()),
        ));
    }
    check::finite("lo", lo.as_slice())?;
    check::finite("hi", hi.as_slice())?;
    if let Some(j) = (0..lo.len()).find(|&j| lo[j] > hi[j]) {
        return Err(Error::invalid(
            "lo, hi",
            format!("lo[{j}] = {} > hi[{j}] = {}", lo[j], hi[j]),
        ));
    }
    Ok(())
}

/// A zonotope `{c + G ξ : ‖ξ‖∞ ≤ 1}` (centre `c ∈ Rⁿ`, generators `G`, `n × p`).
#[derive(Clone, Debug, PartialEq)]
pub struct Zonotope {
    center: DVector<f64>,
    generators: DMatrix<f64>,
}

impl Zonotope {
    /// A zonotope from its centre and generators (`p = 0` gives a point).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `c` is empty or `G` has a different
    /// number of rows; [`Error::NonFinite`].
    pub fn new(center: DVector<f64>, generators: DMatrix<f64>) -> Result<Self> {
        let n = center.len();
        if n == 0 {
            return Err(Error::dim("center", "length n ≥ 1", "length 0"));
        }
        if generators.nrows() != n {
            return Err(Error::dim(
                "generators",
                format!("({n}, p)"),
                format!("{:?}", generators.shape()),
            ));
        }
        check::finite("center", center.as_slice())?;
        check::finite_matrix("generators", &generators)?;
        Ok(Zonotope { center, generators })
    }

    /// The box `[lo, hi]`: centre `(lo + hi)/2`, generators `diag((hi − lo)/2)`.
    ///
    /// # Errors
    /// As [`Polytope::from_box`].
    pub fn from_box(lo: &DVector<f64>, hi: &DVector<f64>) -> Result<Self> {
        check_box(lo, hi)?;
        let c = (lo + hi) * 0.5;
        let g = DMatrix::from_diagonal(&((hi - lo) * 0.5));
        Ok(Zonotope {
            center: c,
            generators: g,
        })
    }

    /// Centre `c`.
    pub fn center(&self) -> &DVector<f64> {
        &self.center
    }
    /// Generators `G` (`n × p`).
    pub fn generators(&self) -> &DMatrix<f64> {
        &self.generators
    }
    /// Ambient dimension `n`.
    pub fn dim(&self) -> usize {
        self.center.len()
    }

    /// Linear image `M Z = {M c + M G ξ}` for `M` of shape `k × n`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] (also for `k = 0`), [`Error::NonFinite`].
    pub fn map(&self, m: &DMatrix<f64>) -> Result<Zonotope> {
        if m.ncols() != self.dim() || m.nrows() == 0 {
            return Err(Error::dim(
                "M",
                format!("(k, {}) with k ≥ 1", self.dim()),
                format!("{:?}", m.shape()),
            ));
        }
        check::finite_matrix("M", m)?;
        Ok(Zonotope {
            center: m * &self.center,
            generators: m * &self.generators,
        })
    }

    /// Minkowski sum: centres added, generators concatenated.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if the dimensions differ.
    pub fn minkowski_sum(&self, other: &Zonotope) -> Result<Zonotope> {
        let n = self.dim();
        check::dimension("other", other.dim(), n)?;
        let (p1, p2) = (self.generators.ncols(), other.generators.ncols());
        let mut g = DMatrix::zeros(n, p1 + p2);
        g.columns_mut(0, p1).copy_from(&self.generators);
        g.columns_mut(p1, p2).copy_from(&other.generators);
        Ok(Zonotope {
            center: &self.center + &other.center,
            generators: g,
        })
    }

    /// `h_Z(a) = aᵀc + ‖Gᵀa‖₁` for each row `a` of `directions`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`].
    pub fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>> {
        check_directions(directions, self.dim())?;
        Ok(self.support_unchecked(directions))
    }

    fn support_unchecked(&self, directions: &DMatrix<f64>) -> DVector<f64> {
        let k = directions.nrows();
        let n = self.dim();
        let p = self.generators.ncols();
        DVector::from_fn(k, |r, _| {
            let mut v = 0.0;
            for j in 0..n {
                v += directions[(r, j)] * self.center[j];
            }
            for g in 0..p {
                let mut s = 0.0;
                for j in 0..n {
                    s += directions[(r, j)] * self.generators[(j, g)];
                }
                v += s.abs();
            }
            v
        })
    }

    /// Axis-aligned bounding box `c ± Σ_g |G_{·g}|`.
    pub fn bounding_box(&self) -> (DVector<f64>, DVector<f64>) {
        let r = DVector::from_fn(self.dim(), |j, _| {
            self.generators.row(j).iter().map(|v| v.abs()).sum::<f64>()
        });
        (&self.center - &r, &self.center + &r)
    }

    /// Exact H-representation, for dimension ≤ 4.
    ///
    /// For a full-dimensional zonotope the facet normals are the normals of
    /// the hyperplanes spanned by `(n−1)`-subsets of linearly independent
    /// generators, each with offset `h_Z(±ν)`. A flat zonotope (rank `r < n`)
    /// gets equality pairs `±v` for a basis of the orthogonal complement of
    /// `range G` plus the facets of the `r`-dimensional zonotope in its affine
    /// hull. Parallel normals are merged.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for dimension above 4 (the facet count grows
    /// as `p^(n−1)`; use support functions instead).
    pub fn to_polytope(&self) -> Result<Polytope> {
        let n = self.dim();
        if n > 4 {
            return Err(Error::invalid(
                "zonotope",
                format!("to_polytope is implemented for dimension ≤ 4 (exact facet enumeration), got {n}; use support functions"),
            ));
        }
        let gmax = self
            .generators
            .column_iter()
            .map(|g| g.norm())
            .fold(0.0, f64::max);
        let gens: Vec<DVector<f64>> = self
            .generators
            .column_iter()
            .filter(|g| g.norm() > ZERO_GENERATOR_TOL * gmax && g.norm() > 0.0)
            .map(|g| g.into_owned())
            .collect();
        let p = gens.len();
        let mut normals: Vec<DVector<f64>> = Vec::new();
        let (u_basis, rank) = if p == 0 {
            (DMatrix::zeros(n, 0), 0)
        } else {
            let gm = DMatrix::from_columns(&gens);
            let svd = gm.clone().svd(true, false);
            let u = svd.u.ok_or_else(|| Error::Solver {
                context: "zonotope SVD".into(),
                status: "no U".into(),
            })?;
            let smax = svd.singular_values.max();
            let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
            order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
            let r = order
                .iter()
                .filter(|&&i| {
                    svd.singular_values[i] > GENERATOR_RANK_TOL * smax * (n.max(p) as f64)
                })
                .count();
            let cols: Vec<DVector<f64>> = order[..r]
                .iter()
                .map(|&i| u.column(i).into_owned())
                .collect();
            (
                if r == 0 {
                    DMatrix::zeros(n, 0)
                } else {
                    DMatrix::from_columns(&cols)
                },
                r,
            )
        };
        // orthogonal complement of range(G): equality pairs
        if rank < n {
            let mut basis: Vec<DVector<f64>> =
                (0..rank).map(|k| u_basis.column(k).into_owned()).collect();
            for e in 0..n {
                let mut v = DVector::zeros(n);
                v[e] = 1.0;
                for _ in 0..2 {
                    for q in &basis {
                        let s = q.dot(&v);
                        v -= q * s;
                    }
                }
                let nv = v.norm();
                if nv > COMPLEMENT_TOL {
                    v /= nv;
                    normals.push(v.clone());
                    normals.push(-v.clone());
                    basis.push(v);
                }
                if basis.len() == n {
                    break;
                }
            }
        }
        if rank == 1 {
            let u = u_basis.column(0).into_owned();
            normals.push(u.clone());
            normals.push(-u);
        } else if rank >= 2 {
            // generators in coordinates of range(G)
            let gr: Vec<DVector<f64>> = gens.iter().map(|g| u_basis.transpose() * g).collect();
            let k = rank - 1;
            let mut subset: Vec<usize> = (0..k).collect();
            loop {
                let rows: Vec<&DVector<f64>> = subset.iter().map(|&s| &gr[s]).collect();
                if let Some(nu) = generalized_cross(&rows, rank) {
                    let lifted = &u_basis * nu;
                    normals.push(lifted.clone());
                    normals.push(-lifted);
                }
                // next k-subset of 0..p
                let mut i = k;
                loop {
                    if i == 0 {
                        break;
                    }
                    i -= 1;
                    if subset[i] < p - k + i {
                        subset[i] += 1;
                        for j in i + 1..k {
                            subset[j] = subset[j - 1] + 1;
                        }
                        i = usize::MAX;
                        break;
                    }
                }
                if i != usize::MAX {
                    break;
                }
            }
        }
        // merge parallel normals
        let mut seen: HashMap<Vec<i64>, ()> = HashMap::new();
        let mut uniq: Vec<DVector<f64>> = Vec::new();
        for v in normals {
            let key: Vec<i64> = v
                .iter()
                .map(|x| (x * 1_099_511_627_776.0).round() as i64)
                .collect();
            if seen.insert(key, ()).is_none() {
                uniq.push(v);
            }
        }
        let mut hm = DMatrix::zeros(uniq.len(), n);
        for (r, v) in uniq.iter().enumerate() {
            hm.row_mut(r).copy_from(&v.transpose());
        }
        let hv = self.support_unchecked(&hm);
        Ok(Polytope::from_normalised(hm, hv, Tolerances::default()))
    }
}

/// Unit normal of the hyperplane spanned by `r − 1` vectors of `Rʳ` (r ≤ 4),
/// by cofactors; `None` if they are linearly dependent.
fn generalized_cross(rows: &[&DVector<f64>], r: usize) -> Option<DVector<f64>> {
    let k = rows.len();
    debug_assert_eq!(k + 1, r);
    let mut nu = DVector::zeros(r);
    let mut scale = 1.0;
    for v in rows {
        scale *= v.norm();
    }
    for col in 0..r {
        let mut minor = DMatrix::zeros(k, k);
        for (i, v) in rows.iter().enumerate() {
            let mut cc = 0;
            for j in 0..r {
                if j != col {
                    minor[(i, cc)] = v[j];
                    cc += 1;
                }
            }
        }
        let det = if k == 0 { 1.0 } else { minor.determinant() };
        nu[col] = if col % 2 == 0 { det } else { -det };
    }
    let nn = nu.norm();
    if nn <= CROSS_PRODUCT_TOL * scale || nn == 0.0 {
        return None;
    }
    Some(nu / nn)
}

impl SupportFunction for Zonotope {
    fn dim(&self) -> usize {
        Zonotope::dim(self)
    }
    fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>> {
        Zonotope::support(self, directions)
    }
}
