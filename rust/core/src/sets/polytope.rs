//! The H-polytope `{x ∈ Rⁿ : H x ≤ h}`: construction, support function (an LP polished to
//! the exact vertex value), Pontryagin difference, intersection, maps, Chebyshev centre,
//! emptiness with a Farkas certificate, containment and bounding box.

use super::{check_box, check_directions, SupportFunction};
use crate::check;
use crate::lp::{self, ActiveSet, Phase1, Status};
use crate::tolerances::{Tolerances, SINGULAR_MAP_TOL};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use std::sync::OnceLock;

/// An H-polytope `{x ∈ Rⁿ : H x ≤ h}` (possibly unbounded or empty).
///
/// Rows of `H` are kept at unit 2-norm (offsets are then distances). The
/// object is an immutable value; results of the Chebyshev-ball LP (used as
/// the feasible start of every other LP) are cached inside.
#[derive(Clone, Debug)]
pub struct Polytope {
    pub(super) h_mat: DMatrix<f64>,
    pub(super) h_vec: DVector<f64>,
    /// `H` row-major (the LPs' layout).
    pub(super) rows: Vec<f64>,
    pub(super) tol: Tolerances,
    pub(super) phase1: OnceLock<Phase1>,
}

impl Polytope {
    /// `{x : H x ≤ h}` with default [`Tolerances`].
    ///
    /// Each row is normalised to unit 2-norm in its own scale (its norm is computed without
    /// underflow or overflow), so rows of any magnitude, `1e-300` to `1e300`, side by side,
    /// describe the same set as their normalised forms. Only an exactly zero row is a zero
    /// row: it is dropped if `0 ≤ h_i` and makes the polytope empty otherwise (stored as the
    /// canonical infeasible system `x₀ ≤ −1, −x₀ ≤ −1`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `H` has no columns or `h` has the wrong
    /// length, [`Error::NonFinite`] for NaN/inf entries, [`Error::Overflow`] if a
    /// normalised offset `h_i / ‖H_i‖` is not representable.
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
        let zeros = vec![0.0; m];
        Self::build(&h_mat, &h_vec, &zeros, &zeros, tol, "Polytope")
    }

    /// Normalises rows and handles zero rows; inputs already validated.
    ///
    /// `row_scale[i]` and `off_scale[i]` are the magnitudes of the terms that formed row
    /// `i` and its offset (0 for data given as they are): a row whose norm is at most
    /// `zero_row · row_scale[i]` is zero (cancellation left nothing of it), and such a row
    /// closes the set when `h_i < −feasibility · off_scale[i]`. No other row enters a
    /// row's decisions: each row is judged in its own scale.
    ///
    /// # Errors
    /// [`Error::Overflow`] (naming `what`) if an entry or a normalised offset is not finite.
    pub(super) fn build(
        h_mat: &DMatrix<f64>,
        h_vec: &DVector<f64>,
        row_scale: &[f64],
        off_scale: &[f64],
        tol: Tolerances,
        what: &str,
    ) -> Result<Self> {
        let (m, n) = h_mat.shape();
        check::no_overflow(what, h_mat.iter())?;
        check::no_overflow(what, h_vec.iter())?;
        let norms: Vec<f64> = (0..m)
            .map(|i| check::row_norm(h_mat.row(i).iter()))
            .collect();
        let mut keep = Vec::with_capacity(m);
        for i in 0..m {
            if norms[i] == 0.0 || norms[i] <= tol.zero_row * row_scale[i] {
                if h_vec[i] < -tol.feasibility * off_scale[i] {
                    return Ok(Self::canonical_empty(n, tol));
                }
                continue;
            }
            keep.push(i);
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
        check::no_overflow(what, hv.iter())?;
        Ok(Self::from_normalised(hm, hv, tol))
    }

    /// [`Self::build`] for the systems the set operations form internally from rows taken
    /// as they are (row and offset scales 0: only an exactly zero row is a zero row). Never
    /// user input, which [`Polytope::new`] rejects unless finite: offsets computed as
    /// support values may be infinite and mean what they say, an offset `+∞` (a support
    /// value along an unbounded direction) is no constraint and drops its row, an offset
    /// `−∞` (a support value of an empty set) makes the set empty. Every other entry must
    /// be finite.
    ///
    /// # Errors
    /// As [`Self::build`]: [`Error::Overflow`] (naming `what`) for a NaN or an infinite
    /// normal entry.
    pub(super) fn from_rows(
        h_mat: &DMatrix<f64>,
        h_vec: &DVector<f64>,
        tol: Tolerances,
        what: &str,
    ) -> Result<Self> {
        if h_vec.iter().any(|&v| v == f64::NEG_INFINITY) {
            return Ok(Self::canonical_empty(h_mat.ncols(), tol));
        }
        let keep: Vec<usize> = (0..h_vec.len())
            .filter(|&i| h_vec[i] != f64::INFINITY)
            .collect();
        let zeros = vec![0.0; keep.len()];
        if keep.len() == h_vec.len() {
            return Self::build(h_mat, h_vec, &zeros, &zeros, tol, what);
        }
        let hm = h_mat.select_rows(&keep);
        let hv = h_vec.select_rows(&keep);
        Self::build(&hm, &hv, &zeros, &zeros, tol, what)
    }

    /// [`Self::from_normalised`] for computed offsets: an error if one overflowed.
    pub(super) fn computed(
        h_mat: DMatrix<f64>,
        h_vec: DVector<f64>,
        tol: Tolerances,
        what: &str,
    ) -> Result<Self> {
        check::no_overflow(what, h_vec.iter())?;
        Ok(Self::from_normalised(h_mat, h_vec, tol))
    }

    pub(super) fn from_normalised(
        h_mat: DMatrix<f64>,
        h_vec: DVector<f64>,
        tol: Tolerances,
    ) -> Self {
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

    pub(super) fn canonical_empty(n: usize, tol: Tolerances) -> Self {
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
                _ => {
                    // a finite LP whose optimum overflowed is not "unbounded"
                    let v = st.value(b);
                    check::no_overflow("support function", std::iter::once(&v))?;
                    v
                }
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
        Ok(match self.maximize_from(&mut st, direction.as_slice())? {
            None => (f64::INFINITY, None),
            Some(v) => (v, Some(DVector::from_vec(st.x.clone()))),
        })
    }

    /// `h_P(c)` by the LP from the state `st` (which ends at the maximiser), `None` if `c`
    /// is unbounded on `P` (`P` non-empty, `st` at a point of it).
    ///
    /// # Errors
    /// [`Error::Solver`] if the LP fails, [`Error::Overflow`] if the value or the maximiser
    /// is not representable.
    pub(super) fn maximize_from(&self, st: &mut ActiveSet, c: &[f64]) -> Result<Option<f64>> {
        let b = self.h_vec.as_slice();
        match st.maximize(&self.rows, b, None, c, None)? {
            Status::Unbounded => Ok(None),
            _ => {
                let v = st.value(b);
                check::no_overflow("support function", std::iter::once(&v).chain(&st.x))?;
                Ok(Some(v))
            }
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
        Self::computed(
            self.h_mat.clone(),
            &self.h_vec - hq,
            self.tol,
            "Pontryagin difference",
        )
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
        check::length("t", t.len(), n)?;
        check::finite_matrix("M", m)?;
        check::finite("t", t.as_slice())?;
        let hm = &self.h_mat * m;
        let hv = &self.h_vec - &self.h_mat * t;
        let habs = self.h_mat.abs();
        let row_scale = terms(&habs, &m.abs());
        let off_scale: Vec<f64> = (habs * t.abs())
            .iter()
            .zip(self.h_vec.iter())
            .map(|(s, h)| s + h.abs())
            .collect();
        Self::build(&hm, &hv, &row_scale, &off_scale, self.tol, "preimage")
    }

    /// Image `{M x : x ∈ P}` for any `M` of shape `k × n`: for a square, well-conditioned
    /// `M` the closed form (rows `H M⁻¹`), otherwise by projection (non-square or singular
    /// maps; a rank-deficient image is flat and carries equality pairs). See
    /// `projection.rs`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `M` has `n` columns and at least one row;
    /// [`Error::NonFinite`]; [`Error::Overflow`] if an offset of the image is not
    /// representable; [`Error::Solver`] if an LP or the SVD fails.
    pub fn image(&self, m: &DMatrix<f64>) -> Result<Polytope> {
        let n = self.dim();
        super::projection::check_map(m, n)?;
        // work with M̃ = M / s (s = max |M_ij|), so that neither the singular values nor
        // the inverse over- or underflow: M P = s (M̃ P)
        let s = m.amax();
        if m.nrows() != n || s == 0.0 {
            return self.image_by_projection(m);
        }
        let mt = m / s;
        let sv = mt.clone().singular_values();
        let smax = sv.max();
        let smin = sv.min();
        if smax == 0.0 || smin <= SINGULAR_MAP_TOL * smax {
            return self.image_by_projection(m);
        }
        let Some(inv) = mt.try_inverse() else {
            return self.image_by_projection(m);
        };
        // H M⁻¹ = (H M̃⁻¹) / s, whose rows normalise to those of H M̃⁻¹ with offsets
        // s h_i / ‖(H M̃⁻¹)_i‖
        check::no_overflow("image (the inverse of M)", inv.iter())?;
        let hm = &self.h_mat * &inv;
        let row_scale = terms(&self.h_mat.abs(), &inv.abs());
        let zeros = vec![0.0; hm.nrows()];
        let hv = &self.h_vec * s;
        Self::build(&hm, &hv, &row_scale, &zeros, self.tol, "image")
    }

    /// Translate: `P + t = {x + t : x ∈ P}` (offsets `h + H t`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`].
    pub fn translate(&self, t: &DVector<f64>) -> Result<Polytope> {
        let n = self.dim();
        check::vector("t", t.as_slice(), n)?;
        Self::computed(
            self.h_mat.clone(),
            &self.h_vec + &self.h_mat * t,
            self.tol,
            "translate",
        )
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

/// The 2-norm of each row of `|A| |B|`: the magnitude of the terms that form the rows of
/// `A B` (a row of `A B` much shorter than this is cancellation, not data).
fn terms(a_abs: &DMatrix<f64>, b_abs: &DMatrix<f64>) -> Vec<f64> {
    let p = a_abs * b_abs;
    (0..p.nrows())
        .map(|i| check::row_norm(p.row(i).iter()))
        .collect()
}

impl SupportFunction for Polytope {
    fn dim(&self) -> usize {
        Polytope::dim(self)
    }
    fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>> {
        Polytope::support(self, directions)
    }
}
