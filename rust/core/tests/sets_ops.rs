//! Projection, images of any matrix, Minkowski sums and convex hulls: exact against closed
//! forms and against support-function identities, at scales 1e-6 … 1e6.

mod sets_util;

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rempc_core::sets::{Polytope, ProjectionMethod, SetRef, Zonotope};
use rempc_core::Error;
use sets_util::*;

fn max_rel_gap(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    let scale = a.amax().max(b.amax()).max(1e-300);
    (a - b).amax() / scale
}

fn random_dirs(rng: &mut Rng, k: usize, n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(k, n, |_, _| rng.normal())
}

fn scaled(p: &Polytope, s: f64) -> Polytope {
    Polytope::new(p.normals().clone(), p.offsets() * s).unwrap()
}

#[test]
fn projection_of_a_box_is_the_box_of_the_kept_coordinates() {
    let p = Polytope::from_box(&dvector![-1.0, 0.0, -5.0], &dvector![2.0, 3.0, 5.0]).unwrap();
    for method in [
        ProjectionMethod::Auto,
        ProjectionMethod::FourierMotzkin,
        ProjectionMethod::SupportWalk,
    ] {
        let q = p.project_with(&[2, 0], method).unwrap();
        assert_eq!(q.n_facets(), 4, "{method:?}");
        let (lo, hi) = q.bounding_box().unwrap();
        assert_eq!(lo, dvector![-5.0, -1.0]);
        assert_eq!(hi, dvector![5.0, 2.0]);
    }
    let q = p.project(&[1]).unwrap();
    assert_eq!(q.bounding_box().unwrap(), (dvector![0.0], dvector![3.0]));
}

#[test]
fn projections_agree_with_the_lifted_support_function_at_every_scale() {
    let mut rng = Rng(11);
    for &(n, m) in &[(3usize, 14usize), (4, 20), (5, 24)] {
        let base = random_polytope(n, m, 100 + n as u64);
        for &s in &[1e-6, 1.0, 1e6] {
            let p = scaled(&base, s);
            for dims in [vec![0, 2], vec![1, 0, n - 1]] {
                let q = p
                    .project_with(&dims, ProjectionMethod::FourierMotzkin)
                    .unwrap();
                let d = random_dirs(&mut rng, 40, dims.len());
                let lifted = DMatrix::from_fn(40, n, |r, c| {
                    dims.iter().position(|&k| k == c).map_or(0.0, |j| d[(r, j)])
                });
                let gap = max_rel_gap(&q.support(&d).unwrap(), &p.support(&lifted).unwrap());
                assert!(gap < 1e-9, "n={n} scale={s} dims={dims:?}: {gap:e}");
                if dims.len() == 2 {
                    let w = p
                        .project_with(&dims, ProjectionMethod::SupportWalk)
                        .unwrap();
                    assert_eq!(w.n_facets(), q.n_facets(), "walk vs FM facets");
                    let gap = max_rel_gap(&w.support(&d).unwrap(), &q.support(&d).unwrap());
                    assert!(gap < 1e-9, "walk vs FM: {gap:e}");
                }
            }
        }
    }
}

#[test]
fn projection_of_an_unbounded_polytope_and_of_an_empty_one() {
    // {x : x0 + x1 ≤ 1, -x1 ≤ 0} projected on x0: x0 ≤ 1 + ... unbounded below, x0 free above? no:
    // x0 ≤ 1 - x1 ≤ 1 for x1 ≥ 0: {x0 ≤ 1}
    let p = Polytope::new(dmatrix![1.0, 1.0; 0.0, -1.0], dvector![1.0, 0.0]).unwrap();
    let q = p.project(&[0]).unwrap();
    assert_eq!(q.n_facets(), 1);
    assert!((q.support(&dmatrix![1.0]).unwrap()[0] - 1.0).abs() < 1e-15);
    assert!(!q.is_bounded().unwrap());
    let e = Polytope::new(dmatrix![1.0, 0.0; -1.0, 0.0], dvector![-1.0, 0.0]).unwrap();
    assert!(e.project(&[1]).unwrap().is_empty().unwrap());
}

#[test]
fn bad_projection_arguments_are_errors() {
    let p = random_polytope(3, 10, 1);
    for dims in [vec![], vec![0, 0], vec![3]] {
        assert!(matches!(
            p.project(&dims),
            Err(Error::InvalidArgument { .. })
        ));
    }
    assert!(p.project_with(&[0], ProjectionMethod::SupportWalk).is_err());
}

