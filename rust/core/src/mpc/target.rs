//! [`SteadyTargetSolver`]: the economic steady-state target, by the same Gauss–Newton SQP,
//! with a tie-break on the flat set of minimisers.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::assembly::{facet_scales, StageMap, Triplets};
use super::settings::SqpSettings;
use super::solution::{SolveStatus, TargetSolution};
use super::spec::{check_economic, check_system, Dims};
use super::sqp::{SqpProblem, SqpWorkspace};
use crate::check;
use crate::cost::ResidualCost;
use crate::error::Result;
use crate::tolerances::{FEATURE_RANK_TOL, STEADY_RANK_TOL};

/// The economic steady-state target (docs/method.md §3):
/// `min l(x, u, p)` s.t. `x = Ax + Bu + c`, `H(Cx + Du) ≤ h_s`. Same Gauss–Newton SQP; the
/// known affine term `c` is zero unless set ([`SteadyTargetSolver::set_affine`]).
///
/// # On the steady states
///
/// The SQP runs in orthonormal coordinates `θ` of the steady states, `z = Mθ + z_p(c)`
/// (see `SteadyManifold` below), with the cost composed onto `θ` and only the rows
/// `H(Cx + Du) ≤ h_s` left. The SQP's Hessian of a product residual is made positive
/// semidefinite where it is formed, in the cost's own coordinates: on `(x, u)` that clipped
/// the negative curvature of `ω_e τ_eng` in directions the steady states do not have, and
/// the SQP then crept back along the curved level sets of the product (21 iterations per
/// target on the benchmark's reference, 11 on `θ`, to the same optimum).
///
/// # Tie-break (on by default, [`SteadyTargetSolver::set_tie_break`])
///
/// `l` depends on `z = (x, u)` only through the features `L z` (`L` an orthonormal basis of
/// the span of every residual's `q` and the rows of its `Q`), so the minimisers form a flat
/// set wherever the constraints leave directions of `ker L` free (the genset cost ignores
/// `ω_t`, `x_vgt`, …): the SQP's answer on it depends on numerics and history. A second,
/// strictly convex QP picks the point of that set nearest the operating point (`z = 0` in
/// model coordinates) in the variable scaling `S` (the typical magnitudes the one-variable
/// facets of `H` put on each variable):
///
/// ```text
///   min ‖S⁻¹ z‖²  s.t.  x = Ax + Bu,  H(Cx + Du) ≤ h_s,  L z = L z*
/// ```
///
/// `z*` is feasible for it and `l` is constant on `L z = L z*`, so the economic cost is the
/// untied optimum's to the QP's equality tolerance, and the target is unique (and the same
/// whatever `z_init`, up to the tolerance).
pub struct SteadyTargetSolver {
    n: usize,
    m: usize,
    nf: usize,
    settings: SqpSettings,
    /// The SQP on the steady-state coordinates `θ`.
    ws: SqpWorkspace,
    n_params: usize,
    /// The steady states as `z = Mθ + z_p`, the cost on `z`, and `H [C D]` (nf × (n+m)).
    manifold: SteadyManifold,
    cost: ResidualCost,
    hcd: DMatrix<f64>,
    /// `z_p` for the current affine term, and whether it solves `(A − I)x + Bu + c = 0`
    /// (false: no steady state exists for this `c`).
    z_p: DVector<f64>,
    steady_exists: bool,
    /// The offsets of the last solve (for [`SteadyTargetSolver::violation`]).
    offsets: DVector<f64>,
    /// The tie-break QP (None when `L` has full rank: the optimum is then isolated).
    tie: Option<TieBreak>,
    tie_on: bool,
    /// The known affine term `c` of `x = A x + B u + c` (zero unless set).
    affine: DVector<f64>,
}

/// The tie-break QP of [`SteadyTargetSolver`] and what it needs per solve.
struct TieBreak {
    ws: SqpWorkspace,
    /// Orthonormal feature rows `L` (r × (n+m)).
    l: DMatrix<f64>,
    /// `H C` and `H D` (variable scales from the one-variable facets).
    hc: DMatrix<f64>,
    hd: DMatrix<f64>,
}

