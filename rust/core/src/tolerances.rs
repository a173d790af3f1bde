//! Numerical tolerances: every threshold a floating-point decision of rempc-core takes, in
//! one documented place.
//!
//! Two kinds live here:
//!
//! * the adjustable ones, carried by value: [`Tolerances`] (every set decision of a
//!   [`crate::sets::Polytope`]) and [`QpTolerances`] (a [`crate::qp::DenseQp`]); the SQP's
//!   stopping tolerances are user settings, [`crate::mpc::SqpSettings`];
//! * the fixed ones, the named constants below, grouped by the algorithm that uses them
//!   (horizon SQP, reduced QP, LP active set, sets, nilpotent feedback). Each says what it
//!   decides and relative to which scale.
//!
//! # Relative, never absolute
//!
//! Every decision the set code takes in floating point — "is this point
//! inside?", "is this row redundant?", "is this set empty?", "is this row
//! zero?" — compares two numbers with a tolerance. All of these tolerances
//! are **relative to the scale of the numbers being compared**, never absolute:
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

/// The tolerances of every decision a [`crate::sets::Polytope`] takes.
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
    /// A computed row (of a preimage or an image) whose 2-norm is at most `zero_row` times
    /// the magnitude of the terms that formed it is a zero row (cancellation); rows given
    /// as data are zero only when exactly zero. No row is compared with another row's
    /// scale. Default `1e-12`.
    pub zero_row: f64,
    /// Default tolerance of [`crate::sets::Polytope::contains`] (default `1e-9`).
    pub containment: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            feasibility: 1e-9,
            redundancy: 1e-9,
            zero_row: 1e-12,
            containment: 1e-9,
        }
    }
}

impl Tolerances {
    /// Checks that every tolerance is finite and in `[0, 1)`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] naming the offending field.
    pub fn validate(&self) -> crate::Result<()> {
        unit_interval(
            "Tolerances",
            &[
                ("feasibility", self.feasibility),
                ("redundancy", self.redundancy),
                ("zero_row", self.zero_row),
                ("containment", self.containment),
            ],
        )
    }
}

/// The relative tolerances of [`crate::qp::DenseQp`] (see [`crate::qp::dense`] for where
/// each one enters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpTolerances {
    /// Inequality violation accepted as satisfied, relative to
    /// `|b_i| + ‖a_i‖‖x‖` (default `1e-10`).
    pub feasibility: f64,
    /// Linear dependence of a new row on the active set: `‖d₂‖ ≤ dependence ·
    /// ‖J‖_F ‖a_p‖` (default `1e-12`).
    pub dependence: f64,
    /// Violation of a linearly dependent row (or residual of a dependent
    /// equality row) that is accepted as degenerate rather than infeasible,
    /// relative as for `feasibility` (default `1e-8`).
    pub degenerate: f64,
}

impl Default for QpTolerances {
    fn default() -> Self {
        QpTolerances {
            feasibility: 1e-10,
            dependence: 1e-12,
            degenerate: 1e-8,
        }
    }
}

impl QpTolerances {
    /// Checks that every tolerance is finite and in `[0, 1)`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] naming the offending field.
    pub fn validate(&self) -> crate::Result<()> {
        unit_interval(
            "QpTolerances",
            &[
                ("feasibility", self.feasibility),
                ("dependence", self.dependence),
                ("degenerate", self.degenerate),
            ],
        )
    }
}

/// The one rule of an adjustable tolerance: finite and in `[0, 1)`.
fn unit_interval(owner: &str, fields: &[(&str, f64)]) -> crate::Result<()> {
    for &(name, v) in fields {
        if !v.is_finite() || !(0.0..1.0).contains(&v) {
            return Err(crate::Error::invalid(
                format!("{owner}.{name}"),
                format!("must be finite and in [0, 1), got {v}"),
            ));
        }
    }
    Ok(())
}

// ------------------------------------------------------------------------- the horizon SQP

