//! Projection of H-polytopes onto coordinate subsets, and images under any linear map.
//!
//! Two exact methods:
//!
//! * **Fourier–Motzkin** elimination, one variable at a time (the variable whose elimination
//!   creates the fewest rows first). Eliminating `x_j` from `{x : a_i x ≤ b_i}` keeps the
//!   rows with `a_ij = 0` and adds, for every pair `p` with `a_pj > 0` and `q` with
//!   `a_qj < 0`, the row `a_p / a_pj + a_q / |a_qj|` with offset `b_p / a_pj + b_q / |a_qj|`.
//!   Each row carries its history (the rows of the source it combines), and Chernikov's and
//!   Kohler's rules drop the combinations that history proves redundant, most before they
//!   are formed; the rows formed that do not touch the projection (support function of the
//!   source below the offset) are dropped too, and LP redundancy removal
//!   ([`Polytope::minimal`]) runs once, at the end (`elimination.rs`, which proves the
//!   rules sound together). Works in any dimension and for unbounded polytopes.
//! * a **support-function walk** for two-dimensional results of bounded sets: the
//!   support function of the projection is that of `P` along the lifted direction, so the
//!   polygon is found edge by edge. Between two known vertices `v₁`, `v₂` (maximisers of
//!   directions `a₁`, `a₂`) the candidate edge normal `ν ⊥ v₂ − v₁` is queried; if
//!   `h(ν) = νᵀv₁` the edge is a facet, otherwise the maximiser is a new vertex between
//!   them. Each facet and each vertex costs one LP on `P`, and no lifted system is formed.
//!   [`ProjectionMethod::Auto`] uses it for 2-D projections (it is faster there, see
//!   docs/benchmarks.md): it answers whenever the projection is bounded, even if `P` is not,
//!   and otherwise meets an unbounded direction among its first four (the axes, which span
//!   the plane positively), where `Auto` turns to Fourier–Motzkin, as everywhere else. The
//!   polygon is made irredundant by its edges, without an LP (`planar.rs`).
//!
//! Which method where (measured on seeded random polytopes by `scripts/projection_methods.py`,
//! docs/benchmarks.md, "Which projection method where"): onto **two** coordinates the walk
//! is never slower and is faster the larger `P` is — 26–30 µs either way from 4-D with 12
//! rows, 64 µs against 318 µs for Fourier–Motzkin from 6-D with 40 rows, 145 µs against
//! 747 µs from 10-D — and its cost follows the facets of the *result*, so it also handles
//! facet-rich sources cheaply (6-D, 60 or 120 facets: the walk in 1.4–2.7 ms, the elimination
//! in 14–97 ms). Onto **three or more** coordinates Fourier–Motzkin is the method on the
//! benchmark families (8–140× faster than the vertex route: vertices by qhull, projected,
//! hulled), on the lifted systems of Minkowski sums (10–1,000×) and on the 4-D facet-rich
//! source (0.74 against 1.6 ms); on the 6-D facet-rich sources onto 3-D, whose projections
//! have 257 and 499 facets, the vertex route is 1.4× and 2.6× faster (12.6 and 43 ms against
//! 17.9 and 113 ms). It is exponential in the worst
//! case, though, and refuses early: before forming the rows of a step it counts them, the
//! rows free of the variable plus the combinations the histories admit (a bitset union
//! per pair, at most [`crate::tolerances::FM_MAX_PAIRS`] pairs), and if that exceeds
//! [`FM_MAX_ROWS`] it makes the system irredundant and counts again from there; only then
//! does it return [`Error::EliminationTooLarge`] (naming the dimension and the counts).
//! The test is time-independent; a source of 200 facets in 4-D is refused at its first
//! step, in milliseconds, one of 60 facets in 8-D onto 3-D after about 1.5 s. Those sources
//! are the vertex route's; the core has no vertex enumeration, so the Python layer
//! (python/rempc/sets.py) takes that route, certified, on this refusal: in
//! `Polytope.project(method="auto")` and in `Polytope.image`. Minkowski sums and hulls do
//! not fall back (the pairwise vertex sums of such sources are too many for qhull): they
//! return the error.
//! No equality-set projection (ESP) is implemented; that regime (many facets, three or
//! more kept coordinates) is where it would be the method.
//!
//! Every projection (and image) can be certified against `h_P` in the lifted directions by
//! [`Polytope::certify_projection`] ([`Polytope::certify_image`]), `certificate.rs`.
//!
//! The image `M P` of any `k × n` matrix is computed from the singular value decomposition
//! `M = U Σ Vᵀ` of rank `r`: `M P = U_r Σ_r Q` with `Q` the projection of `Vᵀ P` onto its
//! first `r` coordinates; a rank-deficient image is flat and carries the equality pairs
//! `±U_⊥ᵀ y ≤ 0`.

