//! The dense exact LP: optimal values against closed forms, certificates.

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rempc_core::lp::{maximize, LpOutcome};
use rempc_core::Error;

#[test]
fn optimal_vertex_and_multipliers() {
    // max x + y s.t. x ≤ 1/3, y ≤ 2/7, x + 2y ≤ 10 (redundant), scaled rows
    let h = dmatrix![3.0, 0.0; 0.0, 7.0; 1.0, 2.0];
    let b = dvector![1.0, 2.0, 10.0];
    match maximize(&h, &b, &dvector![1.0, 1.0]).unwrap() {
        LpOutcome::Optimal { x, value, multipliers, .. } => {
            assert_eq!(value, 1.0 / 3.0 + 2.0 / 7.0);
            assert!((x[0] - 1.0 / 3.0).abs() < 1e-16 && (x[1] - 2.0 / 7.0).abs() < 1e-16);
            // dual feasibility Hᵀy = c, y ≥ 0, complementary
            let r = h.transpose() * &multipliers - dvector![1.0, 1.0];
            assert!(r.amax() < 1e-15);
            assert!(multipliers.iter().all(|v| *v >= 0.0));
            assert_eq!(multipliers[2], 0.0);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn exact_to_rounding_on_an_ill_scaled_vertex() {
    // vertex of two nearly parallel lines: exact answer by Cramer's rule
    let h = dmatrix![1.0, 1.0; 1.0, 1.0 + 1e-6; -1.0, 0.0; 0.0, -1.0];
    let b = dvector![2.0, 2.0 + 3e-6, 10.0, 10.0];
    // c strictly inside the cone of the two normals: their vertex is optimal
    let c = dvector![1.0, 1.0 + 5e-7];
    match maximize(&h, &b, &c).unwrap() {
        LpOutcome::Optimal { x, value, .. } => {
            let y = 3.0; // (2 + 3e-6 − 2)/1e-6
            let xx = 2.0 - y;
            // the vertex has condition number ~1e6: coordinates to ~1e-10,
            // the value y_Wᵀh_W = (b1 + b2)/2 to rounding
            assert!((x[1] - y).abs() < 1e-9 && (x[0] - xx).abs() < 1e-9, "{x}");
            assert!((value - (2.0 + 1.5e-6)).abs() < 1e-14, "{value}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn infeasible_gives_farkas_certificate() {
    let h = dmatrix![1.0, 1.0; -1.0, 0.0; 0.0, -1.0];
    let b = dvector![-1.0, 0.0, 0.0];
    match maximize(&h, &b, &dvector![1.0, 0.0]).unwrap() {
        LpOutcome::Infeasible { certificate: y } => {
            assert!(y.iter().all(|v| *v >= 0.0));
            assert!((h.transpose() * &y).amax() < 1e-14);
            assert!(y.dot(&b) < 0.0);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn unbounded_gives_ray() {
    let h = dmatrix![-1.0, 0.0; 0.0, -1.0; 1.0, -1.0];
    let b = dvector![0.0, 0.0, 1.0];
    let c = dvector![1.0, 1.0];
    match maximize(&h, &b, &c).unwrap() {
        LpOutcome::Unbounded { point, ray } => {
            assert!((&h * &ray).iter().all(|v| *v <= 1e-14));
            assert!(c.dot(&ray) > 0.0);
            assert!((&h * &point - &b).iter().all(|v| *v <= 1e-12));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn degenerate_vertex_does_not_cycle() {
    // pyramid apex shared by many planes: many degenerate pivots
    let k = 24;
    let mut h = DMatrix::zeros(k + 1, 3);
    let mut b = DVector::zeros(k + 1);
    for i in 0..k {
        let t = std::f64::consts::TAU * i as f64 / k as f64;
        h[(i, 0)] = t.cos();
        h[(i, 1)] = t.sin();
        h[(i, 2)] = 1.0;
        b[i] = 1.0;
    }
    h[(k, 2)] = -1.0;
    b[k] = 0.0;
    match maximize(&h, &b, &dvector![0.01, 0.02, 1.0]).unwrap() {
        LpOutcome::Optimal { x, value, .. } => {
            assert!((x[2] - 1.0).abs() < 1e-15 && x[0].abs() < 1e-15 && x[1].abs() < 1e-15);
            assert!((value - 1.0).abs() < 1e-15);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_input_is_an_error() {
    let h = dmatrix![1.0, 0.0];
    assert!(matches!(maximize(&h, &dvector![1.0, 2.0], &dvector![1.0, 0.0]), Err(Error::DimensionMismatch { .. })));
    assert!(matches!(maximize(&h, &dvector![1.0], &dvector![1.0]), Err(Error::DimensionMismatch { .. })));
    assert!(matches!(maximize(&h, &dvector![f64::NAN], &dvector![1.0, 0.0]), Err(Error::NonFinite { .. })));
    assert!(matches!(maximize(&DMatrix::zeros(1, 0), &dvector![1.0], &DVector::zeros(0)), Err(Error::DimensionMismatch { .. })));
}
