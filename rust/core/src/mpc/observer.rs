//! [`SteadyObserver`]: the constant-gain (steady-state Kalman) update of an offset-free
//! observer, run inside a controller's native step (docs/method.md §9).
//!
//! The estimator's model is the controller's, in model coordinates, augmented with a
//! constant disturbance `d`:
//!
//! ```text
//!   x⁺ = A x + B u + B_d d,    d⁺ = d,    y_m = C_m x + C_d d
//! ```
//!
//! and one update, with the input `u` applied since the last one and the measurement `y_m`,
//! is the current-estimate form of the filter
//!
//! ```text
//!   x̂⁻ = A x̂ + B u + B_d d̂,   d̂⁻ = d̂,   e = y_m − C_m x̂⁻ − C_d d̂⁻,   [x̂; d̂] = [x̂⁻; d̂⁻] + L e
//! ```
//!
//! (the first update after construction or a reset only corrects). The gain `L` is computed
//! outside (the stabilising Riccati solution, `rempc.estimation`); this type applies it. Each
//! innovation is compared with its bound `β √S_ii` (`S` the innovation covariance): a
//! measurement that leaves it is reported ([`ObserverUpdate::innovation_ok`]), never an
//! error, and the estimate is still updated.

// dense index loops over small matrices read better than iterator chains here
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use crate::check;
use crate::error::{Error, Result};

/// The constant-gain offset-free observer (see the module docs).
#[derive(Clone, Debug)]
pub struct SteadyObserver {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    b_d: DMatrix<f64>,
    c_m: DMatrix<f64>,
    c_d: DMatrix<f64>,
    gain: DMatrix<f64>,
    bound: DVector<f64>,
    x0: DVector<f64>,
    d0: DVector<f64>,
    x: DVector<f64>,
    d: DVector<f64>,
    first: bool,
    // scratch: the prior and the innovation
    xp: DVector<f64>,
    e: DVector<f64>,
}

/// The outcome of one [`SteadyObserver::update`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObserverUpdate {
    /// Whether every innovation lies within its bound.
    pub innovation_ok: bool,
}

/// What a [`SteadyObserver`] is built from, model coordinates.
#[derive(Clone, Debug)]
pub struct ObserverSpec {
    /// `A` (n × n) and `B` (n × m): the controller's model.
    pub a: DMatrix<f64>,
    /// `B`.
    pub b: DMatrix<f64>,
    /// `B_d` (n × n_d; `n_d = 0` for a plain Kalman filter).
    pub b_d: DMatrix<f64>,
    /// `C_m` (p × n), the measured outputs.
    pub c_m: DMatrix<f64>,
    /// `C_d` (p × n_d).
    pub c_d: DMatrix<f64>,
    /// The gain `[L_x; L_d]` ((n + n_d) × p).
    pub gain: DMatrix<f64>,
    /// The innovation bounds `β √S_ii` (p), each > 0.
    pub bound: DVector<f64>,
    /// Initial estimates `x̂_0` (n) and `d̂_0` (n_d).
    pub x0: DVector<f64>,
    /// `d̂_0`.
    pub d0: DVector<f64>,
}

impl SteadyObserver {
    /// Check the shapes and build the observer.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] / [`Error::NonFinite`] for malformed matrices or vectors,
    /// [`Error::InvalidArgument`] for a bound that is not positive.
    pub fn new(spec: ObserverSpec) -> Result<Self> {
        let ObserverSpec {
            a,
            b,
            b_d,
            c_m,
            c_d,
            gain,
            bound,
            x0,
            d0,
        } = spec;
        let n = a.nrows();
        check::matrix("A", &a, n, n)?;
        check::matrix("B", &b, n, b.ncols())?;
        let nd = b_d.ncols();
        check::matrix("B_d", &b_d, n, nd)?;
        let p = c_m.nrows();
        check::matrix("C_m", &c_m, p, n)?;
        check::matrix("C_d", &c_d, p, nd)?;
        check::matrix("gain", &gain, n + nd, p)?;
        check::vector("innovation_bound", bound.as_slice(), p)?;
        if bound.iter().any(|&v| v <= 0.0) {
            return Err(Error::invalid(
                "innovation_bound",
                "every bound must be > 0",
            ));
        }
        check::vector("x0", x0.as_slice(), n)?;
        check::vector("d0", d0.as_slice(), nd)?;
        Ok(Self {
            x: x0.clone(),
            d: d0.clone(),
            xp: DVector::zeros(n),
            e: DVector::zeros(p),
            a,
            b,
            b_d,
            c_m,
            c_d,
            gain,
            bound,
            x0,
            d0,
            first: true,
        })
    }