use super::elimination::fourier_motzkin_with_histories;
use super::Polytope;
use crate::lp::{ActiveSet, Phase1};
use crate::tolerances::{
    Tolerances, COMPLEMENT_TOL, FM_MAX_ROWS, FM_ZERO_TOL, SINGULAR_MAP_TOL,
    SUPPORT_WALK_MAX_QUERIES,
};
use crate::{check, Error, Result};
use nalgebra::{DMatrix, DVector};

/// The algorithm of [`Polytope::project_with`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProjectionMethod {
    /// The support-function walk for bounded 2-D projections, Fourier–Motzkin otherwise.
    Auto,
    /// Fourier–Motzkin elimination with redundancy removal after each step.
    FourierMotzkin,
    /// The support-function walk (bounded polytopes, two coordinates only; `Auto` also
    /// walks an unbounded `P` whose projection is bounded).
    SupportWalk,
}

/// The oracle of the support-function walk: `h(a)` and a maximiser for a direction of `R²`.
pub(crate) type Oracle2<'a> = dyn FnMut([f64; 2]) -> Result<(f64, [f64; 2])> + 'a;

impl Polytope {
    /// The projection `{x_dims : x ∈ P}` onto the coordinates `dims` (in that order), with
    /// [`ProjectionMethod::Auto`].
    ///
    /// # Errors
    /// As [`Polytope::project_with`].
    pub fn project(&self, dims: &[usize]) -> Result<Polytope> {
        self.project_with(dims, ProjectionMethod::Auto)
    }

    /// The projection onto `dims` by the chosen method; irredundant. An empty `P` gives the
    /// (canonical) empty set of dimension `dims.len()`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `dims` is empty, repeats an index or names one
    /// `≥ n`, or if [`ProjectionMethod::SupportWalk`] is asked for other than two
    /// coordinates; [`Error::Unbounded`] for the walk on an unbounded `P`;
    /// [`Error::Solver`] if an LP fails; [`Error::EliminationTooLarge`] if an elimination
    /// step would form more than [`FM_MAX_ROWS`] rows (refused before forming them).
    pub fn project_with(&self, dims: &[usize], method: ProjectionMethod) -> Result<Polytope> {
        let n = self.dim();
        check_dims(dims, n)?;
        if method == ProjectionMethod::SupportWalk && dims.len() != 2 {
            return Err(Error::invalid(
                "method",
                format!(
                    "the support-function walk projects onto two coordinates, got {}",
                    dims.len()
                ),
            ));
        }
        if self.is_empty()? {
            return Ok(Polytope::canonical_empty(dims.len(), self.tol));
        }
        if dims.len() == n {
            return self.permuted(dims).minimal();
        }
        match method {
            ProjectionMethod::SupportWalk => {
                if !self.is_bounded()? {
                    return Err(Error::Unbounded {
                        context: "support-function walk of an unbounded polytope".into(),
                    });
                }
                return self.walk(dims);
            }
            // the walk answers wherever the projection is bounded (an unbounded direction
            // stops it at once): Fourier–Motzkin otherwise
            ProjectionMethod::Auto if dims.len() == 2 => match self.walk(dims) {
                Err(Error::Unbounded { .. }) => {}
                other => return other,
            },
            _ => {}
        }
        fourier_motzkin(self, dims)
    }

    /// The support-function walk onto the two coordinates `dims` (`P` non-empty), one LP
    /// state for the whole walk; [`Error::Unbounded`] at the first unbounded direction.
    fn walk(&self, dims: &[usize]) -> Result<Polytope> {
        let (n, i, j) = (self.dim(), dims[0], dims[1]);
        let mut c = vec![0.0; n];
        // consecutive directions have nearby maximisers, so each LP starts at the last one
        // (a warm start changes no answer: the LP is polished onto its optimal face)
        let mut st = match self.phase1()? {
            Phase1::Feasible { center, .. } => ActiveSet::new(center.clone()),
            Phase1::Infeasible { .. } => return Ok(Polytope::canonical_empty(2, self.tol)),
        };
        let mut oracle = |a: [f64; 2]| -> Result<(f64, [f64; 2])> {
            c.fill(0.0);
            c[i] = a[0];
            c[j] = a[1];
            match self.maximize_from(&mut st, &c)? {
                None => Err(Error::Unbounded {
                    context: "support-function walk: unbounded direction".into(),
                }),
                Some(v) => Ok((v, [st.x[i], st.x[j]])),
            }
        };
        support_walk(&mut oracle, self.tol)
    }