impl SteadyTargetSolver {
    /// Build the target problem once.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`](crate::Error::DimensionMismatch) /
    /// [`Error::NonFinite`](crate::Error::NonFinite) for malformed matrices or a cost of
    /// dimension ≠ n + m; [`Error::InvalidArgument`](crate::Error::InvalidArgument) for bad
    /// settings.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
        normals: DMatrix<f64>,
        cost: ResidualCost,
        settings: SqpSettings,
    ) -> Result<Self> {
        settings.validate()?;
        let dims = check_system(&a, &b, &c, &d, &normals)?;
        check_economic(&cost, dims)?;
        let Dims { n, m, nf, .. } = dims;
        let nz = n + m;
        let n_params = cost.n_params();
        let tie = match feature_basis(&cost, nz) {
            Some(l) => Some(TieBreak::new(l, [&a, &b, &c, &d, &normals], &settings)?),
            None => None,
        };
        let manifold = SteadyManifold::new(&a, &b);
        let mut hcd = DMatrix::zeros(nf, nz);
        hcd.columns_mut(0, n).copy_from(&(&normals * &c));
        hcd.columns_mut(n, m).copy_from(&(&normals * &d));
        let z_p = DVector::zeros(nz);
        let on_theta = cost.compose_affine(&manifold.basis, &z_p)?;
        let ws = theta_workspace(&manifold, on_theta, &hcd, &settings)?;
        Ok(Self {
            n,
            m,
            nf,
            settings,
            ws,
            n_params,
            manifold,
            cost,
            hcd,
            z_p,
            steady_exists: true,
            offsets: DVector::zeros(nf),
            tie,
            tie_on: true,
            affine: DVector::zeros(n),
        })
    }

    /// Set the known affine term `c` of the steady-state condition `x = A x + B u + c`
    /// (zero until set; docs/method.md §9: `c = B_d d̂` for an offset-free controller).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`](crate::Error::DimensionMismatch) for a wrong length,
    /// [`Error::NonFinite`](crate::Error::NonFinite) for NaN/∞.
    pub fn set_affine(&mut self, c: &DVector<f64>) -> Result<()> {
        check::vector("affine", c.as_slice(), self.n)?;
        if &self.affine == c {
            return Ok(());
        }
        self.affine.copy_from(c);
        self.z_p = &self.manifold.part * c;
        self.steady_exists = self.manifold.is_steady(&self.z_p, c);
        let on_theta = self.cost.compose_affine(&self.manifold.basis, &self.z_p)?;
        if let Err(on_theta) = self.ws.replace_cost(on_theta) {
            // the composed cost reaches other coordinates than before: a new pattern
            self.ws = theta_workspace(&self.manifold, on_theta, &self.hcd, &self.settings)?;
        }
        Ok(())
    }

    /// The affine term `c` last set.
    pub fn affine(&self) -> &DVector<f64> {
        &self.affine
    }

    /// Turn the tie-break on the flat set of minimisers on or off (default on; see the type's
    /// docs). Off, the target is the SQP's point on that set.
    pub fn set_tie_break(&mut self, on: bool) {
        self.tie_on = on;
    }

    /// The nearest point to the operating point on `{L z = L z*}` ∩ `Z_s` (see the type's
    /// docs); `None` when the QP does not solve (the caller keeps `z*`).
    fn tie_break(&mut self, steady_offsets: &DVector<f64>, z_star: &[f64]) -> Option<Vec<f64>> {
        let (n, m) = (self.n, self.m);
        let settings = self.settings;
        let tb = self.tie.as_mut()?;
        let r = tb.l.nrows();
        // scales: the largest bound a one-variable facet puts on each variable, else 1
        let (xs, us) = facet_scales(&tb.hc, &tb.hd, |f| std::iter::once(steady_offsets[f]));
        let sc: Vec<f64> = xs.into_iter().chain(us).collect();
        tb.ws.set_scaling(&sc, &settings).ok()?;
        tb.ws.set_qp_tol(&settings, settings.qp_tol);
        tb.ws.b.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..n {
            tb.ws.b[i] = -self.affine[i];
        }
        for i in 0..r {
            tb.ws.b[n + i] = (0..n + m).map(|j| tb.l[(i, j)] * z_star[j]).sum();
        }
        tb.ws.b[n + r..].copy_from_slice(steady_offsets.as_slice());
        tb.ws.set_diagonal_qp(|k| 2.0 / (sc[k] * sc[k]));
        let (st, _) = tb.ws.solve_qp(true);
        (st == SolveStatus::Solved).then(|| tb.ws.w.clone())
    }

    /// Solve for `(x*_s, u*_s)`. Without `z_init` the SQP starts from the steady state
    /// nearest `z_p` that meets the rows (a QP, `min ‖θ‖²`), so the result is deterministic.
    /// `z_init` is taken to its nearest steady state (orthogonal projection).
    ///
    /// # Errors
    /// Only for bad dimensions or non-finite input; an empty `Z_s` is status `Infeasible`.
    pub fn solve(
        &mut self,
        steady_offsets: &DVector<f64>,
        p: &DVector<f64>,
        z_init: Option<&DVector<f64>>,
    ) -> Result<TargetSolution> {
        let clock = Instant::now();
        let (n, m) = (self.n, self.m);
        check::vector("steady_offsets", steady_offsets.as_slice(), self.nf)?;
        check::vector("p", p.as_slice(), self.n_params)?;
        if let Some(z) = z_init {
            check::vector("z_init", z.as_slice(), n + m)?;
        }
        self.offsets.copy_from(steady_offsets);
        // the rows on θ: H[C D] M θ ≤ h_s − H[C D] z_p
        let shift = &self.hcd * &self.z_p;
        for (bi, (h, sh)) in self.ws.b.iter_mut().zip(steady_offsets.iter().zip(&shift)) {
            *bi = h - sh;
        }
        let (status, iterations) = if !self.steady_exists {
            (SolveStatus::Infeasible, 0)
        } else {
            match self.start(z_init) {
                (SolveStatus::Solved, start_feasible) => {
                    let out = self
                        .ws
                        .sqp(p.as_slice(), &self.settings, start_feasible, &clock);
                    (out.status, out.iterations)
                }
                (failed, _) => (failed, 0),
            }
        };
        let theta = DVector::from_column_slice(&self.ws.v);
        let mut z = &self.manifold.basis * theta + &self.z_p;
        if self.tie_on && status == SolveStatus::Solved {
            if let Some(t) = self.tie_break(steady_offsets, z.as_slice()) {
                z.copy_from_slice(&t);
            }
        }
        let cost = self.cost.value_slice(z.as_slice(), p.as_slice());
        Ok(TargetSolution {
            status,
            x: z.rows(0, n).into_owned(),
            u: z.rows(n, m).into_owned(),
            cost,
            iterations,
        })
    }

    /// The SQP's start: the coordinates of `z_init`, or (deterministic) the minimum-norm
    /// `θ` from the QP `min ‖θ‖²` on the rows; its status (not solved: `Z_s` is empty or
    /// the QP failed) and whether the start is feasible.
    fn start(&mut self, z_init: Option<&DVector<f64>>) -> (SolveStatus, bool) {
        let Some(z) = z_init else {
            let settings = self.settings;
            self.ws.set_qp_tol(&settings, settings.qp_tol);
            self.ws.set_diagonal_qp(|_| 2.0);
            let (st, _) = self.ws.solve_qp(true);
            if st == SolveStatus::Solved {
                let w = self.ws.w.clone();
                self.ws.v.copy_from_slice(&w);
                return (st, true);
            }
            return (st, false);
        };
        let theta = self.manifold.basis.tr_mul(&(z - &self.z_p));
        self.ws.v.copy_from_slice(theta.as_slice());
        (SolveStatus::Solved, false)
    }

    /// Replace the tolerances and limits.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`](crate::Error::InvalidArgument) for non-positive tolerances
    /// or limits.
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<()> {
        settings.validate()?;
        self.settings = settings;
        self.ws.update_settings(&settings);
        Ok(())
    }

    /// Worst violation of the target constraints at `(x, u)` for the last offsets: of
    /// `(A − I)x + Bu + c = 0` in absolute value and of `H(Cx + Du) ≤ h_s`.
    pub fn violation(&self, x: &DVector<f64>, u: &DVector<f64>) -> f64 {
        if x.len() != self.n || u.len() != self.m {
            return f64::NAN;
        }
        let mut z = x.clone();
        z.extend(u.iter().copied());
        let steady = &self.manifold.e * &z + &self.affine;
        let rows = &self.hcd * &z - &self.offsets;
        let eq = steady.iter().fold(0.0_f64, |w, r| w.max(r.abs()));
        rows.iter().fold(eq, |w, r| w.max(r.max(0.0)))
    }
}

