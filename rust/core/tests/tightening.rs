//! Whole-horizon tightening: closed form vs LP, nesting, exactness, emptiness reports.

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rempc_core::nilpotent::{deadbeat, optimal, SetRef};
use rempc_core::sets::{Polytope, Zonotope};
use rempc_core::tightening::tighten;
use rempc_core::Error;

fn system() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let a = dmatrix![1.0, 0.1; 0.0, 1.0];
    let b = dmatrix![0.005; 0.1];
    let c = dmatrix![1.0, 0.0; 0.0, 1.0; 0.0, 0.0];
    let d = dmatrix![0.0; 0.0; 1.0];
    (a, b, c, d)
}

#[test]
fn zonotope_closed_form_equals_polytope_lp_and_exact() {
    let (a, b, c, d) = system();
    let fb = deadbeat(&a, &b).unwrap();
    assert_eq!(fb.steps(), 2);
    let y = Polytope::from_box(&dvector![-5.0, -2.0, -30.0], &dvector![5.0, 2.0, 30.0]).unwrap();
    let wz = Zonotope::from_box(&dvector![-0.01, -0.02], &dvector![0.01, 0.03]).unwrap();
    let (lo, hi) = wz.bounding_box().unwrap();
    let wp = Polytope::from_box(&lo, &hi).unwrap();
    let n = 6;
    let tz = tighten(&y, SetRef::Zonotope(&wz), &c, &d, &fb, n, 1e-3).unwrap();
    let tp = tighten(&y, SetRef::Polytope(&wp), &c, &d, &fb, n, 1e-3).unwrap();
    assert_eq!(tz.offsets.shape(), (n + 1, 6));
    // exact reference: each shrink from the zonotope map E_j W, summed stage by stage
    let mut expect = y.offsets().clone();
    for j in 0..n {
        for i in 0..6 {
            assert!((tz.offsets[(j, i)] - expect[i]).abs() <= 1e-12 * expect[i].abs().max(1.0));
            assert!(
                (tp.offsets[(j, i)] - tz.offsets[(j, i)]).abs() <= 1e-12 * expect[i].abs().max(1.0)
            );
        }
        if j < fb.steps() {
            let e = &c * &fb.l[j] + &d * &fb.m[j];
            let s = wz.map(&e).unwrap().support(y.normals()).unwrap();
            expect -= s;
        }
    }
    for i in 0..6 {
        assert!((tz.offsets[(n, i)] - expect[i]).abs() <= 1e-12 * expect[i].abs().max(1.0));
        assert!((tz.steady[i] - (expect[i] - 1e-3)).abs() <= 1e-12 * expect[i].abs().max(1.0));
    }
    // nested and constant after N_np
    for j in 0..n {
        for i in 0..6 {
            assert!(tz.offsets[(j + 1, i)] <= tz.offsets[(j, i)]);
            if j >= fb.steps() {
                assert_eq!(tz.offsets[(j + 1, i)], tz.offsets[(j, i)]);
            }
        }
    }
    let ys = tz.stage(&y, n + 1).unwrap();
    assert_eq!(ys.offsets(), &tz.steady);
    assert!(tz.stage(&y, n + 2).is_err());
}