#[test]
fn image_of_any_matrix_has_the_support_function_of_the_map() {
    let mut rng = Rng(5);
    let p = random_polytope(3, 16, 9);
    let maps = [
        dmatrix![1.0, 2.0, -1.0],
        dmatrix![1.0, 0.5, 0.0; 2.0, 1.0, 0.0],
        dmatrix![1.0, 0.0, 1.0; 0.0, 1.0, 1.0; 1.0, 1.0, 2.0],
        dmatrix![1.0, 0.0, 0.3; 0.0, 1.0, 0.0; 0.0, 0.0, 1.0; 1.0, 1.0, 1.0],
        dmatrix![0.5, -0.2, 0.1; 0.3, 0.9, -0.4],
    ];
    for m in &maps {
        for &s in &[1e-6, 1.0, 1e6] {
            let ps = scaled(&p, s);
            let img = ps.image(m).unwrap();
            assert_eq!(img.dim(), m.nrows());
            let d = random_dirs(&mut rng, 30, m.nrows());
            let want = ps.support(&(&d * m)).unwrap();
            let gap = max_rel_gap(&img.support(&d).unwrap(), &want);
            assert!(gap < 1e-8, "M = {m}, scale {s}: {gap:e}");
        }
    }
}

#[test]
fn minkowski_sums_have_the_sum_of_support_functions() {
    let mut rng = Rng(21);
    for &n in &[2usize, 3] {
        let p = random_polytope(n, 2 * n + 4, 30 + n as u64);
        let q = random_polytope(n, 2 * n + 2, 40 + n as u64);
        let z = Zonotope::new(
            DVector::from_fn(n, |_, _| rng.normal()),
            DMatrix::from_fn(n, n + 2, |_, _| 0.3 * rng.normal()),
        )
        .unwrap();
        for &s in &[1e-6, 1.0, 1e6] {
            let (ps, qs) = (scaled(&p, s), scaled(&q, s));
            let zs = Zonotope::new(z.center() * s, z.generators() * s).unwrap();
            let d = random_dirs(&mut rng, 40, n);
            let sum = ps.minkowski_sum(&qs).unwrap();
            let want = ps.support(&d).unwrap() + qs.support(&d).unwrap();
            let gap = max_rel_gap(&sum.support(&d).unwrap(), &want);
            assert!(gap < 1e-8, "P ⊕ Q, n={n}, scale {s}: {gap:e}");
            let sz = ps.minkowski_sum_set(SetRef::Zonotope(&zs)).unwrap();
            let want = ps.support(&d).unwrap() + zs.support(&d).unwrap();
            let gap = max_rel_gap(&sz.support(&d).unwrap(), &want);
            assert!(gap < 1e-8, "P ⊕ Z, n={n}, scale {s}: {gap:e}");
        }
    }
}

/// Zonotopes of fewer, exactly and more generators than the dimension (segments only, one
/// parallelotope by the lifted sum, a parallelotope and then segments) and a flat one of `n`
/// dependent generators (segments): the sum's support is `h_P + h_Z`, and it is irredundant.
/// (In 4-D a fifth generator, a segment after the parallelotope, exceeds the elimination's
/// row bound on this P: 162 facets by then; the segment-by-segment path before refused too.)
#[test]
fn zonotope_sums_by_parallelotopes_and_segments_agree_with_the_support() {
    let mut rng = Rng(23);
    for &n in &[3usize, 4] {
        let p = random_polytope(n, 2 * n + 4, 50 + n as u64);
        let counts: &[usize] = if n == 3 { &[2, 3, 4, 5, 0] } else { &[3, 4, 0] };
        for &gens in counts {
            let g = if gens == 0 {
                // n generators in a plane: rank 2
                let b = DMatrix::from_fn(n, 2, |_, _| 0.3 * rng.normal());
                &b * DMatrix::from_fn(2, n, |_, _| rng.normal())
            } else {
                DMatrix::from_fn(n, gens, |_, _| 0.3 * rng.normal())
            };
            let z = Zonotope::new(DVector::from_fn(n, |_, _| 0.1 * rng.normal()), g).unwrap();
            for &s in &[1e-6, 1.0, 1e6] {
                let ps = scaled(&p, s);
                let zs = Zonotope::new(z.center() * s, z.generators() * s).unwrap();
                let sum = ps
                    .minkowski_sum_zonotope(&zs)
                    .unwrap_or_else(|e| panic!("n={n}, {gens} generators, scale {s}: {e}"));
                let d = random_dirs(&mut rng, 40, n);
                let want = ps.support(&d).unwrap() + zs.support(&d).unwrap();
                let gap = max_rel_gap(&sum.support(&d).unwrap(), &want);
                assert!(gap < 1e-8, "n={n}, {gens} generators, scale {s}: {gap:e}");
                assert_eq!(sum.minimal().unwrap().n_facets(), sum.n_facets());
            }
        }
    }
}

