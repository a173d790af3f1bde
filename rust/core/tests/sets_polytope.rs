//! Polytope basics: construction, support (exact), Pontryagin, maps, containment.

mod sets_util;

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rempc_core::sets::{Polytope, SupportFunction, Zonotope};
use rempc_core::Error;
use sets_util::*;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn rows_are_normalised_and_zero_rows_dropped() {
    let h = dmatrix![2.0, 0.0; 0.0, 0.0; 0.0, -3.0];
    let p = Polytope::new(h, dvector![4.0, 1.0, 3.0]).unwrap();
    assert_eq!(p.n_facets(), 2);
    assert_eq!(p.normals(), &dmatrix![1.0, 0.0; 0.0, -1.0]);
    assert_eq!(p.offsets(), &dvector![2.0, 1.0]);
}

#[test]
fn infeasible_zero_row_gives_empty_with_certificate() {
    let p = Polytope::new(dmatrix![0.0, 0.0; 1.0, 0.0], dvector![-1.0, 1.0]).unwrap();
    assert!(p.is_empty().unwrap());
    let y = p.emptiness_certificate().unwrap().unwrap();
    check_farkas(&p, &y);
    assert!(p.support(&dmatrix![1.0, 0.0]).unwrap()[0] == f64::NEG_INFINITY);
}

fn check_farkas(p: &Polytope, y: &DVector<f64>) {
    assert!(y.iter().all(|v| *v >= 0.0));
    let yh = p.normals().transpose() * y;
    let scale: f64 = y.iter().sum();
    assert!(yh.amax() <= 1e-12 * scale, "yᵀH = {yh}");
    assert!(y.dot(p.offsets()) < 0.0);
}

#[test]
fn support_of_box_is_exact() {
    let lo = dvector![-1.0, 0.3, 2.0];
    let hi = dvector![2.5, 0.7, 9.0];
    let p = Polytope::from_box(&lo, &hi).unwrap();
    let mut rng = Rng(7);
    let dirs = DMatrix::from_fn(50, 3, |_, _| rng.normal());
    let s = p.support(&dirs).unwrap();
    for r in 0..50 {
        let exact: f64 = (0..3)
            .map(|j| {
                if dirs[(r, j)] > 0.0 {
                    dirs[(r, j)] * hi[j]
                } else {
                    dirs[(r, j)] * lo[j]
                }
            })
            .sum();
        assert!(rel(s[r], exact) <= 1e-13, "{} vs {}", s[r], exact);
    }
}

#[test]
fn support_matches_vertex_maximum_in_2d() {
    for seed in 0..20 {
        let p = random_polytope(2, 12, seed);
        let verts = vertices_2d(&p);
        let mut rng = Rng(100 + seed);
        for _ in 0..20 {
            let a = rng.unit(2);
            let exact = verts
                .iter()
                .map(|v| a[0] * v[0] + a[1] * v[1])
                .fold(f64::NEG_INFINITY, f64::max);
            let (s, x) = p.support_with_maximizer(&a).unwrap();
            assert!(
                (s - exact).abs() <= 1e-12 * exact.abs().max(1.0),
                "seed {seed}: {s} vs {exact}"
            );
            let x = x.unwrap();
            assert!((a.dot(&x) - s).abs() <= 1e-12 * s.abs().max(1.0));
            assert!(
                p.contains(&DMatrix::from_row_slice(1, 2, x.as_slice()), Some(1e-12))
                    .unwrap()[0]
            );
        }
    }
}

#[test]
fn unbounded_and_empty_support() {
    let half = Polytope::new(dmatrix![1.0, 0.0], dvector![1.0]).unwrap();
    let s = half
        .support(&dmatrix![1.0, 0.0; -1.0, 0.0; 0.0, 1.0; 0.0, 0.0])
        .unwrap();
    assert_eq!(s[0], 1.0);
    assert_eq!(s[1], f64::INFINITY);
    assert_eq!(s[2], f64::INFINITY);
    assert_eq!(s[3], 0.0);
    assert!(!half.is_bounded().unwrap());
    let (c, r) = half.chebyshev_center().unwrap();
    assert!(r.is_infinite());
    assert!(
        half.contains(&DMatrix::from_row_slice(1, 2, c.as_slice()), None)
            .unwrap()[0]
    );
    let empty = Polytope::new(dmatrix![1.0; -1.0], dvector![0.0, -1.0]).unwrap();
    assert!(empty.is_empty().unwrap());
    assert_eq!(empty.support(&dmatrix![1.0]).unwrap()[0], f64::NEG_INFINITY);
    check_farkas(&empty, &empty.emptiness_certificate().unwrap().unwrap());
    assert!(matches!(
        empty.chebyshev_center(),
        Err(Error::EmptySet {
            certificate: Some(_),
            ..
        })
    ));
    assert!(matches!(empty.bounding_box(), Err(Error::EmptySet { .. })));
    assert!(matches!(half.bounding_box(), Err(Error::Unbounded { .. })));
}