/// The proximal regularisation `μ` added to every Gauss–Newton Hessian of the horizon SQP
/// (see [`crate::mpc`]): it makes each QP strictly convex and vanishes at a fixed point.
pub const GN_REGULARISATION: f64 = 1e-9;

/// clarabel's tolerance for the intermediate QPs of the SQP (those whose Hessian was taken
/// away from the solution; their step is corrected by the next QP anyway). Never tighter
/// than `qp_tol`.
pub const INTERMEDIATE_QP_TOL: f64 = 1e-6;

/// The relative model mismatch (see [`crate::mpc`]) below which the next QP runs at the
/// tight `qp_tol`: the previous model predicted the gradient this well, so this QP is
/// expected to be the last one.
pub const TIGHTEN_MISMATCH: f64 = 1e-4;

/// The relative model mismatch (see [`crate::mpc`]) below which the next QP of the SQP keeps
/// the last QP's `P` instead of the Gauss–Newton model at the new iterate (a correction
/// step, see "The kept model" there). Above it the model is re-assembled. On the genset
/// (CT-TEMPC, 1,200 closed-loop steps) 1e-2 kept the SQP iteration counts (mean 2.93
/// against 2.94) at the same optima; 1e-1 added an iteration to 6 % of the steps.
pub const KEEP_MODEL_MISMATCH: f64 = 1e-2;

/// The last step, in the scaled variables (`‖D⁻¹d‖∞ / (1 + ‖D⁻¹v‖∞)`, `D` each variable's
/// typical magnitude), up to which its QP's model may be kept. Warm-started closed-loop
/// steps on the genset move 0.08–1.4 (p10–p90) at their first QP, and this bound leaves
/// their iteration counts as they are without it; a cold start's first step (from the
/// target at every stage) is 3.3, and keeping its model led the SQP to another stationary
/// point of the non-convex cost in 11 iterations instead of 3.
pub const KEEP_MODEL_STEP: f64 = 1.0;

/// A second kept model in a row needs the mismatch to have fallen by this factor since the
/// last QP (the kept `P` still contracts the iteration); otherwise the model is
/// re-assembled.
pub const KEEP_MODEL_CONTRACTION: f64 = 0.1;

/// Per-row relative constraint violation (relative to the row's own terms) above which an
/// answer of the dense active-set method is rejected and clarabel solves the QP instead.
pub const ACTIVE_SET_FEAS_TOL: f64 = 1e-9;

/// Range `(min, max)` of the typical variable magnitudes the QPs are scaled by (from the
/// one-variable facets of the output set; 1 where no facet bounds a variable alone).
pub const VARIABLE_SCALE_RANGE: (f64, f64) = (1e-6, 1e6);

/// A Tracking weight `Q`, `R` is positive semidefinite when its eigenvalues are
/// `≥ −PSD_TOL · (1 + max |w_ij|)`.
pub const PSD_TOL: f64 = 1e-12;

/// The null space of `[A − I, B]`, the steady target's coordinates (see
/// `SteadyTargetSolver`): the right singular vectors whose singular values are at most
/// `STEADY_RANK_TOL` times the largest.
pub const STEADY_RANK_TOL: f64 = 1e-10;

/// Singular values of the economic cost's feature matrix at most `FEATURE_RANK_TOL` times
/// the largest are dropped: the steady target's tie-break keeps the span of the others.
pub const FEATURE_RANK_TOL: f64 = 1e-10;

/// The cyclic Jacobi eigensolver of the stage Hessians stops when the squared off-diagonal
/// mass is at most `JACOBI_OFF_DIAGONAL_TOL` times the squared Frobenius norm.
pub const JACOBI_OFF_DIAGONAL_TOL: f64 = 1e-32;

// ------------------------------------------------------------------------- the reduced QP

/// The reduced dense QP's feasibility and degeneracy tolerances ([`QpTolerances`]): rows
/// held to rounding level, so that the answer passes the per-row certificate
/// ([`ACTIVE_SET_FEAS_TOL`]).
pub const REDUCED_QP_FEAS_TOL: f64 = 1e-13;