#[test]
fn sum_of_boxes_is_the_box_of_the_sums() {
    let a = Polytope::from_box(&dvector![-1.0, 0.0, 2.0], &dvector![1.0, 1.0, 3.0]).unwrap();
    let b = Zonotope::from_box(&dvector![0.0, -2.0, -1.0], &dvector![0.5, 2.0, 1.0]).unwrap();
    let s = a.minkowski_sum_zonotope(&b).unwrap();
    assert_eq!(s.n_facets(), 6);
    let (lo, hi) = s.bounding_box().unwrap();
    assert!((lo - dvector![-1.0, -2.0, 1.0]).amax() < 1e-14);
    assert!((hi - dvector![1.5, 3.0, 4.0]).amax() < 1e-14);
}

#[test]
fn hull_of_cube_corners_and_inner_points_is_the_cube() {
    let mut pts = Vec::new();
    for i in 0..8 {
        pts.push([
            (i & 1) as f64 * 2.0 - 1.0,
            ((i >> 1) & 1) as f64 * 2.0 - 1.0,
            ((i >> 2) & 1) as f64 * 2.0 - 1.0,
        ]);
    }
    pts.push([0.1, 0.2, -0.3]);
    pts.push([0.9, -0.9, 0.0]);
    let v = DMatrix::from_fn(pts.len(), 3, |r, c| pts[r][c]);
    let h = Polytope::convex_hull_of_points(&v).unwrap();
    assert_eq!(h.minimal().unwrap().n_facets(), 6);
    let (lo, hi) = h.bounding_box().unwrap();
    assert!((lo + DVector::from_element(3, 1.0)).amax() < 1e-12);
    assert!((hi - DVector::from_element(3, 1.0)).amax() < 1e-12);
}

#[test]
fn hull_of_random_points_contains_them_and_touches_them() {
    let mut rng = Rng(77);
    for &(n, k) in &[(2usize, 30usize), (3, 10)] {
        for &s in &[1e-6, 1.0, 1e6] {
            let v = DMatrix::from_fn(k, n, |_, _| s * rng.normal());
            let h = Polytope::convex_hull_of_points(&v).unwrap();
            assert!(h.contains(&v, None).unwrap().iter().all(|&b| b));
            let touch = &v * h.normals().transpose(); // k × facets
            for f in 0..h.n_facets() {
                let best = touch.column(f).max();
                let off = h.offsets()[f];
                assert!(
                    (best - off).abs() <= 1e-9 * s * 10.0,
                    "facet {f} misses the points"
                );
            }
        }
    }
    // flat: points on a plane in R³ give equality pairs
    let v = dmatrix![0.0, 0.0, 1.0; 1.0, 0.0, 1.0; 0.0, 1.0, 1.0; 1.0, 1.0, 1.0];
    let h = Polytope::convex_hull_of_points(&v).unwrap();
    assert!(h.contains(&dmatrix![0.5, 0.5, 1.0], None).unwrap()[0]);
    assert!(!h.contains(&dmatrix![0.5, 0.5, 1.001], None).unwrap()[0]);
}

#[test]
fn hull_of_polytopes_has_the_max_of_support_functions() {
    let mut rng = Rng(3);
    for &n in &[2usize, 3] {
        let a = random_polytope(n, 2 * n + 3, 50 + n as u64);
        let b = random_polytope(n, 2 * n + 3, 60 + n as u64)
            .translate(&DVector::from_element(n, 1.5))
            .unwrap();
        let h = Polytope::convex_hull(&[&a, &b]).unwrap();
        let d = random_dirs(&mut rng, 40, n);
        let (sa, sb) = (a.support(&d).unwrap(), b.support(&d).unwrap());
        let want = sa.zip_map(&sb, f64::max);
        let gap = max_rel_gap(&h.support(&d).unwrap(), &want);
        assert!(gap < 1e-9, "n={n}: {gap:e}");
    }
    assert!(Polytope::convex_hull(&[]).is_err());
}

