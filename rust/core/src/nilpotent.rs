//! Nilpotent disturbance feedback (paper Assumption 2; docs/method.md §2).
//!
//! A disturbance entering at time `k` is corrected by the gains
//! `K_0 … K_{N_np−1}`: its effect on the state after `j` steps is `L_j w` with
//!
//! ```text
//!     L_0 = I,   L_{j+1} = (A + B K_j) L_j = A L_j + B M_j,   L_{N_np} = 0,
//! ```
//!
//! where `M_j = K_j L_j` is the corresponding input correction. Only `L_j` and
//! `M_j` are ever needed ([`NilpotentFeedback`]).
//!
//! * [`deadbeat`]: one `K` with `A + BK` nilpotent, by the controllability
//!   staircase. With `U = [U₁ U₂]` orthonormal, `U₁` spanning `range B`,
//!   write `x = U₁ z₁ + U₂ z₂`; then `z₂⁺ = A₂₁ z₁ + A₂₂ z₂` is a smaller
//!   system with "input" `z₁`. Recursively find `K₂` with `A₂₂ + A₂₁K₂`
//!   nilpotent in `N₂` steps and choose `u` so that `z₁⁺ = K₂ z₂⁺` exactly
//!   (possible because `U₁ᵀB` has full row rank). After one step `z₁ = K₂ z₂`
//!   for good, so `A + BK` is nilpotent of index `N₂ + 1`. When `B` has full
//!   row rank, `K = −B⁺A` and `N_np = 1`. The number of steps is the
//!   controllability index. A pair whose uncontrollable part is not nilpotent
//!   is rejected.
//! * [`optimal`]: the LP over `(L_j, M_j)` minimising the total weighted
//!   tightening `T = Σ_i ω_i Σ_{j<N_np} h_W((C L_j + D M_j)ᵀ H_iᵀ)`, solved by
//!   clarabel and then polished: the nilpotency condition
//!   `A^N + Σ_j A^{N−1−j} B M_j = 0` is re-imposed exactly by a least-norm
//!   correction of the `M_j`, and the `L_j` are recomputed by the recursion.

use crate::check;
use crate::sets::{Polytope, SupportFunction, Zonotope};
use crate::tolerances::{
    NILPOTENT_POWER_TOL, PINV_RANK_TOL, RANGE_RANK_TOL, REACH_RESIDUAL_TOL, RECURSION_TOL,
};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

pub use crate::sets::SetRef;

/// Disturbance-feedback sequences `L_0 … L_{N_np}` (`n × n`, `L_0 = I`,
/// `L_{N_np} = 0`) and `M_0 … M_{N_np−1}` (`m × n`).
#[derive(Clone, Debug, PartialEq)]
pub struct NilpotentFeedback {
    /// `L_0 = I, …, L_{N_np} = 0` (`N_np + 1` matrices `n × n`).
    pub l: Vec<DMatrix<f64>>,
    /// `M_j = K_j L_j` (`N_np` matrices `m × n`).
    pub m: Vec<DMatrix<f64>>,
}