/// Relative violation of an inequality row that is constant on the equality-feasible set
/// (e.g. a pure-state output at stage 0) still taken as satisfied.
pub const CONSTANT_ROW_TOL: f64 = 1e-9;

/// An inequality row is constant on the equality-feasible set when its reduced row
/// `a_i Z` is at most `VANISHING_ROW_TOL · ‖a_i‖`.
pub const VANISHING_ROW_TOL: f64 = 1e-10;

/// Singular values of the row-normalised equality matrix at most
/// `NULL_SPACE_RANK_TOL · rows · max(σ_max, 1)` span the null space.
pub const NULL_SPACE_RANK_TOL: f64 = 1e-11;

/// The reduced QP's warm-start check accepts multipliers `≥ −GUESS_DUAL_TOL · (1 + ‖y‖∞)`.
pub const GUESS_DUAL_TOL: f64 = 1e-9;

/// The reduced QP's warm-start check accepts rows with
/// `g_iθ − r_i ≤ GUESS_PRIMAL_TOL · (|r_i| + Σ_j |g_ij θ_j|)`.
pub const GUESS_PRIMAL_TOL: f64 = 1e-10;

/// A guessed row whose component orthogonal to the rows before it is at most
/// `GUESS_DEPENDENCE · ‖row‖` sends the QP to the dual method.
pub const GUESS_DEPENDENCE: f64 = 1e-10;

/// A reduced-Hessian pivot at most `GUESS_PIVOT · max diag` sends the QP to the dual method.
pub const GUESS_PIVOT: f64 = 1e-14;

// ------------------------------------------------------------------------- the LP active set

/// A row joining the LP's working set is dependent when its component orthogonal to the
/// working rows is at most `LP_DEPENDENCE_TOL` times its norm.
pub const LP_DEPENDENCE_TOL: f64 = 1e-11;

/// The projected objective vanishes (a vertex of the working set) at or below
/// `LP_STATIONARY_TOL · ‖c‖`.
pub const LP_STATIONARY_TOL: f64 = 1e-12;

/// LP multipliers above `−LP_MULTIPLIER_TOL · ‖c‖` count as non-negative.
pub const LP_MULTIPLIER_TOL: f64 = 1e-13;

/// The LP ratio test skips rows with `a_iᵀp ≤ LP_RATIO_DIRECTION_TOL · ‖p‖` (parallel to
/// the step).
pub const LP_RATIO_DIRECTION_TOL: f64 = 1e-12;

/// Two step lengths of the LP ratio test tie within `LP_RATIO_TIE_TOL · (|t₁| + |t₂|)`.
pub const LP_RATIO_TIE_TOL: f64 = 1e-13;

// ------------------------------------------------------------------------- sets

/// [`crate::sets::Polytope::image`] needs `σ_min > SINGULAR_MAP_TOL · σ_max`.
pub const SINGULAR_MAP_TOL: f64 = 1e-13;

/// A ray proves a row irredundant in [`crate::sets::Polytope::minimal_indices`] only if it
/// leaves an enabled row by more than `RAY_CERTIFICATE_TOL · ‖ray‖`.
pub const RAY_CERTIFICATE_TOL: f64 = 1e-12;

/// [`crate::sets::Zonotope::to_polytope`] drops generators at most `ZERO_GENERATOR_TOL`
/// times the longest.
pub const ZERO_GENERATOR_TOL: f64 = 1e-14;

/// The rank of a zonotope's generator matrix counts singular values above
/// `GENERATOR_RANK_TOL · σ_max · max(n, p)`.
pub const GENERATOR_RANK_TOL: f64 = 1e-12;

/// A unit coordinate vector adds a direction to the orthogonal complement of the
/// generators' range when its residual after projection exceeds `COMPLEMENT_TOL` (of a unit
/// vector: an absolute length is a relative one here).
pub const COMPLEMENT_TOL: f64 = 1e-8;

