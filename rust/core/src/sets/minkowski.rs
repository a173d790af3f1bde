//! Minkowski sums `P ⊕ Q = {p + q : p ∈ P, q ∈ Q}` on H-representations, exactly.
//!
//! * **Two H-polytopes**: `P ⊕ Q` is the projection onto `x` of the lifted polytope
//!   `{(x, y) : H_P (x − y) ≤ h_P, H_Q y ≤ h_Q}` (Fourier–Motzkin with the histories of
//!   the rows, `elimination.rs`; whether a row touches is decided by
//!   `h(c_x, c_y) = h_P(c_x) + h_Q(c_x + c_y)`, two LPs in `n` dimensions on the rows of `P`
//!   and `Q`, most of them answered by points found before). In the plane the closed form
//!   is used instead: every edge of `P ⊕ Q` is parallel to an edge of `P` or of `Q`, so
//!   the normals of both with offsets `h_P(a) + h_Q(a)` describe the sum; for bounded
//!   polygons with an interior these are evaluated on their vertices and the result made
//!   irredundant by its edges, without an LP (`planar.rs`), else by LPs. The same holds
//!   for a zonotope operand in the plane, its edges parallel to its generators.
//! * **A zonotope (or box) operand** `Z = c ⊕ [−g₁, g₁] ⊕ … ⊕ [−g_p, g_p]`: `n`
//!   independent generators at a time span a parallelotope, whose rows `±G_B⁻¹` are closed
//!   form, added as a second H-polytope by the lifted sum above (a box is one such step);
//!   the last fewer than `n` generators (or all, if they do not span the space) one segment
//!   at a time: `P ⊕ [−g, g]` is the projection of `{(x, t) : H x − (H g) t ≤ h, |t| ≤ 1}`
//!   along `t`, a single elimination: the rows of `P` shifted by `|H_i g|` and the
//!   combinations of the rows with `H_i g > 0` and `H_j g < 0` (the zone of `g`).
//!
//! The support function of the result is checked in tests against
//! `h_{P⊕Q} = h_P + h_Q`, and any result (of these functions or of another tool) can be
//! certified that way by [`Polytope::certify_minkowski_sum`] (`certificate.rs`).

use super::base_support::BaseSupport;
use super::elimination::fourier_motzkin_with_histories;
use super::planar::Polygon;
use super::projection::eliminate;
use super::{Polytope, SetRef, Zonotope};
use crate::check;
use crate::tolerances::ZERO_GENERATOR_TOL;
use crate::Result;
use nalgebra::{DMatrix, DVector};

impl Polytope {
    /// `P ⊕ Q` for a polytope or zonotope `Q`: [`Polytope::minkowski_sum`] or
    /// [`Polytope::minkowski_sum_zonotope`].
    ///
    /// # Errors
    /// As those.
    pub fn minkowski_sum_set(&self, q: SetRef<'_>) -> Result<Polytope> {
        match q {
            SetRef::Polytope(p) => self.minkowski_sum(p),
            SetRef::Zonotope(z) => self.minkowski_sum_zonotope(z),
        }
    }

    /// `P ⊕ Q` of two H-polytopes, irredundant (module docs). Empty if either is empty.
    ///
    /// # Errors
    /// [`crate::Error::DimensionMismatch`] if the dimensions differ; [`crate::Error::Solver`]
    /// if an LP fails; [`crate::Error::EliminationTooLarge`] if the lifted elimination grows
    /// past its row bound.
    pub fn minkowski_sum(&self, other: &Polytope) -> Result<Polytope> {
        let n = self.dim();
        check::dimension("other", other.dim(), n)?;
        if self.is_empty()? || other.is_empty()? {
            return Ok(Polytope::canonical_empty(n, self.tol));
        }
        if n <= 2 {
            // every edge of the sum is parallel to an edge of P or of Q: their normals with
            // offsets h_P + h_Q, on the vertices where both are polygons (planar.rs), by LPs
            // otherwise
            let polygons = if n == 2 {
                Polygon::of(self).zip(Polygon::of(other))
            } else {
                None
            };
            let (a, b) = match &polygons {
                Some((gp, gq)) => (gp.normals(self), gq.normals(other)),
                None => (self.h_mat.clone(), other.h_mat.clone()),
            };
            let mut hm = DMatrix::zeros(a.nrows() + b.nrows(), n);
            hm.rows_mut(0, a.nrows()).copy_from(&a);
            hm.rows_mut(a.nrows(), b.nrows()).copy_from(&b);
            return match &polygons {
                Some((gp, gq)) => {
                    let hv = gp.support_rows(&hm) + gq.support_rows(&hm);
                    Polytope::from_rows(&hm, &hv, self.tol, "Minkowski sum")?.minimal_planar()
                }
                None => {
                    let hv = self.support(&hm)? + other.support(&hm)?;
                    Polytope::from_rows(&hm, &hv, self.tol, "Minkowski sum")?.minimal()
                }
            };
        }
        // the lifted system is P × Q in the coordinates (x − y, y): irredundant when P and Q
        // are, and their LPs are in n dimensions, not 2n
        let (p, p_lo, p_hi) = self.minimal_and_box()?;
        let (q, q_lo, q_hi) = other.minimal_and_box()?;
        let (hm, hv) = lifted_sum_rows(&p, &q);
        let lifted = Polytope::from_rows(&hm, &hv, self.tol, "Minkowski sum")?;
        let keep: Vec<usize> = (0..n).collect();
        let span = lifted.h_vec.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let support = BaseSupport::minkowski(&p, (p_lo, p_hi), &q, (q_lo, q_hi), span)?;
        fourier_motzkin_with_histories(&lifted, &keep, true, Some(support))
    }