/// The support values `±∞` the sums form internally: an unbounded operand gives an unbounded
/// sum (its `+∞` rows dropped, not an error), an empty operand an empty sum; user input with
/// infinite offsets stays a `NonFinite` error.
#[test]
fn minkowski_sums_of_unbounded_and_empty_operands() {
    for n in [2usize, 3] {
        // the slab |x0| ≤ 1, unbounded along the other coordinates
        let mut hm = DMatrix::zeros(2, n);
        hm[(0, 0)] = 1.0;
        hm[(1, 0)] = -1.0;
        let slab = Polytope::new(hm.clone(), dvector![1.0, 1.0]).unwrap();
        let boxed = Polytope::from_box(
            &DVector::from_element(n, -0.5),
            &DVector::from_element(n, 0.5),
        )
        .unwrap();
        let s = slab.minkowski_sum(&boxed).unwrap();
        assert!(!s.is_bounded().unwrap(), "n={n}");
        let mut d = DMatrix::zeros(3, n);
        d[(0, 0)] = 1.0;
        d[(1, 0)] = -1.0;
        d[(2, n - 1)] = 1.0;
        let h = s.support(&d).unwrap();
        assert_eq!((h[0], h[1], h[2]), (1.5, 1.5, f64::INFINITY), "n={n}");
        let empty = Polytope::new(hm, dvector![-1.0, -1.0]).unwrap();
        assert!(empty.minkowski_sum(&boxed).unwrap().is_empty().unwrap());
        assert!(boxed.minkowski_sum(&empty).unwrap().is_empty().unwrap());
    }
    assert!(matches!(
        Polytope::new(dmatrix![1.0; -1.0], dvector![f64::INFINITY, 1.0]),
        Err(Error::NonFinite { .. })
    ));
}

/// Fourier–Motzkin judges a combined row in the scale of its terms: the flat segment
/// `x0 = −0.3 x1` written with `0.1 + 0.2` on one side and `0.3` on the other cancels to a
/// rounding residue (~5e-17), which must be a zero row, not the cut `x1 ≤ 0` its
/// normalisation would make of it.
#[test]
fn fourier_motzkin_cancellation_is_a_zero_row() {
    for s in [1e-6, 1.0, 1e6] {
        let p = Polytope::new(
            dmatrix![1.0, 0.1 + 0.2; -1.0, -0.3; 0.0, 1.0; 0.0, -1.0],
            dvector![0.0, 0.0, s, s],
        )
        .unwrap();
        let q = p
            .project_with(&[1], ProjectionMethod::FourierMotzkin)
            .unwrap();
        let h = q.support(&dmatrix![1.0; -1.0]).unwrap();
        assert!((h[0] - s).abs() <= 1e-12 * s, "scale {s}: {h:?}");
        assert!((h[1] - s).abs() <= 1e-12 * s, "scale {s}: {h:?}");
    }
}

