//! Zonotopes: closed-form support, maps, sums, exact H-representation.

mod sets_util;

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rempc_core::sets::{Polytope, Zonotope};
use rempc_core::Error;
use sets_util::*;

#[test]
fn support_closed_form_and_box() {
    let z = Zonotope::new(dvector![1.0, -1.0], dmatrix![1.0, 0.5; 0.0, 2.0]).unwrap();
    let s = z.support(&dmatrix![1.0, 0.0; 0.0, 1.0; 1.0, 1.0]).unwrap();
    assert_eq!(s, dvector![1.0 + 1.5, -1.0 + 2.0, 0.0 + 1.0 + 2.5]);
    let b = Zonotope::from_box(&dvector![0.0, 2.0], &dvector![2.0, 6.0]).unwrap();
    assert_eq!(b.center(), &dvector![1.0, 4.0]);
    assert_eq!(
        b.bounding_box().unwrap(),
        (dvector![0.0, 2.0], dvector![2.0, 6.0])
    );
    assert!(matches!(
        Zonotope::from_box(&dvector![1.0], &dvector![0.0]),
        Err(Error::InvalidArgument { .. })
    ));
}

#[test]
fn map_and_minkowski_sum() {
    let z1 = Zonotope::from_box(&dvector![-1.0, -1.0], &dvector![1.0, 1.0]).unwrap();
    let z2 = Zonotope::new(dvector![0.5, 0.0], dmatrix![0.3; 0.1]).unwrap();
    let m = dmatrix![1.0, 2.0; 0.0, 1.0; 1.0, 1.0];
    let mz = z1.map(&m).unwrap();
    assert_eq!(mz.dim(), 3);
    let mut rng = Rng(3);
    let dirs = DMatrix::from_fn(20, 2, |_, _| rng.normal());
    let s = z1.minkowski_sum(&z2).unwrap().support(&dirs).unwrap();
    let s1 = z1.support(&dirs).unwrap();
    let s2 = z2.support(&dirs).unwrap();
    for k in 0..20 {
        assert!((s[k] - s1[k] - s2[k]).abs() < 1e-14);
    }
    // h_{MZ}(a) = h_Z(Mᵀa)
    let d3 = DMatrix::from_fn(10, 3, |_, _| rng.normal());
    let lhs = mz.support(&d3).unwrap();
    let rhs = z1.support(&(d3 * &m)).unwrap();
    assert!((lhs - rhs).amax() < 1e-13);
}

#[test]
fn to_polytope_is_exact_up_to_dim_4() {
    let mut rng = Rng(21);
    for n in 1..=4 {
        for p in [n, n + 2, 2 * n + 1] {
            let g = DMatrix::from_fn(n, p, |_, _| rng.normal());
            let c = DVector::from_fn(n, |_, _| rng.normal());
            let z = Zonotope::new(c, g).unwrap();
            let poly = z.to_polytope().unwrap();
            // same support function in random directions
            let dirs = DMatrix::from_fn(30, n, |_, _| rng.normal());
            let hz = z.support(&dirs).unwrap();
            let hp = poly.support(&dirs).unwrap();
            for k in 0..30 {
                assert!(
                    (hz[k] - hp[k]).abs() <= 1e-10 * hz[k].abs().max(1.0),
                    "n {n} p {p}: {} vs {}",
                    hz[k],
                    hp[k]
                );
            }
            // every row is a facet (no redundant rows)
            assert_eq!(
                poly.minimal_indices().unwrap().len(),
                poly.n_facets(),
                "n {n} p {p}"
            );
        }
    }
}

#[test]
fn to_polytope_flat_and_degenerate() {
    // a segment in R^3
    let z = Zonotope::new(dvector![1.0, 0.0, 0.0], dmatrix![1.0; 1.0; 0.0]).unwrap();
    let p = z.to_polytope().unwrap();
    let dirs = dmatrix![1.0, 0.0, 0.0; 0.0, 0.0, 1.0; 1.0, -1.0, 0.0; -1.0, -1.0, 0.5];
    let hz = z.support(&dirs).unwrap();
    let hp = p.support(&dirs).unwrap();
    assert!((hz - hp).amax() < 1e-12);
    // a point
    let pt = Zonotope::new(dvector![1.0, 2.0], DMatrix::zeros(2, 0))
        .unwrap()
        .to_polytope()
        .unwrap();
    assert_eq!(
        pt.bounding_box().unwrap(),
        (dvector![1.0, 2.0], dvector![1.0, 2.0])
    );
    // parallel generators merge
    let z = Zonotope::new(dvector![0.0, 0.0], dmatrix![1.0, 2.0, 0.0; 0.0, 0.0, 1.0]).unwrap();
    let p: Polytope = z.to_polytope().unwrap();
    assert_eq!(p.n_facets(), 4);
    assert_eq!(
        p.bounding_box().unwrap(),
        (dvector![-3.0, -1.0], dvector![3.0, 1.0])
    );
}

#[test]
fn to_polytope_refuses_above_dim_4() {
    let z = Zonotope::new(DVector::zeros(5), DMatrix::identity(5, 5)).unwrap();
    match z.to_polytope() {
        Err(Error::InvalidArgument { reason, .. }) => assert!(reason.contains("≤ 4")),
        other => panic!("{other:?}"),
    }
}