    /// `P ⊕ Z` for a zonotope (a box is one): in the plane in closed form; else `n`
    /// independent generators at a time as a parallelotope by the lifted sum, the rest one
    /// segment at a time (module docs); irredundant.
    ///
    /// # Errors
    /// [`crate::Error::DimensionMismatch`] if the dimensions differ; [`crate::Error::Solver`]
    /// if an LP fails; [`crate::Error::EliminationTooLarge`] if an elimination grows past
    /// its row bound.
    pub fn minkowski_sum_zonotope(&self, z: &Zonotope) -> Result<Polytope> {
        let n = self.dim();
        check::dimension("Z", z.dim(), n)?;
        if self.is_empty()? {
            return Ok(Polytope::canonical_empty(n, self.tol));
        }
        let g = z.generators();
        let gmax = g.column_iter().map(|c| c.norm()).fold(0.0, f64::max);
        let gens: Vec<DVector<f64>> = g
            .column_iter()
            .filter(|c| c.norm() > ZERO_GENERATOR_TOL * gmax && c.norm() > 0.0)
            .map(|c| c.into_owned())
            .collect();
        if n <= 2 {
            // P's facets (its polygon's edges where it is one, planar.rs) and the zonotope's
            // edge normals, with offsets h_P + h_Z (h_P on the polygon's vertices, else by LPs)
            let polygon = if n == 2 { Polygon::of(self) } else { None };
            let mut normals: Vec<DVector<f64>> = match &polygon {
                Some(g) => g.normals(self).row_iter().map(|r| r.transpose()).collect(),
                None => (0..self.n_facets())
                    .map(|r| self.h_mat.row(r).transpose())
                    .collect(),
            };
            if n == 2 {
                for gv in &gens {
                    let nu = DVector::from_vec(vec![gv[1], -gv[0]]) / gv.norm();
                    normals.push(-&nu);
                    normals.push(nu);
                }
            } else {
                normals.push(DVector::from_element(1, 1.0));
                normals.push(DVector::from_element(1, -1.0));
            }
            let hm = DMatrix::from_fn(normals.len(), n, |r, c| normals[r][c]);
            let hz = z.support(&hm)?;
            return match &polygon {
                Some(g) => Polytope::from_rows(
                    &hm,
                    &(g.support_rows(&hm) + hz),
                    self.tol,
                    "Minkowski sum",
                )?
                .minimal_planar(),
                None => {
                    Polytope::from_rows(&hm, &(self.support(&hm)? + hz), self.tol, "Minkowski sum")?
                        .minimal()
                }
            };
        }
        if gens.len() >= n {
            // n independent generators span a parallelotope (a box is one; rows ±G_B⁻¹ in
            // closed form): P ⊕ Z_B as the lifted sum of two H-polytopes is 1.7–3× faster
            // than n segments on boxes and up to 100× on skewed parallelotopes, whose
            // intermediate sums are facet-rich (docs/benchmarks.md); the other generators
            // follow, n at a time the same way, the last fewer than n as segments
            let gm = DMatrix::from_fn(n, gens.len(), |i, j| gens[j][i]);
            if let Some(chosen) = independent_columns(&gm) {
                let pick = |keep: bool| {
                    let cols: Vec<usize> = (0..gens.len())
                        .filter(|c| chosen.contains(c) == keep)
                        .collect();
                    gm.select_columns(&cols)
                };
                if let Some(zb) = parallelotope(z.center(), &pick(true))? {
                    let sum = self.minkowski_sum(&zb)?;
                    let rest = pick(false);
                    if rest.ncols() == 0 {
                        return Ok(sum);
                    }
                    return sum.minkowski_sum_zonotope(&Zonotope::new(DVector::zeros(n), rest)?);
                }
            }
        }
        let mut cur = self.translate(z.center())?.minimal()?;
        for gv in &gens {
            let m = cur.n_facets();
            let mut hm = DMatrix::zeros(m + 2, n + 1);
            let mut hv = DVector::zeros(m + 2);
            for r in 0..m {
                let mut hg = 0.0;
                for j in 0..n {
                    hm[(r, j)] = cur.h_mat[(r, j)];
                    hg += cur.h_mat[(r, j)] * gv[j];
                }
                hm[(r, n)] = -hg;
                hv[r] = cur.h_vec[r];
            }
            hm[(m, n)] = 1.0;
            hm[(m + 1, n)] = -1.0;
            hv[m] = 1.0;
            hv[m + 1] = 1.0;
            let lifted = Polytope::from_rows(&hm, &hv, self.tol, "Minkowski sum")?;
            cur = eliminate(&lifted, n)?.minimal()?;
        }
        Ok(cur)
    }
}

