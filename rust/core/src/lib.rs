//! # rempc-core
//!
//! The numerical core of rempc, robust economic model predictive control
//! (Broomhead, Manzie, Shekhar, Brear and Hield, CDC 2014), in pure Rust.
//!
//! * [`error`]: the one error type every fallible function returns.
//!
//! Nothing here knows about Python: `cargo test` and `cargo bench` need no
//! interpreter. The `rempc-py` crate converts arrays and maps [`Error`] to
//! Python exceptions.
#![warn(missing_docs)]

pub mod error;

pub use error::{Error, Result};