    /// The columns of `P` in the order `dims` (a permutation of `0..n`).
    pub(super) fn permuted(&self, dims: &[usize]) -> Polytope {
        let hm = DMatrix::from_fn(self.n_facets(), dims.len(), |r, c| self.h_mat[(r, dims[c])]);
        Polytope::from_normalised(hm, self.h_vec.clone(), self.tol)
    }

    /// The image `{M x : x ∈ P}` of `M` (`k × n`, any rank) by projection (module docs); the
    /// square invertible case is [`Polytope::image`]'s closed form.
    ///
    /// # Errors
    /// [`Error::Overflow`] if an offset of the image is not representable,
    /// [`Error::Solver`] if an LP or the SVD fails.
    pub(super) fn image_by_projection(&self, m: &DMatrix<f64>) -> Result<Polytope> {
        let k = m.nrows();
        if self.is_empty()? {
            return Ok(Polytope::canonical_empty(k, self.tol));
        }
        // M P = s (M̃ P) with M̃ = M / s, s = max |M_ij|: the SVD and the support walk
        // see entries of magnitude at most 1 whatever the scale of M
        let s = m.amax();
        if s == 0.0 || s == 1.0 {
            return self.image_of_unit_map(m);
        }
        let q = self.image_of_unit_map(&(m / s))?;
        if q.is_empty()? {
            return Ok(q);
        }
        Polytope::computed(q.h_mat.clone(), &q.h_vec * s, self.tol, "image")
    }

    /// [`Polytope::image_by_projection`] for a map with entries of magnitude at most 1.
    fn image_of_unit_map(&self, m: &DMatrix<f64>) -> Result<Polytope> {
        let (k, n) = m.shape();
        if k == 2 && self.is_bounded()? {
            let mut c = DVector::zeros(n);
            let mut oracle = |a: [f64; 2]| -> Result<(f64, [f64; 2])> {
                for j in 0..n {
                    c[j] = a[0] * m[(0, j)] + a[1] * m[(1, j)];
                }
                let (v, x) = self.support_with_maximizer(&c)?;
                let x = x.ok_or_else(|| Error::Unbounded {
                    context: "image: unbounded direction".into(),
                })?;
                let y = m * x;
                Ok((v, [y[0], y[1]]))
            };
            return support_walk(&mut oracle, self.tol);
        }
        let svd = m.clone().svd(true, true);
        let (u, vt) = match (svd.u, svd.v_t) {
            (Some(u), Some(vt)) => (u, vt),
            _ => {
                return Err(Error::Solver {
                    context: "image: SVD of M".into(),
                    status: "no singular vectors".into(),
                })
            }
        };
        let sv = &svd.singular_values;
        let smax = sv.max();
        let idx: Vec<usize> = (0..sv.len())
            .filter(|&i| smax > 0.0 && sv[i] > SINGULAR_MAP_TOL * smax)
            .collect();
        let r = idx.len();
        // rows of Vᵀ for the range first, then a basis of the rest of Rⁿ
        let mut basis: Vec<DVector<f64>> = idx.iter().map(|&i| vt.row(i).transpose()).collect();
        complete_basis(&mut basis, n);
        let v_full = DMatrix::from_columns(&basis); // n × n orthogonal, x = V z
        let ur: Vec<DVector<f64>> = idx.iter().map(|&i| u.column(i).into_owned()).collect();
        let mut uperp = ur.clone();
        complete_basis(&mut uperp, k);
        let uperp: Vec<DVector<f64>> = uperp.split_off(r);
        let (hq, bq) = if r == 0 {
            (DMatrix::zeros(0, 0), DVector::zeros(0))
        } else {
            let rotated = self.preimage(&v_full, &DVector::zeros(n))?;
            let dims: Vec<usize> = (0..r).collect();
            let q = rotated.project(&dims)?;
            if q.is_empty()? {
                return Ok(Polytope::canonical_empty(k, self.tol));
            }
            (q.h_mat.clone(), q.h_vec.clone())
        };
        // y = U_r Σ_r z:  z = Σ_r⁻¹ U_rᵀ y
        let mq = hq.nrows();
        let rows = mq + 2 * uperp.len();
        let mut hm = DMatrix::zeros(rows, k);
        let mut hv = DVector::zeros(rows);
        for row in 0..mq {
            for (c, &i) in idx.iter().enumerate() {
                let coef = hq[(row, c)] / sv[i];
                for y in 0..k {
                    hm[(row, y)] += coef * ur[c][y];
                }
            }
            hv[row] = bq[row];
        }
        for (e, w) in uperp.iter().enumerate() {
            for y in 0..k {
                hm[(mq + 2 * e, y)] = w[y];
                hm[(mq + 2 * e + 1, y)] = -w[y];
            }
        }
        Polytope::from_rows(&hm, &hv, self.tol, "image")?.minimal()
    }
}

