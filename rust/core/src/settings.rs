//! Numerical tolerances, in one documented place.
//!
//! Every decision the set code takes in floating point — "is this point
//! inside?", "is this row redundant?", "is this set empty?", "is this row
//! zero?" — compares two numbers with a tolerance. All of these tolerances
//! live in [`Tolerances`] and all of them are **relative to the scale of the
//! numbers being compared**, never absolute:
//!
//! * rows of a polytope are normalised to unit 2-norm, so offsets `h_i` are
//!   distances and have the units of the state;
//! * a comparison `u ≤ v` is accepted when `u − v ≤ tol · s`, where `s` is the
//!   magnitude of the terms that entered the comparison. For containment of a
//!   point `x` in the half-space `H_i x ≤ h_i` this is
//!   `s = max(|h_i|, Σ_j |H_ij x_j|)`; for an LP value `v` compared with `h_i`
//!   it is `s = max(|h_i|, |v|, ρ)` with `ρ` the Chebyshev radius of the
//!   polytope; for emptiness it is the magnitude `Σ_i y_i |h_i|` of the Farkas
//!   combination.
//!
//! The contract's shorthand `tol · max(1, |h_i|)` is refined here: the floor
//! `1` would be an absolute length and would make a box of half-width `1e-8`
//! behave differently from the unit box. With homogeneous scales as above,
//! scaling a problem by any positive factor changes no decision: a box of
//! half-width `1e-8` or `1e8` behaves exactly like the unit box (this is
//! tested). The price is that a row through the origin (`h_i = 0`) tested at
//! the origin is compared exactly, which is the correct answer there.

/// The tolerances of every floating-point decision in rempc-core.
///
/// All values are dimensionless and relative (see the module docs). The
/// defaults suit double precision problems whose data are accurate to about
/// nine significant digits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Constraint slack accepted as "satisfied", relative to scale (default `1e-9`).
    /// Used for emptiness decisions: a set is empty when its Chebyshev radius is
    /// below `−feasibility · s`.
    pub feasibility: f64,
    /// A row is redundant when the maximum of its normal over the other rows
    /// is at most `h_i + redundancy · s` (default `1e-9`).
    pub redundancy: f64,
    /// A row whose 2-norm is below `zero_row` times the largest row norm of the
    /// matrix is a zero row (default `1e-12`).
    pub zero_row: f64,
    /// Default tolerance of [`crate::sets::Polytope::contains`] (default `1e-9`).
    pub containment: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { feasibility: 1e-9, redundancy: 1e-9, zero_row: 1e-12, containment: 1e-9 }
    }
}

impl Tolerances {
    /// Checks that every tolerance is finite and in `[0, 1)`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] naming the offending field.
    pub fn validate(&self) -> crate::Result<()> {
        for (name, v) in [
            ("feasibility", self.feasibility),
            ("redundancy", self.redundancy),
            ("zero_row", self.zero_row),
            ("containment", self.containment),
        ] {
            if !v.is_finite() || !(0.0..1.0).contains(&v) {
                return Err(crate::Error::invalid(
                    format!("Tolerances.{name}"),
                    format!("must be finite and in [0, 1), got {v}"),
                ));
            }
        }
        Ok(())
    }
}