/// A facet normal from the generalised cross product is degenerate at or below
/// `CROSS_PRODUCT_TOL` times the product of its generators' norms.
pub const CROSS_PRODUCT_TOL: f64 = 1e-12;

// ------------------------------------------------------------------------- nilpotent feedback

/// Relative tolerance of the recursion `L_{j+1} = A L_j + B M_j` and of `L_{N_np} = 0`
/// (against the scale of the whole sequence).
pub const RECURSION_TOL: f64 = 1e-9;

/// Rank decisions of the deadbeat staircase and of the reachability test: singular values
/// of `B` above `RANGE_RANK_TOL · σ_max` and above `RANGE_RANK_TOL · (‖A‖ + ‖B‖)` span its
/// range.
pub const RANGE_RANK_TOL: f64 = 1e-12;

/// Pseudo-inverses drop singular values below `PINV_RANK_TOL · σ_max`.
pub const PINV_RANK_TOL: f64 = 1e-13;

/// An uncontrollable part is nilpotent when `‖A^k‖ ≤ NILPOTENT_POWER_TOL · ‖A‖^k`.
pub const NILPOTENT_POWER_TOL: f64 = 1e-10;

/// `(A, B)` reaches zero in `N_np` steps when the residual of `A^{N_np}` against the range
/// of `[B, AB, …]` is at most `REACH_RESIDUAL_TOL` times the scale of `A^{N_np}`.
pub const REACH_RESIDUAL_TOL: f64 = 1e-8;

// ------------------------------------------------------------------------- projection, invariant sets

/// Fourier–Motzkin elimination treats a coefficient of a unit row at most `FM_ZERO_TOL` in
/// magnitude as zero (the row does not involve the eliminated variable).
pub const FM_ZERO_TOL: f64 = 1e-12;

/// Fourier–Motzkin refuses (with [`crate::Error::EliminationTooLarge`]) an elimination step
/// that would form more rows than this, before forming them: the count is the rows free of
/// the variable plus the combinations of a positive and a negative row that Chernikov's rule
/// admits (`sets/elimination.rs`). A step over the bound first makes its system irredundant
/// (LP redundancy removal, about `m²` LP work: about 0.5 s for 3,500 rows in 5-D on the
/// benchmark machine of docs/benchmarks.md) and counts again from that new base; only a
/// step over the bound from an irredundant system is refused. Since the rows carry their
/// histories the facet-rich 6-D sources of the benchmarks (60 and 120 facets onto 3-D) stay
/// under the bound; a 4-D source of 200 facets onto 3-D is refused at its first step.
pub const FM_MAX_ROWS: usize = 5_000;

/// Fourier–Motzkin (with histories, `sets/elimination.rs`) tests each pair of a positive
/// and a negative row against Chernikov's rule before forming it, a bitset union; a step
/// with more pairs than this is refused without testing them (like one that would form
/// more than [`FM_MAX_ROWS`] rows). `4·10⁶` tests cost a few milliseconds.
pub const FM_MAX_PAIRS: usize = 4_000_000;

/// The 2-D support-function walk of the projections stops with an error after this many
/// support queries (each found facet and vertex costs one; real polygons need far fewer).
pub const SUPPORT_WALK_MAX_QUERIES: usize = 100_000;

/// An invariance certificate accepts `h_{A S ⊕ W}(H_i) ≤ h_i + INVARIANCE_TOL · s_i`, with
/// `s_i = max(|h_i|, ρ)` the offset's magnitude and `ρ` the set's Chebyshev radius.
pub const INVARIANCE_TOL: f64 = 1e-9;

/// A matrix is Schur stable for the mRPI when its spectral radius is below
/// `1 − SCHUR_MARGIN` (the bound of the approximation grows as `1 / (1 − ρ)`).
pub const SCHUR_MARGIN: f64 = 1e-9;