#[test]
fn empty_stage_is_named_with_certificate() {
    let (a, b, c, d) = system();
    let fb = deadbeat(&a, &b).unwrap();
    let y = Polytope::from_box(&dvector![-5.0, -2.0, -1.0], &dvector![5.0, 2.0, 1.0]).unwrap();
    // u row: stage 1 shrinks |M_0| w a lot; make W large enough to empty stage 1 but not Y
    let big = Zonotope::from_box(&dvector![-0.1, -0.1], &dvector![0.1, 0.1]).unwrap();
    match tighten(&y, SetRef::Zonotope(&big), &c, &d, &fb, 5, 0.0) {
        Err(Error::EmptySet {
            stage: Some(s),
            facet: Some(f),
            certificate: Some(cert),
            ..
        }) => {
            assert!((1..=2).contains(&s), "stage {s}");
            assert!(cert[f] > 0.0);
            let p = Polytope::new(y.normals().clone(), DVector::zeros(6)).unwrap();
            // certificate: y ≥ 0, yᵀH = 0 and negative against the stage offsets
            let yv = DVector::from_vec(cert);
            assert!((p.normals().transpose() * &yv).amax() < 1e-12 * yv.sum());
        }
        other => panic!("expected EmptySet, got {other:?}"),
    }
    // eps too large empties only Y^s: stage N + 1
    let small = Zonotope::from_box(&dvector![-1e-4, -1e-4], &dvector![1e-4, 1e-4]).unwrap();
    match tighten(&y, SetRef::Zonotope(&small), &c, &d, &fb, 5, 1.5) {
        Err(Error::EmptySet { stage: Some(6), .. }) => {}
        other => panic!("expected EmptySet at stage 6, got {other:?}"),
    }
}

#[test]
fn genset_optimal_tightening_is_nonempty_and_nested() {
    let a = dmatrix![0.949, 3.5e-4, -0.054; 15.9, 0.789, 19.6; 0.0, 0.0, 0.368];
    let b = dmatrix![94.0, -0.162, -0.033; 2797.0, -1.39, 12.2; 0.0, 0.0, 0.632];
    let mut c = DMatrix::zeros(6, 3);
    c.view_mut((0, 0), (3, 3))
        .copy_from(&DMatrix::identity(3, 3));
    let mut d = DMatrix::zeros(6, 3);
    d.view_mut((3, 0), (3, 3))
        .copy_from(&DMatrix::identity(3, 3));
    let hi = dvector![200.0, 30000.0, 0.5, 2.0, 2000.0, 1.0];
    let y = Polytope::from_box(&(-&hi), &hi).unwrap();
    let wh = dvector![2.0, 3000.0, 0.001];
    let w = Zonotope::from_box(&(-&wh), &wh).unwrap();
    let fb = optimal(&a, &b, &c, &d, &y, SetRef::Zonotope(&w), 3, None).unwrap();
    let t = tighten(&y, SetRef::Zonotope(&w), &c, &d, &fb, 16, 1e-6).unwrap();
    for j in 0..16 {
        for i in 0..12 {
            assert!(t.offsets[(j + 1, i)] <= t.offsets[(j, i)] + 1e-12);
        }
    }
    assert!(!t.stage(&y, 17).unwrap().is_empty().unwrap());
}

#[test]
fn shape_errors() {
    let (a, b, c, d) = system();
    let fb = deadbeat(&a, &b).unwrap();
    let y = Polytope::from_box(&dvector![-5.0, -2.0, -1.0], &dvector![5.0, 2.0, 1.0]).unwrap();
    let w = Zonotope::from_box(&dvector![-0.1, -0.1], &dvector![0.1, 0.1]).unwrap();
    assert!(matches!(
        tighten(&y, SetRef::Zonotope(&w), &d, &d, &fb, 5, 0.0),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(matches!(
        tighten(&y, SetRef::Zonotope(&w), &c, &c, &fb, 5, 0.0),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(matches!(
        tighten(&y, SetRef::Zonotope(&w), &c, &d, &fb, 5, -1.0),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(matches!(
        tighten(&y, SetRef::Zonotope(&w), &c, &d, &fb, 5, f64::NAN),
        Err(Error::InvalidArgument { .. })
    ));
    let w3 = Zonotope::from_box(&dvector![-0.1, -0.1, 0.0], &dvector![0.1, 0.1, 0.0]).unwrap();
    assert!(matches!(
        tighten(&y, SetRef::Zonotope(&w3), &c, &d, &fb, 5, 0.0),
        Err(Error::DimensionMismatch { .. })
    ));
}