/// The SQP of the target on the coordinates `θ` of the steady states: the cost composed onto
/// `θ` (`on_theta`: `l(Mθ + z_p)`) and the rows `H[C D] M θ ≤ ·` (their right-hand side is
/// set per solve).
fn theta_workspace(
    manifold: &SteadyManifold,
    on_theta: ResidualCost,
    hcd: &DMatrix<f64>,
    settings: &SqpSettings,
) -> Result<SqpWorkspace> {
    let k = manifold.basis.ncols();
    let mut t = Triplets::default();
    t.block(0, 0, &(hcd * &manifold.basis), 1.0);
    let problem = SqpProblem {
        nv: k,
        stages: vec![identity_stage(k)],
        econ: Some(on_theta),
        track_w: None,
        lin: vec![0.0; k],
        constraints: t,
        n_eq: 0,
        n_ineq: hcd.nrows(),
        shape: None,
        soft: None,
    };
    SqpWorkspace::new(problem, settings)
}

/// The steady states `{z = (x, u) : (A − I)x + Bu + c = 0}` as `z = Mθ + z_p`, `z_p = P c`:
/// `M` an orthonormal basis of the null space of `E = [A − I, B]` and `P = −E⁺` (from one
/// SVD), so a steady state exists only for `c` in the range of `E`.
///
/// Not `θ = u` (`M = [(I − A)⁻¹B; I]`), although that took 6.4 iterations per genset target
/// against 11.0 here: its `M` grows with `(I − A)⁻¹`, and with an eigenvalue of `A` at
/// `1 − 10⁻⁴ … 10⁻⁷` (random product-cost systems) its SQP stopped up to 10⁻⁴ above the
/// optimum or failed outright, where this basis matched or beat the `(x, u)` formulation
/// on every one.
struct SteadyManifold {
    /// `M` ((n+m) × k).
    basis: DMatrix<f64>,
    /// `P` ((n+m) × n).
    part: DMatrix<f64>,
    /// `E = [A − I, B]`.
    e: DMatrix<f64>,
}