#[test]
fn pontryagin_true_difference_when_zero_not_in_q() {
    // P = [0, 2], Q = {1}  →  [−1, 1]   (MPT3 returns P ∩ (P ⊖ Q) = [0, 1])
    let p = Polytope::from_box(&dvector![0.0], &dvector![2.0]).unwrap();
    let q = Zonotope::new(dvector![1.0], DMatrix::zeros(1, 0)).unwrap();
    let d = p.pontryagin_difference(&q).unwrap();
    let (lo, hi) = d.bounding_box().unwrap();
    assert_eq!((lo[0], hi[0]), (-1.0, 1.0));
    let qp = Polytope::from_box(&dvector![1.0], &dvector![1.0]).unwrap();
    let d2 = p.pontryagin_difference(&qp).unwrap();
    assert_eq!(d2.offsets(), d.offsets());
}

#[test]
fn pontryagin_of_polytope_by_polytope_and_empty_result() {
    let p = Polytope::from_box(&dvector![-1.0, -1.0], &dvector![1.0, 1.0]).unwrap();
    let q = Polytope::from_box(&dvector![-0.25, -0.5], &dvector![0.25, 0.5]).unwrap();
    let d = p.pontryagin_difference(&q).unwrap();
    assert_eq!(d.offsets(), &dvector![0.75, 0.5, 0.75, 0.5]);
    let big = Polytope::from_box(&dvector![-2.0, -0.1], &dvector![2.0, 0.1]).unwrap();
    let e = p.pontryagin_difference(&big).unwrap();
    assert!(e.is_empty().unwrap());
    check_farkas(&e, &e.emptiness_certificate().unwrap().unwrap());
}

#[test]
fn intersect_preimage_image_translate() {
    let p = Polytope::from_box(&dvector![-1.0, -1.0], &dvector![1.0, 1.0]).unwrap();
    let q = Polytope::new(dmatrix![1.0, 1.0], dvector![0.0]).unwrap();
    let r = p.intersect(&q).unwrap();
    assert_eq!(r.n_facets(), 5);
    let s = r.support(&dmatrix![1.0, 0.0]).unwrap();
    assert!((s[0] - 1.0).abs() < 1e-15);
    // preimage of the box under x ↦ 2x + (1, 0)
    let m = dmatrix![2.0, 0.0; 0.0, 2.0];
    let pre = p.preimage(&m, &dvector![1.0, 0.0]).unwrap();
    let (lo, hi) = pre.bounding_box().unwrap();
    assert!((lo[0] + 1.0).abs() < 1e-15 && hi[0].abs() < 1e-15);
    assert!((lo[1] + 0.5).abs() < 1e-15 && (hi[1] - 0.5).abs() < 1e-15);
    let img = p.image(&m).unwrap();
    let (lo, hi) = img.bounding_box().unwrap();
    assert_eq!((lo[0], hi[0], lo[1], hi[1]), (-2.0, 2.0, -2.0, 2.0));
    // a singular map: the flat image {(s, s) : |s| ≤ sum of the half-widths}, by projection
    let flat = p.image(&dmatrix![1.0, 1.0; 1.0, 1.0]).unwrap();
    let s = flat.support(&dmatrix![1.0, 1.0; 1.0, -1.0]).unwrap();
    let half = p.support(&dmatrix![1.0, 1.0]).unwrap()[0];
    assert!((s[0] - 2.0 * half).abs() < 1e-14 && s[1].abs() < 1e-14);
    let t = p.translate(&dvector![3.0, 0.0]).unwrap();
    let (lo, _) = t.bounding_box().unwrap();
    assert_eq!(lo[0], 2.0);
}

#[test]
fn contains_points_and_sets() {
    let p = Polytope::from_box(&dvector![-1.0, -1.0], &dvector![1.0, 1.0]).unwrap();
    let pts = dmatrix![0.0, 0.0; 1.0, 1.0; 1.0 + 1e-12, 0.0; 1.1, 0.0];
    assert_eq!(
        p.contains(&pts, None).unwrap(),
        vec![true, true, true, false]
    );
    assert_eq!(
        p.contains(&pts, Some(0.0)).unwrap(),
        vec![true, true, false, false]
    );
    let z = Zonotope::new(dvector![0.0, 0.0], dmatrix![0.5, 0.5; 0.5, -0.5]).unwrap();
    assert!(p.contains_set(&z).unwrap());
    let z2 = Zonotope::new(dvector![0.0, 0.0], dmatrix![0.6, 0.5; 0.5, -0.5]).unwrap();
    assert!(!p.contains_set(&z2).unwrap());
}

