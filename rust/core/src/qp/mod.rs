//! Quadratic programs: a dense solver, and the horizon QP reduced to a dense one.
//!
//! * [`dense`]: [`DenseQp`], convex QPs `min ½xᵀHx + fᵀx  s.t.  A_eq x = b_eq, A_in x ≤ b_in`
//!   by the Goldfarb–Idnani dual active-set method, polished to the exact optimum of its
//!   active set, warm-started from a guessed active set; allocation-free.
//! * `reduced` (crate-private): the horizon QP of [`crate::mpc`] in null-space form — the
//!   equality rows (dynamics, terminal condition) eliminated once per variable scaling — and
//!   solved by a warm-started guess of the active set or by [`DenseQp`].
//! * `structured` (crate-private): the same horizon QP in stage form, each active-set
//!   iteration's equality-constrained QP solved by a Riccati recursion (`O(N)` per QP), the
//!   artificial steady state carried as an augmented state.
//! * `kernels` (crate-private): the dense dot, `gemv`, Givens and triangular-solve kernels
//!   they share, and the product with the horizon QP's symmetric-upper sparse Hessian.
//!
//! Tolerances: [`QpTolerances`] (see [`crate::tolerances`]).

pub mod dense;
pub(crate) mod kernels;
pub(crate) mod reduced;
pub(crate) mod structured;

pub use crate::tolerances::QpTolerances;
pub use dense::{DenseQp, QpStatus};