impl NilpotentFeedback {
    /// Checks shapes, `L_0 = I`, the recursion `L_{j+1} = A L_j + B M_j` and
    /// `L_{N_np} ≈ 0`, with relative tolerance `1e-9` against the scale of the
    /// whole sequence, `max_j (‖A‖ ‖L_j‖ + ‖B‖ ‖M_j‖)` (Frobenius norms), then
    /// stores `L_{N_np}` as exactly zero.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong shapes or counts,
    /// [`Error::NonFinite`], [`Error::InvalidArgument`] if the recursion or
    /// nilpotency does not hold.
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        l: Vec<DMatrix<f64>>,
        m: Vec<DMatrix<f64>>,
    ) -> Result<Self> {
        let (n, nu) = check_pair(a, b)?;
        if m.is_empty() {
            return Err(Error::dim("M", "N_np ≥ 1 matrices", "0 matrices"));
        }
        if l.len() != m.len() + 1 {
            return Err(Error::dim(
                "L",
                format!("{} matrices (N_np + 1)", m.len() + 1),
                format!("{} matrices", l.len()),
            ));
        }
        for (j, lj) in l.iter().enumerate() {
            check::matrix(&format!("L[{j}]"), lj, n, n)?;
        }
        for (j, mj) in m.iter().enumerate() {
            check::matrix(&format!("M[{j}]"), mj, nu, n)?;
        }
        let eye = DMatrix::<f64>::identity(n, n);
        if (&l[0] - &eye).amax() > RECURSION_TOL {
            return Err(Error::invalid("L[0]", "must be the identity"));
        }
        // One scale for the whole sequence: an LP-optimal sequence may put
        // almost nothing in its last steps, so a per-step scale would demand
        // an accuracy far below what the sequence as a whole carries.
        let an = a.norm();
        let bn = b.norm();
        let nn = m.len();
        let scale = (0..nn)
            .map(|j| an * l[j].norm() + bn * m[j].norm())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        for j in 0..nn {
            let next = a * &l[j] + b * &m[j];
            let err = (&l[j + 1] - &next).norm();
            if err > RECURSION_TOL * scale {
                return Err(Error::invalid(
                    format!("L[{}]", j + 1),
                    format!("recursion L[j+1] = A L[j] + B M[j] violated by {err:e} (sequence scale {scale:e})"),
                ));
            }
            if j + 1 == nn && next.norm() > RECURSION_TOL * scale {
                return Err(Error::invalid(
                    format!("L[{nn}]"),
                    format!(
                        "A L[N-1] + B M[N-1] must vanish (nilpotency), norm {:e} (sequence scale {scale:e})",
                        next.norm()
                    ),
                ));
            }
        }
        let mut l = l;
        l[nn] = DMatrix::zeros(n, n);
        l[0] = eye;
        Ok(NilpotentFeedback { l, m })
    }

    /// `N_np`, the number of steps after which a disturbance is cancelled.
    pub fn steps(&self) -> usize {
        self.m.len()
    }

    /// State dimension `n`.
    pub fn n_states(&self) -> usize {
        self.l[0].nrows()
    }

    /// Input dimension `m`.
    pub fn n_inputs(&self) -> usize {
        self.m[0].nrows()
    }
}

