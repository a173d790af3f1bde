//! Polygons: the closed forms of the plane, where a bounded polytope with an interior is its
//! edges and vertices, found without an LP.
//!
//! Row `i` of `{x ∈ R² : aⱼᵀx ≤ bⱼ}` (unit normals) meets the polygon in the part of its
//! line `x = bᵢaᵢ + t dᵢ` (`dᵢ = (−aᵢ₂, aᵢ₁)`) that satisfies every other row, an interval
//! `[t_lo, t_hi]`: `m` intervals of `m` rows each (the sets here have tens of rows). The
//! rows with an interval of positive length are the edges; in the order of their normals'
//! angles consecutive edges meet at the vertices. Of rows with the same line the first
//! one is kept.
//!
//! Redundancy is then decided as [`Polytope::minimal`] decides it, by how far the set
//! grows without the row: without edge `i` between edges `p` and `q` the polygon gains the
//! triangle up to `w`, where the lines of `p` and `q` meet (the edges left, in angular
//! order with positive lengths, still bound a convex polygon), so it reaches
//! `aᵢᵀw − bᵢ` beyond row `i`, and further without end if `p` and `q` turn by `π` or
//! more. Edges that reach less than the redundancy threshold (the tolerance against
//! `max(|bᵢ'|, ρ)`, offsets from a point inside, `ρ` the inscribed radius there) are
//! dropped, the one that reaches least first, until none is left.
//!
//! A polygon that is unbounded, empty or flat is not handled here (`None`): the caller
//! takes its LP path, which decides those cases with certificates.

use super::Polytope;
use nalgebra::{DMatrix, DVector};

/// The edges of a polygon in counter-clockwise order: for each its row in the source, with
/// the vertex where it meets the next edge.
pub(super) struct Polygon {
    pub(super) edges: Vec<usize>,
    vertices: Vec<[f64; 2]>,
}

impl Polygon {
    /// The polygon of `p` (dimension 2), or `None` if `p` is unbounded, empty or flat.
    pub(super) fn of(p: &Polytope) -> Option<Polygon> {
        if p.dim() != 2 || p.n_facets() < 3 {
            return None;
        }
        let a = &p.rows;
        let b = p.h_vec.as_slice();
        let span = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        // first pass about the origin, then again about the mean of the edges' ends, so
        // that the thresholds are measured on the polygon's own scale
        let first = edges_about(a, b, [0.0, 0.0], 1e-12 * span)?;
        let k = 2.0 * first.len() as f64;
        let c = first.iter().fold([0.0, 0.0], |s, (_, u, v)| {
            [s[0] + (u[0] + v[0]) / k, s[1] + (u[1] + v[1]) / k]
        });
        let rel: Vec<f64> = (0..b.len())
            .map(|i| b[i] - a[2 * i] * c[0] - a[2 * i + 1] * c[1])
            .collect();
        let scale = rel.iter().fold(0.0f64, |s, v| s.max(*v));
        let found = edges_about(a, &rel, c, 1e-12 * scale)?;
        let rho = found.iter().map(|e| rel[e.0]).fold(f64::INFINITY, f64::min);
        if rho.is_nan() || rho <= 0.0 {
            return None; // the point is not inside (a sliver): the LP path decides
        }
        let mut edges: Vec<usize> = found.iter().map(|e| e.0).collect();
        let angle = |i: usize| a[2 * i + 1].atan2(a[2 * i]);
        edges.sort_by(|&i, &j| angle(i).total_cmp(&angle(j)));
        let tol = p.tol.redundancy;
        let reach = |edges: &[usize], k: usize| -> f64 {
            let len = edges.len();
            let (pv, i, q) = (edges[(k + len - 1) % len], edges[k], edges[(k + 1) % len]);
            match meet(a, &rel, pv, q) {
                Some(w) => a[2 * i] * w[0] + a[2 * i + 1] * w[1] - rel[i],
                None => f64::INFINITY,
            }
        };
        while edges.len() > 3 {
            let mut least: Option<(usize, f64)> = None;
            for k in 0..edges.len() {
                let i = edges[k];
                let r = reach(&edges, k);
                if r <= tol * rel[i].abs().max(rho) && least.is_none_or(|(_, v)| r < v) {
                    least = Some((k, r));
                }
            }
            match least {
                Some((k, _)) => {
                    edges.remove(k);
                }
                None => break,
            }
        }
        let len = edges.len();
        let mut vertices = Vec::with_capacity(len);
        for k in 0..len {
            let w = meet(a, &rel, edges[k], edges[(k + 1) % len])?;
            vertices.push([w[0] + c[0], w[1] + c[1]]);
        }
        Some(Polygon { edges, vertices })
    }