/// `dims` is a non-empty list of distinct indices below `n`.
pub(super) fn check_dims(dims: &[usize], n: usize) -> Result<()> {
    if dims.is_empty() {
        return Err(Error::invalid("dims", "expected at least one coordinate"));
    }
    for (k, &d) in dims.iter().enumerate() {
        if d >= n {
            return Err(Error::invalid(
                "dims",
                format!("index {d} is out of range for dimension {n}"),
            ));
        }
        if dims[..k].contains(&d) {
            return Err(Error::invalid("dims", format!("index {d} is repeated")));
        }
    }
    Ok(())
}

/// Extends orthonormal `basis` (vectors of `Rⁿ`) to an orthonormal basis of `Rⁿ` by
/// Gram–Schmidt on the unit vectors.
pub(super) fn complete_basis(basis: &mut Vec<DVector<f64>>, n: usize) {
    for j in 0..n {
        if basis.len() == n {
            break;
        }
        let mut e = DVector::zeros(n);
        e[j] = 1.0;
        for _ in 0..2 {
            for b in basis.iter() {
                let s = b.dot(&e);
                e -= b * s;
            }
        }
        let nrm = e.norm();
        if nrm > COMPLEMENT_TOL {
            basis.push(e / nrm);
        }
    }
}

/// Projects `p` onto `keep` by Fourier–Motzkin elimination of every other coordinate, with
/// Chernikov's rules between steps and redundancy removal at the end (`elimination.rs`).
///
/// # Errors
/// [`Error::Solver`] if an LP fails; [`Error::EliminationTooLarge`] if a step would form
/// more than [`FM_MAX_ROWS`] rows.
pub(super) fn fourier_motzkin(p: &Polytope, keep: &[usize]) -> Result<Polytope> {
    fourier_motzkin_with_histories(p, keep, false, None)
}

/// The refusal of an elimination step that would form more than [`FM_MAX_ROWS`] rows.
fn fm_too_large(d: usize, m: usize, np: usize, nn: usize, nz: usize) -> Error {
    Error::EliminationTooLarge {
        dim: d,
        rows: m,
        positive: np,
        negative: nn,
        zero: nz,
        combined: np.saturating_mul(nn),
        limit: FM_MAX_ROWS,
    }
}

/// The rows of the row-major `m × d` matrix `rows` whose entry in column `c` is positive,
/// negative and zero (within [`FM_ZERO_TOL`]): the partners of one elimination step.
pub(super) fn sign_partition(
    rows: &[f64],
    m: usize,
    d: usize,
    c: usize,
) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let (mut pos, mut neg, mut zero) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..m {
        let v = rows[r * d + c];
        if v > FM_ZERO_TOL {
            pos.push(r);
        } else if v < -FM_ZERO_TOL {
            neg.push(r);
        } else {
            zero.push(r);
        }
    }
    (pos, neg, zero)
}

