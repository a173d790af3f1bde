//! The MPC horizon problem: built once, updated and solved each step (Gauss–Newton SQP over
//! exact reduced active-set QPs, clarabel as the fallback).
//!
//! Where things are:
//!
//! | file | what |
//! |---|---|
//! | `spec.rs` | [`MpcSpec`], [`StageCost`], [`Terminal`], [`OffsetCost`] and their validation |
//! | `settings.rs` | [`SqpSettings`], [`QpMethod`] |
//! | `solution.rs` | [`SolveStatus`] (and the one table from clarabel's), [`MpcSolution`], [`TargetSolution`] |
//! | `layout.rs` | where each variable and row of the horizon problem sits; its constraint rows, stage maps and right-hand side |
//! | `assembly.rs` | sparse-assembly helpers: stage maps, the Hessian pattern, triplets, variable scales |
//! | `sqp/` | the SQP workspace (`mod.rs`: build, scale, one QP), its Gauss–Newton model (`model.rs`) and iteration (`iterate.rs`) |
//! | `jacobi.rs` | the allocation-free eigensolver of the stage Hessians |
//! | `horizon.rs` | [`MpcSolver`] |
//! | `step.rs` | [`HorizonStep`]: a controller's whole step (w ∈ W, target, solves, certificate, fallback) in one call |
//! | `observer.rs` | [`SteadyObserver`]: the constant-gain offset-free observer update of a step from measurements |
//! | `target.rs` | [`SteadyTargetSolver`] |
//!
//! # The horizon problem (docs/method.md §4)
//!
//! Decision variables, stage-interleaved for a banded KKT system:
//! `v = [u_0, x_1, u_1, x_2, …, u_{N−1}, x_N, t_x, t_u, s]` where `x_0 = x̂` is fixed,
//! `t_x ∈ R^{k1}`, `t_u ∈ R^{k2}` are the slacks of the 1-norm offset cost and `s ≥ 0` the
//! output-constraint slacks of the soft problem. Constraints:
//!
//! ```text
//!   x_{j+1} = A x_j + B u_j + c                  j = 0 … N−1
//!   H (C x_j + D u_j) ≤ h_j (+ s_j when soft)    j = 0 … N−1
//!   SteadyState:  (A − I) x_N + B u_{N−1} = −c, H (C x_N + D u_{N−1}) ≤ h_s (+ s_N when soft)
//!   Fixed:        x_N = x*_s
//!   offset:       −t_x ≤ Q_V (x_N − x*_s) ≤ t_x,   −t_u ≤ R_V (u_{N−1} − u*_s) ≤ t_u
//! ```
//!
//! `c` is a known affine term, zero unless set ([`MpcSolver::set_affine`]; `B_d d̂` on an
//! offset-free controller, docs/method.md §9); it enters only the right-hand side.
//!
//! The objective is `Σ_j ℓ_j(ζ_j) + 1ᵀt_x + 1ᵀt_u + ρ 1ᵀs`, with `ζ_j` an affine function of
//! `v`: `ζ_j = z_j` (Economic), `ζ_j = z_j − z_a + z*_s` (EconomicShifted, `z_a = (x_N, u_{N−1})`),
//! `ζ_j = z_j − z_a` with `ℓ = ‖·‖²_{diag(Q,R)}` (Tracking).
//!
//! # Gauss–Newton SQP
//!
//! With `ℓ(ζ) = Σ_i w_i r_i(ζ)²` and `J_i = ∇r_i`, the model at the iterate `v_k` is
//! `f(v_k) + ∇f(v_k)ᵀd + ½ dᵀ(G + μI)d`, `∇f = 2Σ w_i r_i J_i + c_lin`, `G ⪰ 0` the stage
//! Hessians `2Σ w_i (J_iJ_iᵀ + 2 r_i Q_i)` (`Q_i` the Hessian of `r_i`: zero for an affine
//! residual, where `G` is Gauss–Newton's `2Σ w_i J_iJ_iᵀ`) with each stage's negative
//! eigenvalues clipped to zero — or, for the first QP of a warm start, the one step taken
//! without a line search, replaced by their absolute values (`sqp/model.rs`) — and `μ = 1e-9`
//! a proximal regularisation (it makes each QP strictly convex and vanishes at a
//! fixed point `d = 0`, so it does not move the solution). The QP is posed in the absolute
//! variable `w = v_k + d`: `min ½wᵀPw + (∇f − Pv_k)ᵀw` subject to the (linear) constraints, so
//! that only `P`'s values and `q` change between iterations, never the constraint data.
//! The first QP (from the shifted previous plan, which may be infeasible for the new `x̂`) is
//! accepted whole; from then on every iterate is feasible and the step is globalised by Armijo
//! backtracking on the true objective (convex combinations of feasible points stay feasible).
//! Stop when the relative decrease is `≤ tol` and either `‖d‖∞ ≤ tol (1 + ‖v‖∞)` or the
//! predicted decrease `−∇fᵀd ≤ tol (1 + |f|)` (first-order stationarity: a cost blind to some
//! variable leaves a flat direction along which the QP step is only noise).
//!
//! Inexact SQP with a model certificate: after a full step to the QP solution `w`, compare the
//! true gradient `∇f(w)` with the QP model's `∇f(v_k) + (G + μI)(w − v_k)`. The QP's
//! multipliers make `w` a KKT point of the model with the real (linear) constraints, so the
//! gap is exactly the real problem's stationarity residual: when `‖D(∇f(w) − g_model)‖∞ ≤
//! max(tol, qp_tol)·(1 + ‖D∇f(w)‖∞)` (`D` the variable scaling) after a QP solved at `qp_tol`,
//! the SQP stops without a confirming QP. QPs whose model is still inaccurate (relative gap
//! above [`TIGHTEN_MISMATCH`], e.g. the first one from the shifted plan) run at the looser
//! [`INTERMEDIATE_QP_TOL`]; the step-based stop above only ends the SQP after a tight QP.
//!
//! The confirming QP: where the gap is below [`TIGHTEN_MISMATCH`] but above the certificate's
//! tolerance (the usual case after the second QP of a step, the gap then ~1e-5), the next QP
//! only has to confirm that `w` is a KKT point, and its step is ~1e-9. Stationarity does not
//! depend on which positive definite `P` the QP uses, so that QP keeps the last one (the
//! model is not re-assembled at `w`: no stage Hessians, no reduced Hessian) and, where the
//! last QP was answered by the dense method's guess, its working set's factors: two
//! triangular solves, the multipliers and the row checks (`ReducedQp::resolve_linear`). Its
//! step is judged by the same stopping rule; a step that does not meet it is discarded and
//! the QP solved in full on the model at `w`.
//!
//! The kept model: a QP whose model gap is above [`TIGHTEN_MISMATCH`] but below
//! [`KEEP_MODEL_MISMATCH`] (a correction step: typically the second QP of a step) also keeps
//! the last QP's `P`, with the linear term `∇f(w) − P w` of the new iterate. Any positive
//! definite `P` gives a descent step and the same stopping tests (the gap is measured against
//! the `P` actually used); a `P` taken one step earlier differs from the model at `w` by
//! `O(‖d‖)`, so the correction it computes is off by `O(‖d‖·‖d₊‖)`, second order. The QP then
//! needs no stage Hessians and no reduced Hessian, and where its working set is the last
//! one's, the guess reuses the factor of its reduced Hessian (two triangular solves). A
//! model is kept only after a step of at most [`KEEP_MODEL_STEP`] in the scaled variables
//! (not after a cold start's first QP), a second time in a row only if the gap has fallen
//! by [`KEEP_MODEL_CONTRACTION`]; otherwise it is re-assembled at `w`. A kept model's step
//! ends the SQP only when it is small, or by the certificate at the next iterate: the
//! predicted decrease `−∇fᵀd` measures stationarity only for the model at `v` (with a
//! model one step old it stopped a test's SQP 2e-7 (relative) above the optimum), and where
//! its line search fails the model at `v` is assembled and the QP solved again.
//!
//! Tracking is a pure QP: solved once.
//!
//! With the reduced active-set QPs a warm step allocates nothing but the returned plan
//! (`u`, `x`, `y`): every buffer, the stage Hessians' eigen-decompositions (cyclic Jacobi in
//! place) included, lives in the solver (tests/mpc_alloc.rs).
//!
//! # The QP solver
//!
//! With [`QpMethod::ActiveSet`] (the default) each QP is solved in reduced form: the
//! equality rows eliminated by a null-space basis built once, the small dense QP left solved
//! by an active-set method warm-started from the previous QP's active set
//! (the crate-private `qp::reduced`); an answer is accepted only if it satisfies every original row to
//! [`ACTIVE_SET_FEAS_TOL`] relative to the row's own terms, otherwise clarabel solves the
//! QP. The soft problem's QPs take the same path: its slacks are eliminated, so its reduced
//! QP is the hard problem's, each relaxed output row an exact penalty `ρ (row)⁺` of it (a
//! bound `y ≤ ρ` on the row's multiplier in the dual active-set method). From N = 30, or
//! where the reduced form would be too large, the same active-set method runs on the stage
//! form instead (the soft problem stays on the dense form, or clarabel beyond its size) (the crate-private `qp::structured`: a Riccati recursion
//! per iteration, `(x_N, u_{N−1})` carried as an augmented state, `O(N)` per QP);
//! [`QpMethod::Dense`] and [`QpMethod::Structured`] force one form.
//! [`QpMethod::Clarabel`] uses clarabel for every QP. The exact answers of the active-set
//! method count as "tight" QPs for the stopping tests below.
//!
//! The clarabel problem is built once per solver (sparsity of `P` = the union of every
//! Gauss–Newton coupling, i.e. a dense block over the variables of each `ζ_j`, plus the diagonal);
//! each step updates `b` (x̂, targets, offsets), and each SQP iteration `P`'s values and `q`.
//! Presolve and zero-dropping are off so that data updates are always accepted.

// dense index loops over small matrices read better than iterator chains here

mod assembly;
mod horizon;
mod jacobi;
mod layout;
mod observer;
mod settings;
mod solution;
mod spec;
mod sqp;
mod step;
mod target;

pub use horizon::MpcSolver;
pub use observer::{ObserverSpec, ObserverUpdate, SteadyObserver};
pub use settings::{QpMethod, SqpSettings};
pub use solution::{map_clarabel_status, MpcSolution, SolveStatus, TargetSolution};
pub use spec::{MpcSpec, OffsetCost, StageCost, Terminal};
pub use step::{
    Certificate, DisturbanceTest, Fallback, HorizonStep, Injection, ObserverReport, StepMemory,
    StepOutcome, StepSpec, StepStatus, PLAN_TOL, W_MEMBERSHIP_TOL,
};
pub use target::SteadyTargetSolver;

pub use crate::tolerances::{
    ACTIVE_SET_FEAS_TOL, GN_REGULARISATION, INTERMEDIATE_QP_TOL, KEEP_MODEL_CONTRACTION,
    KEEP_MODEL_MISMATCH, KEEP_MODEL_STEP, TIGHTEN_MISMATCH,
};