impl SteadyManifold {
    fn new(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Self {
        let (n, m) = (a.nrows(), b.ncols());
        let nz = n + m;
        let mut e = DMatrix::zeros(n, nz);
        e.columns_mut(0, n)
            .copy_from(&(a - DMatrix::<f64>::identity(n, n)));
        e.columns_mut(n, m).copy_from(b);
        // E padded with zero rows to a square matrix, so that the SVD's V is complete
        let mut padded = DMatrix::zeros(nz, nz);
        padded.rows_mut(0, n).copy_from(&e);
        let svd = padded.svd(true, true);
        let eps = STEADY_RANK_TOL * svd.singular_values.max();
        let null: Vec<usize> = (0..nz).filter(|&i| svd.singular_values[i] <= eps).collect();
        let basis = match svd.v_t.as_ref() {
            Some(v_t) => DMatrix::from_fn(nz, null.len(), |r, c| v_t[(null[c], r)]),
            None => DMatrix::zeros(nz, 0),
        };
        // the padded rows are zero, so the padded matrix's pseudo-inverse is [E⁺, 0]
        let pinv = svd
            .pseudo_inverse(eps)
            .unwrap_or_else(|_| DMatrix::zeros(nz, nz));
        let part = -pinv.columns(0, n);
        Self { basis, part, e }
    }

    /// Whether `z_p` solves `E z_p + c = 0` (to rounding; false: `c` is outside the range of
    /// `E`, and no steady state exists).
    fn is_steady(&self, z_p: &DVector<f64>, c: &DVector<f64>) -> bool {
        let r = &self.e * z_p + c;
        let scale = 1.0 + c.amax() + self.e.amax() * z_p.amax();
        r.amax() <= STEADY_RANK_TOL.sqrt() * scale
    }
}

/// The one stage of the target problem: `ζ = z = (x, u)`.
fn identity_stage(nz: usize) -> StageMap {
    let raw: Vec<_> = (0..nz).map(|k| (k, k, 1.0)).collect();
    StageMap::new(nz, &raw)
}

/// An orthonormal basis `L` (rows) of the features the cost sees — the span of every
/// weighted residual's `q_i` and of the rows of its `Q_i` — or `None` when it spans all of
/// `R^{nz}` (the optimum is isolated: no tie to break) or the cost sees nothing.
fn feature_basis(cost: &ResidualCost, nz: usize) -> Option<DMatrix<f64>> {
    let mut rows: Vec<DVector<f64>> = Vec::new();
    for r in cost.residual_terms().iter().filter(|r| r.weight() != 0.0) {
        rows.push(r.q_vec().clone());
        for k in 0..nz {
            rows.push(r.q_mat().row(k).transpose());
        }
    }
    let feat = DMatrix::from_fn(rows.len(), nz, |i, j| rows[i][j]);
    if feat.nrows() == 0 {
        return None;
    }
    let svd = feat.svd(false, true);
    let smax = svd.singular_values.max();
    let vt = svd.v_t.unwrap_or_else(|| DMatrix::zeros(0, nz));
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| smax > 0.0 && svd.singular_values[i] > FEATURE_RANK_TOL * smax)
        .collect();
    let l = DMatrix::from_fn(keep.len(), nz, |i, j| vt[(keep[i], j)]);
    (l.nrows() < nz).then_some(l)
}