fn check_pair(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<(usize, usize)> {
    let n = a.nrows();
    if n == 0 || a.ncols() != n {
        return Err(Error::dim(
            "A",
            "(n, n) with n ≥ 1",
            format!("{:?}", a.shape()),
        ));
    }
    if b.nrows() != n || b.ncols() == 0 {
        return Err(Error::dim(
            "B",
            format!("({n}, m) with m ≥ 1"),
            format!("{:?}", b.shape()),
        ));
    }
    check::finite_matrix("A", a)?;
    check::finite_matrix("B", b)?;
    Ok((n, b.ncols()))
}

/// Orthonormal basis `U` (full `n × n`) with the first `r` columns spanning
/// `range(B)`, singular values of `B` and `r`.
fn range_split(b: &DMatrix<f64>, abs_tol: f64) -> (DMatrix<f64>, Vec<f64>, usize) {
    let n = b.nrows();
    let mut padded = DMatrix::zeros(n, b.ncols() + n);
    padded.columns_mut(0, b.ncols()).copy_from(b);
    let svd = padded.svd(true, false);
    let u = svd.u.unwrap_or_else(|| DMatrix::identity(n, n));
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let sv: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
    let smax = sv.first().copied().unwrap_or(0.0);
    let r = sv
        .iter()
        .filter(|&&s| s > abs_tol.max(RANGE_RANK_TOL * smax))
        .count();
    let cols: Vec<DVector<f64>> = order
        .iter()
        .take(n)
        .map(|&i| u.column(i).into_owned())
        .collect();
    (DMatrix::from_columns(&cols), sv, r)
}

fn pinv(m: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let smax = m.clone().singular_values().max();
    m.clone()
        .pseudo_inverse(PINV_RANK_TOL * smax.max(f64::MIN_POSITIVE))
        .map_err(|e| Error::Solver {
            context: "pseudo-inverse".into(),
            status: e.to_string(),
        })
}

/// Recursive staircase deadbeat: `K` (`m × n`) and its nilpotency index.
fn staircase(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    abs_tol: f64,
    depth: usize,
) -> Result<(DMatrix<f64>, usize)> {
    let n = a.nrows();
    let nu = b.ncols();
    if n == 0 {
        return Ok((DMatrix::zeros(nu, 0), 0));
    }
    let (u, _sv, r) = range_split(b, abs_tol);
    if r == 0 {
        // no input reaches this part: it must be nilpotent on its own
        let mut pw = DMatrix::<f64>::identity(n, n);
        let scale = a.norm().max(abs_tol);
        for k in 1..=n {
            pw = a * pw;
            if pw.norm() <= NILPOTENT_POWER_TOL * scale.powi(k as i32).max(abs_tol) {
                return Ok((DMatrix::zeros(nu, n), k));
            }
        }
        return Err(Error::invalid(
            "(A, B)",
            format!(
                "the pair is not controllable and its uncontrollable part (dimension {n}, staircase level {depth}) is not nilpotent: no deadbeat gain exists"
            ),
        ));
    }
    if r == n {
        let k = -pinv(b)? * a;
        return Ok((k, 1));
    }
    let u1 = u.columns(0, r).into_owned();
    let u2 = u.columns(r, n - r).into_owned();
    let a11 = u1.transpose() * a * &u1;
    let a12 = u1.transpose() * a * &u2;
    let a21 = u2.transpose() * a * &u1;
    let a22 = u2.transpose() * a * &u2;
    let b1 = u1.transpose() * b;
    let (k2, n2) = staircase(&a22, &a21, abs_tol, depth + 1)?;
    let b1p = pinv(&b1)?;
    let k = &b1p * ((&k2 * &a21 - &a11) * u1.transpose() + (&k2 * &a22 - &a12) * u2.transpose());
    Ok((k, n2 + 1))
}

/// A single gain `K` with `A + BK` nilpotent (staircase deadbeat design, see
/// the module docs), returned as `L_j = (A + BK)^j`, `M_j = K L_j`.
/// `N_np` is the controllability index (1 when `B` has full row rank, where
/// `K = −B⁺A`).
///
/// # Errors
/// [`Error::DimensionMismatch`], [`Error::NonFinite`] for bad input;
/// [`Error::InvalidArgument`] if no deadbeat gain exists (an uncontrollable
/// mode that is not at zero) or the computed gain fails the nilpotency check.
pub fn deadbeat(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<NilpotentFeedback> {
    let (n, _) = check_pair(a, b)?;
    let abs_tol = RANGE_RANK_TOL * (a.norm() + b.norm()).max(f64::MIN_POSITIVE);
    let (k, steps) = staircase(a, b, abs_tol, 0)?;
    let acl = a + b * &k;
    let mut l = vec![DMatrix::<f64>::identity(n, n)];
    let mut m = Vec::with_capacity(steps);
    for j in 0..steps {
        m.push(&k * &l[j]);
        l.push(&acl * &l[j]);
    }
    NilpotentFeedback::new(a, b, l, m).map_err(|e| match e {
        Error::InvalidArgument { reason, .. } => Error::invalid(
            "(A, B)",
            format!("deadbeat design is numerically unreliable for this pair (ill-conditioned controllability): {reason}"),
        ),
        other => other,
    })
}

/// Default facet weights `ω_i = 1 / width_i`, where
/// `width_i = h_i + h_Y(−H_i)` is the width of `Y` across facet `i` (for a
/// pair of opposite facets this is `1/(h_i + h_i')`). When the width is not
/// positive and finite (unbounded or flat `Y`), `ω_i = 1 / max(1, |h_i|)`.
///
/// # Errors
/// Errors of the support-function LPs; [`Error::EmptySet`] if `Y` is empty.
pub fn default_weights(y: &Polytope) -> Result<DVector<f64>> {
    if let Some(cert) = y.emptiness_certificate()? {
        return Err(Error::EmptySet {
            context: "output set Y is empty".into(),
            stage: Some(0),
            facet: None,
            certificate: Some(cert.iter().copied().collect()),
        });
    }
    let neg = -y.normals();
    let opp = y.support(&neg)?;
    Ok(DVector::from_fn(y.n_facets(), |i, _| {
        let w = y.offsets()[i] + opp[i];
        if w.is_finite() && w > 0.0 {
            1.0 / w
        } else {
            1.0 / y.offsets()[i].abs().max(1.0)
        }
    }))
}

/// Validate the output maps `C` (l × n), `D` (l × nu) against `Y` (dimension l) and the
/// disturbance set `W` (dimension n): shapes and finiteness.
pub(crate) fn check_output_maps(
    n: usize,
    nu: usize,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    y: &Polytope,
    w: &SetRef<'_>,
) -> Result<()> {
    let ly = y.dim();
    check::matrix("C", c, ly, n)?;
    check::matrix("D", d, ly, nu)?;
    check::dimension("W", w.dim(), n)
}

fn resolve_weights(y: &Polytope, weights: Option<&DVector<f64>>) -> Result<DVector<f64>> {
    match weights {
        None => default_weights(y),
        Some(wt) => {
            check::vector("weights", wt.as_slice(), y.n_facets())?;
            if let Some(i) = wt.iter().position(|v| *v < 0.0) {
                return Err(Error::invalid(
                    "weights",
                    format!("must be ≥ 0, weights[{i}] = {}", wt[i]),
                ));
            }
            Ok(wt.clone())
        }
    }
}

/// Total weighted tightening `T = Σ_i ω_i Σ_{j<N_np} h_W((C L_j + D M_j)ᵀ H_iᵀ)`
/// of a feedback (the objective [`optimal`] minimises).
///
/// # Errors
/// Shape errors as in [`optimal`]; support-function errors.
pub fn total_tightening(
    feedback: &NilpotentFeedback,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    y: &Polytope,
    w: SetRef<'_>,
    weights: Option<&DVector<f64>>,
) -> Result<f64> {
    check_output_maps(feedback.n_states(), feedback.n_inputs(), c, d, y, &w)?;
    let om = resolve_weights(y, weights)?;
    let mut t = 0.0;
    for j in 0..feedback.steps() {
        let e = c * &feedback.l[j] + d * &feedback.m[j];
        let dirs = y.normals() * e;
        let s = w.support(&dirs)?;
        t += om.dot(&s);
    }
    Ok(t)
}

/// Controllability matrix `[A^{N−1}B, …, AB, B]` (columns for `M_0 … M_{N−1}`).
fn reach_matrix(a: &DMatrix<f64>, b: &DMatrix<f64>, steps: usize) -> DMatrix<f64> {
    let (n, nu) = b.shape();
    let mut out = DMatrix::zeros(n, nu * steps);
    let mut blk = b.clone();
    for j in (0..steps).rev() {
        out.columns_mut(j * nu, nu).copy_from(&blk);
        blk = a * blk;
    }
    out
}

/// The LP-optimal nilpotent feedback for `N_np = n_np` steps (docs/method.md
/// §2): minimise `Σ_i ω_i Σ_{j<N_np} h_W((C L_j + D M_j)ᵀ H_iᵀ)` over
/// `L_0 = I`, `L_{j+1} = A L_j + B M_j`, `L_{N_np} = 0`.
///
/// `h_W` is modelled exactly: for a zonotope `W = {c_W + Gξ}` by slacks
/// `s ≥ ±Gᵀa`, `h_W(a) = c_Wᵀa + Σ s`; for a polytope `W = {H_W x ≤ h_W}` by
/// LP duality `h_W(a) = min{h_Wᵀλ : λ ≥ 0, H_Wᵀλ = a}` (W must be bounded
/// and non-empty). `weights` default to [`default_weights`].
///
/// # Errors
/// [`Error::DimensionMismatch`], [`Error::NonFinite`] for bad input;
/// [`Error::InvalidArgument`] if `n_np = 0`, if `(A, B)` cannot reach zero
/// in `n_np` steps (`A^{N_np} ∉ range[B, AB, …]`), for bad weights or an
/// unbounded `W`; [`Error::EmptySet`] for an empty `Y` or `W`;
/// [`Error::Solver`] if clarabel fails.
// the problem's data in the paper's order; public signature (tests, bindings)
#[allow(clippy::too_many_arguments)]
pub fn optimal(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    y: &Polytope,
    w: SetRef<'_>,
    n_np: usize,
    weights: Option<&DVector<f64>>,
) -> Result<NilpotentFeedback> {
    let (n, nu) = check_pair(a, b)?;
    check_output_maps(n, nu, c, d, y, &w)?;
    if n_np == 0 {
        return Err(Error::invalid("n_np", "must be ≥ 1"));
    }
    let om = resolve_weights(y, weights)?;
    let reach = Reachability::of(a, b, n_np)?;
    let wd = DisturbanceSet::of(w)?;
    let mut lp = FeedbackLp::new(n, nu, n_np, y, c, d, wd);
    lp.recursion_rows(a, b);
    if let DisturbanceSet::Poly(p) = wd {
        lp.polytope_dual_rows(p, &om);
    }
    let n_eq = lp.row;
    match wd {
        DisturbanceSet::Zono(z) => lp.zonotope_rows(z, &om),
        DisturbanceSet::Poly(_) => lp.dual_sign_rows(),
    }
    let x = lp.solve(n_eq)?;
    reach.polish(a, b, &lp, &x)
}

/// Zero is reachable in `N_np` steps: `A^{N_np} ∈ range R`, `R = [A^{N−1}B, …, AB, B]`.
struct Reachability {
    /// `R` and its pseudo-inverse.
    reach: DMatrix<f64>,
    rp: DMatrix<f64>,
    /// `A^{N_np}`.
    an: DMatrix<f64>,
}

impl Reachability {
    /// # Errors
    /// [`Error::InvalidArgument`] (`n_np`) when `A^{N_np}` is not in the range of `R`.
    fn of(a: &DMatrix<f64>, b: &DMatrix<f64>, n_np: usize) -> Result<Self> {
        let n = a.nrows();
        let reach = reach_matrix(a, b, n_np);
        let mut an = DMatrix::<f64>::identity(n, n);
        for _ in 0..n_np {
            an = a * an;
        }
        let rp = pinv(&reach)?;
        let resid = &an - &reach * (&rp * &an);
        let scale = an.norm().max(1e-300) + (a.norm() + b.norm()) * RANGE_RANK_TOL;
        if resid.norm() > REACH_RESIDUAL_TOL * scale {
            return Err(Error::invalid(
                "n_np",
                format!(
                    "(A, B) cannot be steered to zero in {n_np} steps (A^{n_np} is not in the range of [B, AB, …]; residual {:e}); use more steps",
                    resid.norm()
                ),
            ));
        }
        Ok(Self { reach, rp, an })
    }

    /// The LP's `M_j`, corrected by least norm so that `L_N = A^N + R M = 0` exactly, and
    /// the `L_j` recomputed by the recursion.
    fn polish(
        &self,
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        lp: &FeedbackLp,
        x: &[f64],
    ) -> Result<NilpotentFeedback> {
        let (n, nu, n_np) = (lp.n, lp.nu, lp.n_np);
        let mut mstack = DMatrix::zeros(n_np * nu, n);
        for j in 0..n_np {
            for s in 0..nu {
                for k in 0..n {
                    mstack[(j * nu + s, k)] = x[lp.idx_m(j, s, k)];
                }
            }
        }
        let res = &self.an + &self.reach * &mstack;
        mstack -= &self.rp * res;
        let mut l = vec![DMatrix::<f64>::identity(n, n)];
        let mut m = Vec::with_capacity(n_np);
        for j in 0..n_np {
            let mj = mstack.rows(j * nu, nu).into_owned();
            let next = a * &l[j] + b * &mj;
            m.push(mj);
            l.push(next);
        }
        NilpotentFeedback::new(a, b, l, m)
    }
}

/// `W` as the LP models its support function.
#[derive(Clone, Copy)]
enum DisturbanceSet<'a> {
    /// `h_W(a) = c_Wᵀa + Σ s`, slacks `s ≥ ±Gᵀa`.
    Zono(&'a Zonotope),
    /// `h_W(a) = min{h_Wᵀλ : λ ≥ 0, H_Wᵀλ = a}` (bounded, non-empty `W`).
    Poly(&'a Polytope),
}

impl<'a> DisturbanceSet<'a> {
    /// # Errors
    /// [`Error::EmptySet`] for an empty polytope `W`, [`Error::InvalidArgument`] for an
    /// unbounded one.
    fn of(w: SetRef<'a>) -> Result<Self> {
        match w {
            SetRef::Zonotope(z) => Ok(DisturbanceSet::Zono(z)),
            SetRef::Polytope(p) => {
                if p.is_empty()? {
                    return Err(Error::EmptySet {
                        context: "disturbance set W is empty".into(),
                        stage: None,
                        facet: None,
                        certificate: p
                            .emptiness_certificate()?
                            .map(|c| c.iter().copied().collect()),
                    });
                }
                if !p.is_bounded()? {
                    return Err(Error::invalid("W", "the disturbance set must be bounded"));
                }
                Ok(DisturbanceSet::Poly(p))
            }
        }
    }

    /// Auxiliary variables per support function: generators or facets of `W`.
    fn per(&self) -> usize {
        match self {
            DisturbanceSet::Zono(z) => z.generators().ncols(),
            DisturbanceSet::Poly(p) => p.n_facets(),
        }
    }
}

/// The LP of [`optimal`] in triplets. Variables: `M_j` (`j < N`), then `L_j`
/// (`1 ≤ j < N`), both column-major blocks, then the support-function auxiliaries of
/// each facet `i` of `Y` and step `j`.
struct FeedbackLp {
    n: usize,
    nu: usize,
    n_np: usize,
    /// Facets of `Y`.
    mw: usize,
    /// Auxiliaries per `(i, j)`.
    per: usize,
    n_core: usize,
    nv: usize,
    /// `g_i = Cᵀ H_iᵀ` (n × mw) and `f_i = Dᵀ H_iᵀ` (nu × mw).
    g: DMatrix<f64>,
    f: DMatrix<f64>,
    q: Vec<f64>,
    ri: Vec<usize>,
    ci: Vec<usize>,
    vv: Vec<f64>,
    rhs: Vec<f64>,
    /// The next row.
    row: usize,
}

impl FeedbackLp {
    fn new(
        n: usize,
        nu: usize,
        n_np: usize,
        y: &Polytope,
        c: &DMatrix<f64>,
        d: &DMatrix<f64>,
        w: DisturbanceSet<'_>,
    ) -> Self {
        let mw = y.n_facets();
        let hy = y.normals();
        let n_core = n_np * nu * n + (n_np - 1) * n * n;
        let per = w.per();
        let nv = n_core + mw * n_np * per;
        Self {
            n,
            nu,
            n_np,
            mw,
            per,
            n_core,
            nv,
            g: (hy * c).transpose(),
            f: (hy * d).transpose(),
            q: vec![0.0; nv],
            ri: Vec::new(),
            ci: Vec::new(),
            vv: Vec::new(),
            rhs: Vec::new(),
            row: 0,
        }
    }

    fn idx_m(&self, j: usize, s: usize, k: usize) -> usize {
        j * self.nu * self.n + k * self.nu + s
    }

    fn idx_l(&self, j: usize, r: usize, k: usize) -> usize {
        self.n_np * self.nu * self.n + (j - 1) * self.n * self.n + k * self.n + r
    }

    fn aux(&self, i: usize, j: usize, q: usize) -> usize {
        self.n_core + (i * self.n_np + j) * self.per + q
    }

    /// `a_ij = (C L_j + D M_j)ᵀ H_iᵀ`, component `k`, as (terms, constant): `L_0 = I` is
    /// the constant.
    fn a_expr(&self, i: usize, j: usize, k: usize) -> (Vec<(usize, f64)>, f64) {
        let (n, nu) = (self.n, self.nu);
        let mut terms = Vec::with_capacity(n + nu);
        let mut cst = 0.0;
        if j == 0 {
            cst += self.g[(k, i)];
        } else {
            for r in 0..n {
                if self.g[(r, i)] != 0.0 {
                    terms.push((self.idx_l(j, r, k), self.g[(r, i)]));
                }
            }
        }
        for s in 0..nu {
            if self.f[(s, i)] != 0.0 {
                terms.push((self.idx_m(j, s, k), self.f[(s, i)]));
            }
        }
        (terms, cst)
    }

    /// One coefficient of the current row.
    fn push(&mut self, col: usize, val: f64) {
        self.ri.push(self.row);
        self.ci.push(col);
        self.vv.push(val);
    }

    /// Close the current row with right-hand side `rhs`.
    fn end_row(&mut self, rhs: f64) {
        self.rhs.push(rhs);
        self.row += 1;
    }

    /// Equalities `L_{j+1} − A L_j − B M_j = 0` with `L_0 = I`, `L_N = 0`.
    fn recursion_rows(&mut self, a: &DMatrix<f64>, b: &DMatrix<f64>) {
        let (n, nu, n_np) = (self.n, self.nu, self.n_np);
        for j in 0..n_np {
            for k in 0..n {
                for r in 0..n {
                    let mut cst = 0.0; // constant part moved to the right-hand side
                    if j + 1 < n_np {
                        self.push(self.idx_l(j + 1, r, k), 1.0);
                    }
                    if j == 0 {
                        cst -= a[(r, k)];
                    } else {
                        for t in 0..n {
                            if a[(r, t)] != 0.0 {
                                self.push(self.idx_l(j, t, k), -a[(r, t)]);
                            }
                        }
                    }
                    for s in 0..nu {
                        if b[(r, s)] != 0.0 {
                            self.push(self.idx_m(j, s, k), -b[(r, s)]);
                        }
                    }
                    self.end_row(-cst);
                }
            }
        }
    }

    /// Polytope `W`: equalities `H_Wᵀ λ_ij − a_ij = 0`, objective `ω_i h_Wᵀ λ_ij`.
    fn polytope_dual_rows(&mut self, p: &Polytope, om: &DVector<f64>) {
        let hw = p.normals();
        for i in 0..self.mw {
            for j in 0..self.n_np {
                for k in 0..self.n {
                    let (terms, cst) = self.a_expr(i, j, k);
                    for qq in 0..self.per {
                        if hw[(qq, k)] != 0.0 {
                            self.push(self.aux(i, j, qq), hw[(qq, k)]);
                        }
                    }
                    for (v, cf) in terms {
                        self.push(v, -cf);
                    }
                    self.end_row(cst);
                }
                for qq in 0..self.per {
                    let ax = self.aux(i, j, qq);
                    self.q[ax] = om[i] * p.offsets()[qq];
                }
            }
        }
    }

    /// Zonotope `W`: `± G_qᵀ a_ij − s_ijq ≤ ∓ const`, objective `ω_i (c_Wᵀ a_ij + Σ_q s_ijq)`.
    fn zonotope_rows(&mut self, z: &Zonotope, om: &DVector<f64>) {
        let gw = z.generators();
        let cw = z.center();
        for i in 0..self.mw {
            for j in 0..self.n_np {
                for k in 0..self.n {
                    let (terms, _) = self.a_expr(i, j, k);
                    for (v, cf) in terms {
                        self.q[v] += om[i] * cw[k] * cf;
                    }
                }
                for qq in 0..self.per {
                    let ax = self.aux(i, j, qq);
                    self.q[ax] = om[i];
                    for sign in [1.0, -1.0] {
                        let mut cst = 0.0;
                        for k in 0..self.n {
                            let (terms, c0) = self.a_expr(i, j, k);
                            let gk = gw[(k, qq)];
                            if gk == 0.0 {
                                continue;
                            }
                            cst += sign * gk * c0;
                            for (v, cf) in terms {
                                self.push(v, sign * gk * cf);
                            }
                        }
                        self.push(ax, -1.0);
                        self.end_row(-cst);
                    }
                }
            }
        }
    }

    /// Polytope `W`: `λ ≥ 0`.
    fn dual_sign_rows(&mut self) {
        for v in 0..self.nv - self.n_core {
            self.push(self.n_core + v, -1.0);
            self.end_row(0.0);
        }
    }

    /// Solve the LP (rows `0..n_eq` equalities) by clarabel; its primal solution.
    ///
    /// # Errors
    /// [`Error::Solver`] unless clarabel solves it (almost solved included).
    fn solve(&self, n_eq: usize) -> Result<Vec<f64>> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
        };
        let n_in = self.row - n_eq;
        let amat = CscMatrix::new_from_triplets(
            self.row,
            self.nv,
            self.ri.clone(),
            self.ci.clone(),
            self.vv.clone(),
        );
        let pmat = CscMatrix::zeros((self.nv, self.nv));
        let cones = [
            SupportedConeT::ZeroConeT(n_eq),
            SupportedConeT::NonnegativeConeT(n_in),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(500)
            .build()
            .map_err(|e| Error::Solver {
                context: "clarabel settings".into(),
                status: format!("{e:?}"),
            })?;
        let mut solver = DefaultSolver::new(&pmat, &self.q, &amat, &self.rhs, &cones, settings)
            .map_err(|e| Error::Solver {
                context: "optimal nilpotent feedback LP".into(),
                status: format!("{e:?}"),
            })?;
        solver.solve();
        let st = solver.solution.status;
        if !matches!(st, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            return Err(Error::Solver {
                context: "optimal nilpotent feedback LP (clarabel)".into(),
                status: format!("{st:?}"),
            });
        }
        Ok(solver.solution.x.clone())
    }
}
