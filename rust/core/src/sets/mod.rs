//! H-polytopes and zonotopes, the sets of the tightened constraints.
//!
//! * [`Polytope`] (`polytope.rs`): `P = {x ∈ Rⁿ : H x ≤ h}` with rows of `H` of unit
//!   2-norm. Its support function `h_P(a) = max{aᵀx : x ∈ P}` is an LP, solved by the
//!   dense active-set method of [`crate::lp`] and polished onto the active rows,
//!   so values are exact to rounding; `h_P(a) = +∞` along unbounded directions
//!   and `−∞` for an empty `P`. Redundancy removal, [`Polytope::minimal`], is in
//!   `redundancy.rs`; projections and images of any matrix in `projection.rs`, Minkowski
//!   sums in `minkowski.rs` (in the plane by the polygon's edges, `planar.rs`), convex
//!   hulls in `hull.rs`; the certificates of all of
//!   these (a result against the support function of the exact set) in `certificate.rs`.
//! * [`Zonotope`] (`zonotope.rs`): `Z = {c + G ξ : ‖ξ‖∞ ≤ 1}` with the closed-form support
//!   function `h_Z(a) = aᵀc + ‖Gᵀa‖₁`.
//!
//! The Pontryagin difference of `P` and any set `Q` is
//! `P ⊖ Q = {z : z + q ∈ P ∀ q ∈ Q} = {z : H_i z ≤ h_i − h_Q(H_i) ∀ i}`,
//! exact for every `Q`, including those that do not contain the origin
//! (`[0, 2] ⊖ {1} = [−1, 1]`).
//!
//! Every decision uses the relative tolerances of [`crate::tolerances::Tolerances`].

use crate::check;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

mod base_support;
mod certificate;
mod elimination;
mod hull;
mod minkowski;
mod planar;
mod polytope;
mod projection;
mod redundancy;
mod zonotope;

pub use certificate::SetCertificate;
pub use polytope::Polytope;
pub(crate) use projection::support_walk;
pub use projection::ProjectionMethod;
pub use zonotope::Zonotope;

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

pub(super) fn check_directions(directions: &DMatrix<f64>, n: usize) -> Result<()> {
    if directions.ncols() != n {
        return Err(Error::dim(
            "directions",
            format!("(k, {n})"),
            format!("{:?}", directions.shape()),
        ));
    }
    check::finite_matrix("directions", directions)
}

/// `lo` and `hi` are the bounds of a non-empty box: same length ≥ 1, finite, `lo ≤ hi`.
pub(super) fn check_box(lo: &DVector<f64>, hi: &DVector<f64>) -> Result<()> {
    if lo.is_empty() {
        return Err(Error::dim("lo", "length n ≥ 1", "length 0"));
    }
    check::length("hi", hi.len(), lo.len())?;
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