impl TieBreak {
    /// The QP `min ‖S⁻¹z‖²` s.t. `x = Ax + Bu`, `L z = L z*`, `H(Cx + Du) ≤ h_s` for the
    /// model `[A, B, C, D, H]`.
    fn new(l: DMatrix<f64>, model: [&DMatrix<f64>; 5], settings: &SqpSettings) -> Result<Self> {
        let [a, b, c, d, normals] = model;
        let (n, m, nf) = (a.nrows(), b.ncols(), normals.nrows());
        let nz = n + m;
        let r = l.nrows();
        let mut tt = Triplets::default();
        tt.block(0, 0, &(a - DMatrix::<f64>::identity(n, n)), 1.0);
        tt.block(0, n, b, 1.0);
        tt.block(n, 0, &l, 1.0);
        let hc = normals * c;
        let hd = normals * d;
        tt.block(n + r, 0, &hc, 1.0);
        tt.block(n + r, n, &hd, 1.0);
        let problem = SqpProblem {
            nv: nz,
            stages: vec![identity_stage(nz)],
            econ: None,
            track_w: None,
            lin: vec![0.0; nz],
            constraints: tt,
            n_eq: n + r,
            n_ineq: nf,
            shape: None,
            soft: None,
        };
        let ws = SqpWorkspace::new(problem, settings)?;
        Ok(TieBreak { ws, l, hc, hd })
    }
}

#[cfg(test)]
mod tests {
    use super::SteadyManifold;
    use nalgebra::{DMatrix, DVector};

    /// `E M = 0`, `MᵀM = I`, `E z_p + c = 0` for `c` in the range of `E`, and
    /// `is_steady` false for a `c` outside it.
    fn check(a: &DMatrix<f64>, b: &DMatrix<f64>, k: usize, c: &DVector<f64>, reach: bool) {
        let s = SteadyManifold::new(a, b);
        assert_eq!(s.basis.ncols(), k);
        assert!((&s.e * &s.basis).amax() <= 1e-12);
        let eye = s.basis.tr_mul(&s.basis) - DMatrix::<f64>::identity(k, k);
        assert!(eye.amax() <= 1e-12, "{eye}");
        let z_p = &s.part * c;
        assert_eq!(s.is_steady(&z_p, c), reach);
        if reach {
            assert!((&s.e * &z_p + c).amax() <= 1e-12);
            // the minimum-norm steady state: orthogonal to the basis
            assert!(s.basis.tr_mul(&z_p).amax() <= 1e-12 * (1.0 + z_p.amax()));
        }
    }

    #[test]
    fn steady_states_with_and_without_an_eigenvalue_at_one() {
        // no eigenvalue at 1: one steady state per u, z_p = ((I − A)⁻¹ c, 0) up to the
        // basis direction
        let a = DMatrix::from_row_slice(2, 2, &[0.9, 0.2, -0.1, 0.8]);
        let b = DMatrix::from_row_slice(2, 1, &[0.5, 1.0]);
        check(&a, &b, 1, &DVector::from_vec(vec![0.3, -2.0]), true);
        // a double integrator: E = [A − I, B] has full row rank, so every c has steady
        // states (u = −c₂, x₂ = −c₁ − u/2, x₁ free: k = 1)
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.5, 1.0]);
        check(&a, &b, 1, &DVector::from_vec(vec![0.3, -2.0]), true);
        check(&a, &b, 1, &DVector::from_vec(vec![0.0, 0.0]), true);
        // an integrator the input cannot reach: x₂⁺ = x₂ + c₂ needs c₂ = 0
        let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.0, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        check(&a, &b, 2, &DVector::from_vec(vec![0.3, 0.0]), true);
        check(&a, &b, 2, &DVector::from_vec(vec![0.3, 0.1]), false);
        // an eigenvalue near 1: I − A is invertible but ill conditioned; the basis stays
        // orthonormal
        let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.0, 0.0, 1.0 - 1e-9]);
        check(&a, &b, 1, &DVector::from_vec(vec![0.3, 1e-10]), true);
    }
}