/// `Auto` onto two coordinates walks wherever the projection is bounded, also for an
/// unbounded `P` (a slab unbounded along the eliminated `x₃` only), and takes
/// Fourier–Motzkin where the projection itself is unbounded: the same sets as
/// Fourier–Motzkin's in both cases, and the explicit walk still refuses an unbounded `P`.
#[test]
fn auto_walks_a_bounded_projection_of_an_unbounded_polytope() {
    let cube = |free: usize| {
        let mut rows = Vec::new();
        let mut b = Vec::new();
        for j in 0..3 {
            for s in [1.0, -1.0] {
                if j == free && s < 0.0 {
                    continue; // x_free ≥ −1 dropped: unbounded along −e_free
                }
                let mut r = [0.0; 3];
                r[j] = s;
                rows.extend_from_slice(&r);
                b.push(1.0 + j as f64);
            }
        }
        // a tilted row couples the free coordinate to the others
        rows.extend_from_slice(&[0.3, 0.2, 1.0]);
        b.push(2.5);
        Polytope::new(
            DMatrix::from_row_slice(b.len(), 3, &rows),
            DVector::from_column_slice(&b),
        )
        .unwrap()
    };
    let p = cube(2);
    assert!(!p.is_bounded().unwrap());
    let same = |a: &Polytope, b: &Polytope| {
        let mut rng = Rng(77);
        for _ in 0..40 {
            let d = DMatrix::from_row_slice(1, 2, &[rng.normal(), rng.normal()]);
            let (x, y) = (a.support(&d).unwrap()[0], b.support(&d).unwrap()[0]);
            assert!(
                (x == y) || (x - y).abs() <= 1e-12 * (1.0 + x.abs()),
                "{x} against {y}"
            );
        }
    };
    // onto (x₀, x₁): bounded, walked
    let auto = p.project_with(&[0, 1], ProjectionMethod::Auto).unwrap();
    let fm = p
        .project_with(&[0, 1], ProjectionMethod::FourierMotzkin)
        .unwrap();
    assert!(auto.is_bounded().unwrap());
    assert_eq!(auto.n_facets(), fm.n_facets());
    same(&auto, &fm);
    assert!(matches!(
        p.project_with(&[0, 1], ProjectionMethod::SupportWalk),
        Err(Error::Unbounded { .. })
    ));
    // onto (x₀, x₂): unbounded along −e₂, so Fourier–Motzkin's answer
    let auto = p.project_with(&[0, 2], ProjectionMethod::Auto).unwrap();
    let fm = p
        .project_with(&[0, 2], ProjectionMethod::FourierMotzkin)
        .unwrap();
    assert!(!auto.is_bounded().unwrap());
    assert_eq!(auto.n_facets(), fm.n_facets());
    same(&auto, &fm);
}

/// `{x : aᵢᵀx ≤ 1}` for `m` random unit normals in `Rⁿ`: a polytope whose projections have
/// many facets.
fn facet_rich(n: usize, m: usize, seed: u64) -> Polytope {
    let mut rng = Rng(seed);
    let mut h = DMatrix::zeros(m, n);
    for i in 0..m {
        h.row_mut(i).copy_from(&rng.unit(n).transpose());
    }
    Polytope::new(h, DVector::from_element(m, 1.0)).unwrap()
}

/// A facet-rich 4-D source (200 random unit normals, offsets 1) onto three coordinates: its
/// first elimination step would form more than 5,000 rows from the irredundant source, and
/// Fourier–Motzkin refuses it by that count, before forming or reducing them, with
/// `Error::EliminationTooLarge` naming the bound (the Python layer's `method="auto"` takes
/// the vertex route there).
#[test]
fn fourier_motzkin_refuses_a_facet_rich_source_by_its_row_count() {
    let (n, m) = (4, 200);
    let p = facet_rich(n, m, 1360);
    for method in [ProjectionMethod::Auto, ProjectionMethod::FourierMotzkin] {
        match p.project_with(&[0, 1, 2], method) {
            Err(Error::EliminationTooLarge {
                dim,
                positive,
                negative,
                zero,
                combined,
                limit,
                ..
            }) => {
                assert_eq!(dim, 4);
                assert!(combined <= positive * negative);
                assert!(combined + zero > limit);
            }
            other => panic!("expected the row-bound refusal, got {other:?}"),
        }
    }
    // the same source onto two coordinates is the support walk's, and succeeds
    assert!(p.project(&[0, 1]).unwrap().n_facets() > 8);
}

/// A facet-rich 6-D source (60 random unit normals, offsets 1) onto three coordinates, which
/// the elimination refused before it carried the histories of its rows (its second step
/// asked for tens of thousands of rows): Chernikov's rules and the touching test keep each
/// step near the true facet count, and the result certifies against the source.
#[test]
fn fourier_motzkin_with_histories_projects_a_facet_rich_source() {
    let (n, m) = (6, 60);
    let p = facet_rich(n, m, 1360);
    let q = p
        .project_with(&[0, 1, 2], ProjectionMethod::FourierMotzkin)
        .unwrap();
    assert!(q.n_facets() > 50, "{}", q.n_facets());
    let c = p.certify_projection(&[0, 1, 2], &q).unwrap();
    assert!(c.holds(1e-9), "{c:?}");
    assert_eq!(q.minimal().unwrap().n_facets(), q.n_facets());
}