    /// The rows of the source that are edges, in the source's order.
    pub(super) fn rows(&self) -> Vec<usize> {
        let mut r = self.edges.clone();
        r.sort_unstable();
        r
    }

    /// The unit normals of the edges of `p`'s polygon (`self`), one row each.
    pub(super) fn normals(&self, p: &Polytope) -> DMatrix<f64> {
        DMatrix::from_fn(self.edges.len(), 2, |r, c| p.rows[2 * self.edges[r] + c])
    }

    /// `h(c) = max cᵀv` over the vertices.
    pub(super) fn support(&self, c: [f64; 2]) -> f64 {
        self.vertices
            .iter()
            .map(|v| c[0] * v[0] + c[1] * v[1])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// [`Self::support`] along each row of `directions` (`k × 2`).
    pub(super) fn support_rows(&self, directions: &DMatrix<f64>) -> DVector<f64> {
        DVector::from_fn(directions.nrows(), |r, _| {
            self.support([directions[(r, 0)], directions[(r, 1)]])
        })
    }
}

/// Where the lines of rows `p` and `q` meet, if `q` follows `p` counter-clockwise by a turn
/// of less than `π` (else `None`: they do not close the polygon between them).
fn meet(a: &[f64], b: &[f64], p: usize, q: usize) -> Option<[f64; 2]> {
    let (ap, aq) = ([a[2 * p], a[2 * p + 1]], [a[2 * q], a[2 * q + 1]]);
    let det = ap[0] * aq[1] - ap[1] * aq[0];
    if det <= 1e-14 {
        return None;
    }
    Some([
        (b[p] * aq[1] - ap[1] * b[q]) / det,
        (ap[0] * b[q] - b[p] * aq[0]) / det,
    ])
}

/// One row's piece of the boundary: its row and the two ends (absolute coordinates).
type Piece = (usize, [f64; 2], [f64; 2]);

/// The rows of `{x : aᵢᵀ(x − c) ≤ bᵢ}` (offsets `b` relative to `c`) whose line meets the
/// set in a piece longer than `thr`, with the piece's ends; a row counts as on the line of
/// another within `thr`. `None` for an unbounded piece or fewer than three pieces.
fn edges_about(a: &[f64], b: &[f64], c: [f64; 2], thr: f64) -> Option<Vec<Piece>> {
    let m = b.len();
    let mut out = Vec::with_capacity(m);
    'rows: for i in 0..m {
        let (ai, bi) = ([a[2 * i], a[2 * i + 1]], b[i]);
        let x0 = [bi * ai[0], bi * ai[1]];
        let d = [-ai[1], ai[0]];
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for j in 0..m {
            if j == i {
                continue;
            }
            let aj = [a[2 * j], a[2 * j + 1]];
            let ad = aj[0] * d[0] + aj[1] * d[1];
            let slack = b[j] - (aj[0] * x0[0] + aj[1] * x0[1]);
            // parallel within rounding: the row either keeps the whole line or none of it
            if ad.abs() <= 1e-14 {
                let same = aj[0] * ai[0] + aj[1] * ai[1] > 0.0;
                if slack < -thr || (same && slack <= thr && j < i) {
                    continue 'rows; // cut away, or the line of an earlier row
                }
                continue;
            }
            let t = slack / ad;
            if ad > 0.0 {
                hi = hi.min(t);
            } else {
                lo = lo.max(t);
            }
        }
        if !lo.is_finite() || !hi.is_finite() {
            if hi > lo + thr {
                return None; // an unbounded edge
            }
            continue;
        }
        if hi - lo > thr {
            let at = |t: f64| [c[0] + x0[0] + t * d[0], c[1] + x0[1] + t * d[1]];
            out.push((i, at(lo), at(hi)));
        }
    }
    if out.len() < 3 {
        return None;
    }
    Some(out)
}

