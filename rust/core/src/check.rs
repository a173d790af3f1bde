//! Argument validation: the one implementation of every shape and finiteness rule.
//!
//! Every public entry point of the crate validates its arguments with these helpers, so a
//! rule is written once and its message reads the same wherever it fires:
//!
//! * shapes: `"{what}: expected (r, c), got (r', c')"` ([`Error::DimensionMismatch`]);
//! * lengths: `"{what}: expected length n, got length n'"`;
//! * finiteness: `"{what} contains a non-finite entry at index i"` ([`Error::NonFinite`]),
//!   `i` the flat index, row-major for matrices (numpy's order, as the Python caller sees it).
//!
//! Domain rules (a square `A`, `lo ≤ hi`, a PSD weight) live beside the type they protect
//! and are built from these.

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::tolerances::PSD_TOL;

/// `"(r, c)"`, the shape of a matrix as every message writes it.
pub(crate) fn shape_of(m: &DMatrix<f64>) -> String {
    format!("({}, {})", m.nrows(), m.ncols())
}

/// Every entry of `v` is finite.
///
/// # Errors
/// [`Error::NonFinite`] with the index of the first offending entry.
pub(crate) fn finite(what: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite {
            what: what.to_string(),
            index,
        }),
        None => Ok(()),
    }
}

/// Every entry of `m` is finite.
///
/// # Errors
/// [`Error::NonFinite`] with the row-major index of the first offending entry.
pub(crate) fn finite_matrix(what: &str, m: &DMatrix<f64>) -> Result<()> {
    if m.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    let (r, c) = m.shape();
    for i in 0..r {
        for j in 0..c {
            if !m[(i, j)].is_finite() {
                return Err(Error::NonFinite {
                    what: what.to_string(),
                    index: i * c + j,
                });
            }
        }
    }
    Ok(())
}

/// `v` has length `len`.
///
/// # Errors
/// [`Error::DimensionMismatch`].
pub(crate) fn length(what: &str, got: usize, len: usize) -> Result<()> {
    count(what, "length", got, len)
}

/// A set argument has dimension `dim`.
///
/// # Errors
/// [`Error::DimensionMismatch`].
pub(crate) fn dimension(what: &str, got: usize, dim: usize) -> Result<()> {
    count(what, "dimension", got, dim)
}

/// `"{what}: expected {unit} {expected}, got {unit} {got}"` unless they agree.
fn count(what: &str, unit: &str, got: usize, expected: usize) -> Result<()> {
    if got != expected {
        return Err(Error::dim(
            what,
            format!("{unit} {expected}"),
            format!("{unit} {got}"),
        ));
    }
    Ok(())
}

/// `m` is `rows × cols`.
///
/// # Errors
/// [`Error::DimensionMismatch`].
pub(crate) fn shape(what: &str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(Error::dim(what, format!("({rows}, {cols})"), shape_of(m)));
    }
    Ok(())
}

/// `v` has length `len` and finite entries.
///
/// # Errors
/// [`Error::DimensionMismatch`], then [`Error::NonFinite`].
pub(crate) fn vector(what: &str, v: &[f64], len: usize) -> Result<()> {
    length(what, v.len(), len)?;
    finite(what, v)
}

/// `m` is `rows × cols` with finite entries.
///
/// # Errors
/// [`Error::DimensionMismatch`], then [`Error::NonFinite`].
pub(crate) fn matrix(what: &str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    shape(what, m, rows, cols)?;
    finite_matrix(what, m)
}

/// The symmetric part `(m + mᵀ)/2` of a square `m`, which must be positive semidefinite
/// (eigenvalues `≥ −PSD_TOL · (1 + max |m_ij|)`, [`PSD_TOL`]).
///
/// # Errors
/// [`Error::InvalidArgument`] if it is not.
pub(crate) fn psd(what: &str, m: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let sym = (m + m.transpose()) * 0.5;
    let scale = sym.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let eig = sym.clone().symmetric_eigenvalues();
    if eig.iter().any(|&e| e < -PSD_TOL * (1.0 + scale)) {
        return Err(Error::invalid(what, "must be positive semidefinite"));
    }
    Ok(sym)
}
