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

/// The largest workspace, in bytes, a size argument (a horizon `N`, a number of steps) may
/// ask for: 4 GiB. A larger request is refused with [`Error::TooLarge`] before anything is
/// allocated, instead of aborting the process when the allocation fails.
pub const MAX_WORKSPACE_BYTES: usize = 4 << 30;

/// The workspace of `value` (argument `what`) is `f64s` doubles: at most
/// [`MAX_WORKSPACE_BYTES`]. `f64s = None` means the count overflowed `usize`.
///
/// # Errors
/// [`Error::TooLarge`].
pub(crate) fn workspace(what: &str, value: usize, f64s: Option<usize>) -> Result<()> {
    let bytes = f64s.and_then(|k| k.checked_mul(8));
    match bytes {
        Some(b) if b <= MAX_WORKSPACE_BYTES => Ok(()),
        _ => Err(Error::TooLarge {
            what: what.to_string(),
            value,
            bytes: bytes.unwrap_or(usize::MAX),
            limit: MAX_WORKSPACE_BYTES,
        }),
    }
}

/// Every value a computation produced is finite (its inputs were).
///
/// # Errors
/// [`Error::Overflow`] naming `context`.
pub(crate) fn no_overflow<'a>(context: &str, v: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    if v.into_iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::overflow(context))
    }
}

/// The 2-norm of `row`, computed without underflow or overflow of the squares (rows with
/// entries of 1e-300 or 1e300 have their true norm).
pub(crate) fn row_norm<'a>(row: impl IntoIterator<Item = &'a f64> + Clone) -> f64 {
    let amax = row.clone().into_iter().fold(0.0f64, |s, v| s.max(v.abs()));
    if amax == 0.0 || !amax.is_finite() {
        return amax;
    }
    let ss: f64 = row.into_iter().map(|v| (v / amax) * (v / amax)).sum();
    amax * ss.sqrt()
}