/// One Fourier–Motzkin step: column `c` eliminated from `p` (`d ≥ 2` columns).
///
/// # Errors
/// [`Error::Solver`] if the new system would exceed [`FM_MAX_ROWS`] rows (counted from the
/// signs of column `c` before any row is formed).
pub(super) fn eliminate(p: &Polytope, c: usize) -> Result<Polytope> {
    let (m, d) = (p.n_facets(), p.dim());
    let (pos, neg, zero) = sign_partition(&p.rows, m, d, c);
    let rows = pos
        .len()
        .checked_mul(neg.len())
        .and_then(|r| r.checked_add(zero.len()))
        .unwrap_or(usize::MAX);
    if rows > FM_MAX_ROWS {
        return Err(fm_too_large(d, m, pos.len(), neg.len(), zero.len()));
    }
    let mut hm = DMatrix::zeros(rows, d - 1);
    let mut hv = DVector::zeros(rows);
    // the magnitude of the terms of each new row and offset: a combination that cancels
    // to (almost) nothing is a zero row, judged against these (Polytope::build)
    let mut terms = DMatrix::zeros(rows, d - 1);
    let mut off_scale = vec![0.0; rows];
    let put = |hm: &mut DMatrix<f64>, terms: &mut DMatrix<f64>, out: usize, r: usize, s: f64| {
        let mut k = 0;
        for j in 0..d {
            if j != c {
                let v = s * p.rows[r * d + j];
                hm[(out, k)] += v;
                terms[(out, k)] += v.abs();
                k += 1;
            }
        }
    };
    let mut out = 0;
    for &r in &zero {
        put(&mut hm, &mut terms, out, r, 1.0);
        hv[out] = p.h_vec[r];
        out += 1;
    }
    for &a in &pos {
        let sa = 1.0 / p.rows[a * d + c];
        for &b in &neg {
            let sb = -1.0 / p.rows[b * d + c];
            put(&mut hm, &mut terms, out, a, sa);
            put(&mut hm, &mut terms, out, b, sb);
            hv[out] = sa * p.h_vec[a] + sb * p.h_vec[b];
            off_scale[out] = (sa * p.h_vec[a]).abs() + (sb * p.h_vec[b]).abs();
            out += 1;
        }
    }
    let row_scale: Vec<f64> = (0..rows)
        .map(|i| check::row_norm(terms.row(i).iter()))
        .collect();
    Polytope::build(
        &hm,
        &hv,
        &row_scale,
        &off_scale,
        p.tol,
        "Fourier–Motzkin elimination",
    )
}

/// The bounded polygon whose support function `oracle` evaluates (module docs), irredundant.
///
/// # Errors
/// [`Error::Unbounded`] from the oracle, [`Error::Solver`] after
/// [`SUPPORT_WALK_MAX_QUERIES`] queries.
pub(crate) fn support_walk(oracle: &mut Oracle2<'_>, tol: Tolerances) -> Result<Polytope> {
    let axes = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
    let mut start = Vec::with_capacity(4);
    for a in axes {
        let (h, v) = oracle(a)?;
        if !h.is_finite() {
            return Err(Error::Unbounded {
                context: "support-function walk: unbounded direction".into(),
            });
        }
        start.push((a, h, v));
    }
    let span = (start[0].1 + start[2].1)
        .max(start[1].1 + start[3].1)
        .max(0.0);
    let mut rows: Vec<([f64; 2], f64)> = start.iter().map(|(a, h, _)| (*a, *h)).collect();
    let mut queries = 4usize;
    // arcs between consecutive known maximisers, counter-clockwise
    let mut stack: Vec<([f64; 2], [f64; 2])> = (0..4)
        .rev()
        .map(|k| (start[k].2, start[(k + 1) % 4].2))
        .collect();
    let eps = tol.redundancy;
    while let Some((v1, v2)) = stack.pop() {
        let d = [v2[0] - v1[0], v2[1] - v1[1]];
        let len = d[0].hypot(d[1]);
        if len <= eps * span || len == 0.0 {
            continue;
        }
        let nu = [d[1] / len, -d[0] / len];
        let off = (nu[0] * v1[0] + nu[1] * v1[1]).max(nu[0] * v2[0] + nu[1] * v2[1]);
        if queries >= SUPPORT_WALK_MAX_QUERIES {
            return Err(Error::Solver {
                context: "support-function walk".into(),
                status: format!(
                    "{SUPPORT_WALK_MAX_QUERIES} support queries without closing the polygon"
                ),
            });
        }
        queries += 1;
        let (h, v) = oracle(nu)?;
        if h <= off + eps * off.abs().max(span) {
            rows.push((nu, off.max(h)));
        } else {
            stack.push((v, v2));
            stack.push((v1, v));
        }
    }
    let hm = DMatrix::from_fn(rows.len(), 2, |r, c| rows[r].0[c]);
    let hv = DVector::from_fn(rows.len(), |r, _| rows[r].1);
    Polytope::from_rows(&hm, &hv, tol, "support-function walk")?.minimal_planar()
}

/// `m` is a finite `k × n` matrix with `k ≥ 1` (the maps of [`Polytope::image`]).
pub(super) fn check_map(m: &DMatrix<f64>, n: usize) -> Result<()> {
    if m.ncols() != n || m.nrows() == 0 {
        return Err(Error::dim(
            "M",
            format!("(k, {n}) with k ≥ 1"),
            format!("{:?}", m.shape()),
        ));
    }
    check::finite_matrix("M", m)
}
