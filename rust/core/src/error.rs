//! The error type of rempc-core.
//!
//! Every fallible function returns [`Result<T>`]. Variants carry the data a
//! user needs to fix the call (which argument, what shape was expected). Solver
//! *outcomes* (infeasible step, iteration limit) are not errors: they are
//! statuses in result structs.

use thiserror::Error as ThisError;

/// Result alias used throughout rempc-core.
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong in rempc-core.
#[derive(Debug, Clone, PartialEq, ThisError)]
#[non_exhaustive]
pub enum Error {
    /// An argument has the wrong shape.
    #[error("{what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// Which argument (e.g. `"H"`, `"directions"`).
        what: String,
        /// The expected shape, in words (e.g. `"(k, 3)"`).
        expected: String,
        /// The shape received.
        got: String,
    },
    /// An argument contains NaN or an infinity where finite numbers are needed.
    #[error("{what} contains a non-finite entry at index {index}")]
    NonFinite {
        /// Which argument.
        what: String,
        /// Flat (row-major) index of the first offending entry.
        index: usize,
    },
    /// An argument violates a property other than its shape.
    #[error("{what}: {reason}")]
    InvalidArgument {
        /// Which argument.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A set that must be non-empty is empty.
    #[error("empty set: {context}")]
    EmptySet {
        /// What became empty (e.g. `"tightened stage 3, facet 7 (offset -0.2)"`).
        context: String,
        /// Tightening stage at which emptiness was detected, if any.
        stage: Option<usize>,
        /// Facet whose offset went negative or that closed the set, if known.
        facet: Option<usize>,
        /// Farkas multipliers y ≥ 0 with yᵀH = 0 and yᵀh < 0 certifying
        /// emptiness, when available.
        certificate: Option<Vec<f64>>,
    },
    /// A set that must be bounded is not (e.g. vertices of a cone).
    #[error("unbounded: {context}")]
    Unbounded {
        /// What is unbounded.
        context: String,
    },
    /// A result is not representable in double precision (an intermediate or final value
    /// overflowed to ±∞ or became NaN although every input was finite).
    #[error("overflow in {context}: the result is not representable in f64 (rescale the data)")]
    Overflow {
        /// What overflowed.
        context: String,
    },
    /// The memory a size argument asks for exceeds the stated limit
    /// ([`crate::MAX_WORKSPACE_BYTES`]), or its size overflows `usize`.
    #[error("{what}: {value} would need about {bytes} bytes of workspace, more than the limit of {limit} bytes")]
    TooLarge {
        /// Which argument (e.g. `"N"`).
        what: String,
        /// Its value.
        value: usize,
        /// The estimated workspace (saturated at `usize::MAX`).
        bytes: usize,
        /// The limit.
        limit: usize,
    },
    /// An iterative set recursion reached its iteration bound without converging, where the
    /// caller asked for the converged answer only (the partial result is an outcome, a
    /// status, otherwise).
    #[error("{what}: not converged in {iterations} iterations (the last iterate violates its invariance condition by {certificate:.3e}, relative)")]
    NotConverged {
        /// Which computation (e.g. `"max_control_invariant"`).
        what: String,
        /// The iterations taken (the bound).
        iterations: usize,
        /// The largest relative violation of the invariance condition by the last iterate.
        certificate: f64,
    },
    /// A Fourier–Motzkin elimination step would form more rows than its bound
    /// ([`crate::tolerances::FM_MAX_ROWS`]): refused from the signs of the eliminated column,
    /// before the rows are formed. Its own variant, so that a caller can take another route
    /// (the Python layer's vertex route) on this refusal and on nothing else.
    #[error("Fourier–Motzkin elimination: eliminating a coordinate of the {dim}-D system of {rows} rows would form more than {limit} rows: {zero} free of it and at least {combined} of its {positive}·{negative} combinations (those the histories of the rows admit); the vertex route (vertices, projected, hulled) is the method for such sources")]
    EliminationTooLarge {
        /// The dimension of the system the step eliminates from.
        dim: usize,
        /// Its rows.
        rows: usize,
        /// Rows with a positive coefficient in the eliminated column.
        positive: usize,
        /// Rows with a negative coefficient in it.
        negative: usize,
        /// Rows with a zero coefficient in it.
        zero: usize,
        /// The combinations of a positive and a negative row that the step would form: those
        /// Chernikov's rule admits (counted until the bound is passed, so at least this
        /// many), or all `positive · negative` for a single step without histories.
        combined: usize,
        /// The bound.
        limit: usize,
    },
    /// A numerical solver failed where an answer was required.
    #[error("solver failure in {context}: {status}")]
    Solver {
        /// What was being solved.
        context: String,
        /// The solver's status in words.
        status: String,
    },
}

impl Error {
    /// Shorthand for [`Error::DimensionMismatch`].
    pub fn dim(
        what: impl Into<String>,
        expected: impl Into<String>,
        got: impl Into<String>,
    ) -> Self {
        Error::DimensionMismatch {
            what: what.into(),
            expected: expected.into(),
            got: got.into(),
        }
    }

    /// Shorthand for [`Error::Overflow`].
    pub fn overflow(context: impl Into<String>) -> Self {
        Error::Overflow {
            context: context.into(),
        }
    }

    /// Shorthand for [`Error::InvalidArgument`].
    pub fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidArgument {
            what: what.into(),
            reason: reason.into(),
        }
    }
}