/// The rows of the lifted system of `P ⊕ Q`, `{(x, y) : H_P (x − y) ≤ h_P, H_Q y ≤ h_Q}`
/// (`P`'s rows first).
pub(super) fn lifted_sum_rows(p: &Polytope, q: &Polytope) -> (DMatrix<f64>, DVector<f64>) {
    let (n, m1, m2) = (p.dim(), p.n_facets(), q.n_facets());
    let mut hm = DMatrix::zeros(m1 + m2, 2 * n);
    let mut hv = DVector::zeros(m1 + m2);
    for r in 0..m1 {
        for j in 0..n {
            hm[(r, j)] = p.h_mat[(r, j)];
            hm[(r, n + j)] = -p.h_mat[(r, j)];
        }
        hv[r] = p.h_vec[r];
    }
    for r in 0..m2 {
        for j in 0..n {
            hm[(m1 + r, n + j)] = q.h_mat[(r, j)];
        }
        hv[m1 + r] = q.h_vec[r];
    }
    (hm, hv)
}

impl Polytope {
    /// The H-representation of a full-dimensional zonotope in any dimension: the
    /// parallelotope of `n` independent generators (closed form, rows `±G_B⁻¹`), then
    /// the other generators added one segment at a time; irredundant. Flat zonotopes go
    /// through [`Zonotope::to_polytope`] (dimension ≤ 4), as do zonotopes of dimension ≤ 4
    /// with at most `2·10⁵` candidate normals (closed form, no LP).
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] for a flat zonotope of dimension above 4;
    /// [`crate::Error::Solver`] if an LP fails.
    pub fn from_zonotope(z: &Zonotope) -> Result<Polytope> {
        let n = z.dim();
        let g = z.generators();
        let p = g.ncols();
        // closed-form facet enumeration (no LP) when the C(p, n − 1) normals are few
        let subsets = (0..n.saturating_sub(1)).fold(1.0f64, |acc, i| {
            acc * (p.saturating_sub(i)) as f64 / (i + 1) as f64
        });
        if n <= 4 && subsets <= 2e5 {
            return z.to_polytope();
        }
        let Some(chosen) = independent_columns(g) else {
            return z.to_polytope();
        };
        let gb = g.select_columns(&chosen);
        let Some(base) = parallelotope(z.center(), &gb)? else {
            return z.to_polytope();
        };
        let rest: Vec<usize> = (0..g.ncols()).filter(|c| !chosen.contains(c)).collect();
        if rest.is_empty() {
            return base.minimal();
        }
        base.minkowski_sum_zonotope(&Zonotope::new(DVector::zeros(n), g.select_columns(&rest))?)
    }
}

/// `n` linearly independent columns of the `n × p` matrix `g`, greedily the one farthest from
/// the span of those chosen (Gram–Schmidt, twice); None if `g` has rank below `n`.
fn independent_columns(g: &DMatrix<f64>) -> Option<Vec<usize>> {
    let n = g.nrows();
    let mut chosen: Vec<usize> = Vec::with_capacity(n);
    let mut q: Vec<DVector<f64>> = Vec::with_capacity(n);
    let gmax = g.column_iter().map(|c| c.norm()).fold(0.0, f64::max);
    while chosen.len() < n {
        let mut best: Option<(usize, f64, DVector<f64>)> = None;
        for c in 0..g.ncols() {
            if chosen.contains(&c) {
                continue;
            }
            let mut v = g.column(c).into_owned();
            for _ in 0..2 {
                for b in &q {
                    let s = b.dot(&v);
                    v -= b * s;
                }
            }
            let nv = v.norm();
            if best.as_ref().is_none_or(|b| nv > b.1) {
                best = Some((c, nv, v));
            }
        }
        match best {
            Some((c, nv, v)) if nv > 1e-10 * gmax && nv > 0.0 => {
                chosen.push(c);
                q.push(v / nv);
            }
            _ => return None,
        }
    }
    Some(chosen)
}

/// The parallelotope `c ⊕ G_B [−1, 1]ⁿ` of `n` independent generators (the columns of
/// `g_b`) in closed form, `±G_B⁻¹ x ≤ 1 ± G_B⁻¹ c`; None if `G_B` is singular.
fn parallelotope(center: &DVector<f64>, g_b: &DMatrix<f64>) -> Result<Option<Polytope>> {
    let n = center.len();
    let Some(inv) = g_b.clone().try_inverse() else {
        return Ok(None);
    };
    let ic = &inv * center;
    let mut hm = DMatrix::zeros(2 * n, n);
    let mut hv = DVector::zeros(2 * n);
    for i in 0..n {
        for j in 0..n {
            hm[(i, j)] = inv[(i, j)];
            hm[(n + i, j)] = -inv[(i, j)];
        }
        hv[i] = 1.0 + ic[i];
        hv[n + i] = 1.0 - ic[i];
    }
    Polytope::from_rows(
        &hm,
        &hv,
        crate::tolerances::Tolerances::default(),
        "zonotope H-representation",
    )
    .map(Some)
}