#[test]
fn chebyshev_center_of_box_and_triangle() {
    let p = Polytope::from_box(&dvector![0.0, 0.0], &dvector![4.0, 2.0]).unwrap();
    let (c, r) = p.chebyshev_center().unwrap();
    assert_eq!(r, 1.0);
    assert!((c[1] - 1.0).abs() < 1e-15 && c[0] >= 1.0 - 1e-15 && c[0] <= 3.0 + 1e-15);
    // right triangle x ≥ 0, y ≥ 0, x + y ≤ 1: r = 1/(2+√2)
    let t = Polytope::new(
        dmatrix![-1.0, 0.0; 0.0, -1.0; 1.0, 1.0],
        dvector![0.0, 0.0, 1.0],
    )
    .unwrap();
    let (c, r) = t.chebyshev_center().unwrap();
    let exact = 1.0 / (2.0 + 2f64.sqrt());
    assert!(rel(r, exact) < 1e-14, "{r} vs {exact}");
    assert!(rel(c[0], exact) < 1e-14 && rel(c[1], exact) < 1e-14);
}

#[test]
fn flat_polytope_is_nonempty_with_zero_radius() {
    let p = Polytope::from_box(&dvector![0.0, -1.0], &dvector![0.0, 1.0]).unwrap();
    assert!(!p.is_empty().unwrap());
    let (_, r) = p.chebyshev_center().unwrap();
    assert_eq!(r, 0.0);
    assert_eq!(p.support(&dmatrix![0.0, 1.0]).unwrap()[0], 1.0);
}

/// A box of half-width 1e-8 and one of 1e8 behave exactly like the unit box.
#[test]
fn scale_invariance_of_every_decision() {
    let unit = random_polytope(3, 20, 3);
    let mut rng = Rng(11);
    let dirs = DMatrix::from_fn(10, 3, |_, _| rng.normal());
    let pts = samples(&mut rng, &[-1.2; 3], &[1.2; 3], 200);
    let s1 = unit.support(&dirs).unwrap();
    let (c1, r1) = unit.chebyshev_center().unwrap();
    let m1 = unit.minimal_indices().unwrap();
    let in1 = unit.contains(&pts, None).unwrap();
    for scale in [1e-8, 1e8, 2f64.powi(-30), 3.7e5] {
        let p = Polytope::new(unit.normals().clone(), unit.offsets() * scale).unwrap();
        assert!(!p.is_empty().unwrap());
        let s = p.support(&dirs).unwrap();
        for k in 0..10 {
            assert!(rel(s[k], s1[k] * scale) < 1e-13, "scale {scale}");
        }
        let (c, r) = p.chebyshev_center().unwrap();
        assert!(rel(r, r1 * scale) < 1e-13);
        assert!((&c - &c1 * scale).amax() < 1e-12 * scale);
        assert_eq!(p.minimal_indices().unwrap(), m1, "scale {scale}");
        assert_eq!(
            p.contains(&(&pts * scale), None).unwrap(),
            in1,
            "scale {scale}"
        );
        let bb = p.bounding_box().unwrap();
        let bb1 = unit.bounding_box().unwrap();
        assert!((&bb.1 - &bb1.1 * scale).amax() < 1e-13 * scale);
    }
    // and the plain box at both scales
    for w in [1e-8, 1.0, 1e8] {
        let b = Polytope::from_box(&DVector::from_element(2, -w), &DVector::from_element(2, w))
            .unwrap();
        assert!(!b.is_empty().unwrap());
        assert_eq!(b.chebyshev_center().unwrap().1, w);
        assert_eq!(b.minimal_indices().unwrap(), vec![0, 1, 2, 3]);
        assert_eq!(b.support(&dmatrix![1.0, 1.0]).unwrap()[0], 2.0 * w);
        let pts = dmatrix![0.99, 0.0; 1.01, 0.0; 1.0, -1.0] * w;
        assert_eq!(b.contains(&pts, None).unwrap(), vec![true, false, true]);
    }
}

#[test]
fn support_trait_object_dispatch() {
    let p = Polytope::from_box(&dvector![-1.0], &dvector![2.0]).unwrap();
    let s: &dyn SupportFunction = &p;
    assert_eq!(s.dim(), 1);
    assert_eq!(s.support(&dmatrix![1.0; -1.0]).unwrap(), dvector![2.0, 1.0]);
}