impl Polytope {
    /// [`Polytope::minimal`] in the plane: by the polygon's edges, without an LP, where `P`
    /// is a bounded polygon with an interior, else by LPs.
    ///
    /// # Errors
    /// As [`Polytope::minimal`].
    pub(super) fn minimal_planar(&self) -> crate::Result<Polytope> {
        match Polygon::of(self) {
            Some(g) => Ok(self.select_rows(&g.rows())),
            None => self.minimal(),
        }
    }
}

#[cfg(test)]
mod tests {
    //! The polygon against the LP path: its edges are `minimal()`'s rows, its support the
    //! LP's, and the planar sums the LP-path sums, over random polygons at scales
    //! `1e-6 … 1e6` and far from the origin.
    use super::*;
    use crate::rng::SplitMix64;
    use crate::sets::Zonotope;
    use nalgebra::{DMatrix, DVector};

    /// A random polygon: `m` random unit normals with offsets in `[0.5, 1.5]`, some rows
    /// repeated or pushed out (redundant), scaled by `s` and moved to `shift`.
    fn random_polygon(rng: &mut SplitMix64, m: usize, s: f64, shift: [f64; 2]) -> Polytope {
        let mut rows = Vec::new();
        let mut b = Vec::new();
        for k in 0..m {
            let t = 2.0 * std::f64::consts::PI * rng.uniform();
            let a = [t.cos(), t.sin()];
            let mut off = s * (0.5 + rng.uniform());
            if k % 5 == 4 {
                off *= 3.0; // misses the polygon
            }
            rows.push(a);
            b.push(off + a[0] * shift[0] + a[1] * shift[1]);
            if k % 7 == 6 {
                rows.push(a); // the same row twice
                b.push(*b.last().unwrap());
            }
        }
        // a bounding triangle keeps it bounded
        for t in [0.0, 2.1, 4.2] {
            let a = [f64::cos(t), f64::sin(t)];
            rows.push(a);
            b.push(2.0 * s + a[0] * shift[0] + a[1] * shift[1]);
        }
        let hm = DMatrix::from_fn(rows.len(), 2, |r, c| rows[r][c]);
        Polytope::new(hm, DVector::from_column_slice(&b)).unwrap()
    }

    fn cases() -> Vec<Polytope> {
        let mut rng = SplitMix64(4242);
        let mut out = Vec::new();
        for &s in &[1e-6, 1e-3, 1.0, 1e3, 1e6] {
            for &shift in &[[0.0, 0.0], [3.0 * s, -2.0 * s], [1e3 * s, 1e3 * s]] {
                for m in [3, 6, 12, 25] {
                    out.push(random_polygon(&mut rng, m, s, shift));
                }
            }
        }
        out
    }

    fn directions(rng: &mut SplitMix64, k: usize) -> DMatrix<f64> {
        DMatrix::from_fn(k, 2, |_, _| rng.normal())
    }

    #[test]
    fn the_polygon_has_the_rows_and_support_of_the_lp_path() {
        let mut rng = SplitMix64(7);
        for p in cases() {
            let g = Polygon::of(&p).expect("a bounded polygon with an interior");
            assert_eq!(g.rows(), p.minimal_indices().unwrap());
            let d = directions(&mut rng, 20);
            let want = p.support(&d).unwrap();
            let scale = want.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            for r in 0..20 {
                let got = g.support([d[(r, 0)], d[(r, 1)]]);
                assert!(
                    (got - want[r]).abs() <= 1e-12 * scale,
                    "{got} against {}",
                    want[r]
                );
            }
        }
    }

    /// The LP path of a planar sum: the candidate normals with LP supports, made minimal
    /// with the redundancy tolerance scaled by `f`; its number of facets.
    fn lp_facets(normals: &DMatrix<f64>, support: &DVector<f64>, f: f64) -> usize {
        let mut t = crate::tolerances::Tolerances::default();
        t.redundancy *= f;
        Polytope::from_rows(normals, support, t, "t")
            .unwrap()
            .minimal()
            .unwrap()
            .n_facets()
    }