    /// `(n, m, n_d, p)`.
    pub fn dims(&self) -> (usize, usize, usize, usize) {
        (
            self.a.nrows(),
            self.b.ncols(),
            self.b_d.ncols(),
            self.c_m.nrows(),
        )
    }

    /// The model the observer predicts with: `(A, B)`.
    pub fn model(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
        (&self.a, &self.b)
    }

    /// Back to the initial estimates; the next update only corrects.
    pub fn reset(&mut self) {
        self.x.copy_from(&self.x0);
        self.d.copy_from(&self.d0);
        self.first = true;
    }

    /// Replace the estimates (the next update predicts from them unless `first`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] / [`Error::NonFinite`] for bad vectors.
    pub fn set_estimate(&mut self, x: &DVector<f64>, d: &DVector<f64>, first: bool) -> Result<()> {
        check::vector("x_hat", x.as_slice(), self.a.nrows())?;
        check::vector("d_hat", d.as_slice(), self.b_d.ncols())?;
        self.x.copy_from(x);
        self.d.copy_from(d);
        self.first = first;
        Ok(())
    }

    /// The state estimate `x̂` (model coordinates).
    pub fn x(&self) -> &DVector<f64> {
        &self.x
    }

    /// The disturbance estimate `d̂`.
    pub fn d(&self) -> &DVector<f64> {
        &self.d
    }

    /// The last innovation `e`.
    pub fn innovation(&self) -> &DVector<f64> {
        &self.e
    }

    /// `B_d d̂` into `out` (n): the affine term of the prediction.
    pub fn affine_into(&self, out: &mut DVector<f64>) {
        out.gemv(1.0, &self.b_d, &self.d, 0.0);
    }

    /// One update with the input `u` applied since the last one (model coordinates; ignored
    /// on the first update, or when `None`) and the measurement `y` (model coordinates,
    /// `y_m − C_m x_offset`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] / [`Error::NonFinite`] for a `y` or `u` of the wrong
    /// length or with NaN/∞ entries (the estimate is left unchanged).
    pub fn update(&mut self, u: Option<&DVector<f64>>, y: &DVector<f64>) -> Result<ObserverUpdate> {
        let (n, m, nd, p) = self.dims();
        check::vector("y_meas", y.as_slice(), p)?;
        self.xp.copy_from(&self.x);
        match u {
            Some(u) if !self.first => {
                check::vector("u", u.as_slice(), m)?;
                self.xp.gemv(1.0, &self.a, &self.x, 0.0);
                self.xp.gemv(1.0, &self.b, u, 1.0);
                self.xp.gemv(1.0, &self.b_d, &self.d, 1.0);
            }
            _ => {}
        }
        self.first = false;
        self.e.copy_from(y);
        self.e.gemv(-1.0, &self.c_m, &self.xp, 1.0);
        self.e.gemv(-1.0, &self.c_d, &self.d, 1.0);
        let mut ok = true;
        for i in 0..p {
            ok &= self.e[i].abs() <= self.bound[i];
        }
        for i in 0..n {
            let mut s = self.xp[i];
            for k in 0..p {
                s += self.gain[(i, k)] * self.e[k];
            }
            self.x[i] = s;
        }
        for i in 0..nd {
            let mut s = self.d[i];
            for k in 0..p {
                s += self.gain[(n + i, k)] * self.e[k];
            }
            self.d[i] = s;
        }
        Ok(ObserverUpdate { innovation_ok: ok })
    }
}