    /// `got` has the LP path's facets but for rows within a factor 10 of the redundancy
    /// threshold (the two paths measure it from different interior points), and so its
    /// support up to that threshold.
    fn check(got: &Polytope, normals: &DMatrix<f64>, support: DVector<f64>, what: &str) {
        let k = got.n_facets();
        let (lo, hi) = (
            lp_facets(normals, &support, 10.0),
            lp_facets(normals, &support, 0.1),
        );
        assert!(
            lo <= k && k <= hi,
            "{what}: {k} facets, the LP path {lo} … {hi}"
        );
        let want = Polytope::from_rows(normals, &support, got.tol, "t").unwrap();
        let mut rng = SplitMix64(k as u64);
        let d = directions(&mut rng, 40);
        let (g, w) = (got.support(&d).unwrap(), want.support(&d).unwrap());
        let scale = w.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for r in 0..d.nrows() {
            assert!(
                (g[r] - w[r]).abs() <= 1e-8 * scale,
                "{what}: {} against {}",
                g[r],
                w[r]
            );
        }
    }

    #[test]
    fn planar_sums_are_the_lp_path_sums() {
        let all = cases();
        let mut rng = SplitMix64(11);
        for (k, p) in all.iter().enumerate() {
            let q = &all[(k * 7 + 3) % all.len()];
            let (pm, qm) = (p.minimal().unwrap(), q.minimal().unwrap());
            let mut normals = DMatrix::zeros(pm.n_facets() + qm.n_facets(), 2);
            normals.rows_mut(0, pm.n_facets()).copy_from(&pm.h_mat);
            normals
                .rows_mut(pm.n_facets(), qm.n_facets())
                .copy_from(&qm.h_mat);
            let lp = pm.support(&normals).unwrap() + qm.support(&normals).unwrap();
            check(&p.minkowski_sum(q).unwrap(), &normals, lp, "P ⊕ Q");

            let scale = p.h_vec.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let z = Zonotope::new(
                DVector::from_fn(2, |_, _| scale * rng.normal()),
                DMatrix::from_fn(2, 3, |_, _| 0.1 * scale * rng.normal()),
            )
            .unwrap();
            let g = z.generators();
            let mut normals = DMatrix::zeros(pm.n_facets() + 6, 2);
            normals.rows_mut(0, pm.n_facets()).copy_from(&pm.h_mat);
            for j in 0..3 {
                let nu = nalgebra::Vector2::new(g[(1, j)], -g[(0, j)]).normalize();
                normals.set_row(pm.n_facets() + 2 * j, &nu.transpose());
                normals.set_row(pm.n_facets() + 2 * j + 1, &(-nu).transpose());
            }
            let lp = pm.support(&normals).unwrap() + z.support(&normals).unwrap();
            check(
                &p.minkowski_sum_zonotope(&z).unwrap(),
                &normals,
                lp,
                "P ⊕ Z",
            );
        }
    }

    #[test]
    fn unbounded_empty_and_flat_sets_are_left_to_the_lp_path() {
        let poly = |rows: &[[f64; 2]], b: &[f64]| {
            let hm = DMatrix::from_fn(rows.len(), 2, |r, c| rows[r][c]);
            Polytope::new(hm, DVector::from_column_slice(b)).unwrap()
        };
        // a wedge, an empty triangle, a segment (x = 0, |y| ≤ 1)
        let wedge = poly(&[[-1.0, 0.0], [0.0, -1.0], [1.0, -1.0]], &[0.0, 0.0, 1.0]);
        let empty = poly(&[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]], &[-1.0, -1.0, 1.0]);
        let flat = poly(
            &[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]],
            &[0.0, 0.0, 1.0, 1.0],
        );
        for p in [&wedge, &empty, &flat] {
            assert!(Polygon::of(p).is_none());
        }
        // and the sums still answer, by the LP path
        let unit = poly(
            &[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]],
            &[1.0, 1.0, 1.0, 1.0],
        );
        assert!(flat.minkowski_sum(&unit).unwrap().n_facets() == 4);
        assert!(empty.minkowski_sum(&unit).unwrap().is_empty().unwrap());
    }
}
