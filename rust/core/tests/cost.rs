//! Certificates for the economic cost: exact expansion, exact derivatives, exact composition.

use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use rempc_core::cost::{QuadraticResidual, ResidualCost};
use rempc_core::Error;

fn vec_strategy(n: usize) -> impl Strategy<Value = DVector<f64>> {
    prop::collection::vec(-3.0..3.0f64, n).prop_map(DVector::from_vec)
}

fn mat_strategy(r: usize, c: usize) -> impl Strategy<Value = DMatrix<f64>> {
    prop::collection::vec(-3.0..3.0f64, r * c).prop_map(move |v| DMatrix::from_vec(r, c, v))
}

proptest! {
    #[test]
    fn product_matches_direct_evaluation(
        a1 in vec_strategy(4), a2 in vec_strategy(4), b1 in -5.0..5.0f64, b2 in -5.0..5.0f64,
        z in vec_strategy(4), p0 in -10.0..10.0f64,
    ) {
        let r = QuadraticResidual::product(&a1, b1, &a2, b2, Some(0), 2.0).unwrap();
        let p = DVector::from_vec(vec![p0]);
        let direct = (a1.dot(&z) + b1) * (a2.dot(&z) + b2) - p0;
        let got = r.eval(&z, &p);
        prop_assert!((got - direct).abs() <= 1e-12 * (1.0 + direct.abs()), "{got} vs {direct}");
        prop_assert!((r.residual(&z, &p).unwrap() - got).abs() == 0.0);
    }

    #[test]
    fn jacobian_matches_finite_differences(
        qm in mat_strategy(3, 3), qv in vec_strategy(3), a in vec_strategy(3), z in vec_strategy(3),
        c in -2.0..2.0f64,
    ) {
        let r1 = QuadraticResidual::new(qm, qv, c, Some(1), 1.5).unwrap();
        let r2 = QuadraticResidual::affine(&a, 0.3, None, 0.5).unwrap();
        let cost = ResidualCost::new(vec![r1, r2], 2).unwrap();
        let p = DVector::from_vec(vec![0.1, -0.7]);
        let jac = cost.jacobian(&z, &p).unwrap();
        let h = 1e-6;
        for k in 0..3 {
            let mut zp = z.clone();
            zp[k] += h;
            let mut zm = z.clone();
            zm[k] -= h;
            let fd = (cost.residuals(&zp, &p).unwrap() - cost.residuals(&zm, &p).unwrap()) / (2.0 * h);
            for i in 0..2 {
                prop_assert!((jac[(i, k)] - fd[i]).abs() <= 1e-6 * (1.0 + fd[i].abs()));
            }
        }
        // value = Σ w r²
        let res = cost.residuals(&z, &p).unwrap();
        let v = 1.5 * res[0] * res[0] + 0.5 * res[1] * res[1];
        prop_assert!((cost.value(&z, &p).unwrap() - v).abs() <= 1e-12 * (1.0 + v));
    }

    #[test]
    fn compose_affine_matches_evaluation(
        qm in mat_strategy(3, 3), qv in vec_strategy(3), s in mat_strategy(3, 2), s0 in vec_strategy(3),
        zeta in vec_strategy(2),
    ) {
        let r = QuadraticResidual::new(qm, qv, 0.4, Some(0), 1.0).unwrap();
        let rc = r.compose_affine(&s, &s0).unwrap();
        prop_assert_eq!(rc.dim(), 2);
        let p = DVector::from_vec(vec![1.25]);
        let direct = r.eval(&(&s * &zeta + &s0), &p);
        let got = rc.eval(&zeta, &p);
        prop_assert!((got - direct).abs() <= 1e-10 * (1.0 + direct.abs()), "{got} vs {direct}");
        let cost = ResidualCost::new(vec![r.clone()], 1).unwrap();
        let cc = cost.compose_affine(&s, &s0).unwrap();
        let d2 = cost.value(&(&s * &zeta + &s0), &p).unwrap();
        prop_assert!((cc.value(&zeta, &p).unwrap() - d2).abs() <= 1e-9 * (1.0 + d2));
    }
}

#[test]
fn q_is_symmetrised_and_gradient_exact() {
    let q = DMatrix::from_row_slice(2, 2, &[1.0, 4.0, 0.0, 2.0]);
    let r = QuadraticResidual::new(q, DVector::from_vec(vec![1.0, -1.0]), 0.0, None, 1.0).unwrap();
    assert_eq!(r.q_mat()[(0, 1)], 2.0);
    assert_eq!(r.q_mat()[(1, 0)], 2.0);
    let z = DVector::from_vec(vec![0.5, -1.0]);
    // 2Qz + q with Q = [[1,2],[2,2]]
    let g = r.gradient(&z);
    assert_eq!(
        g,
        DVector::from_vec(vec![2.0 * (0.5 - 2.0) + 1.0, 2.0 * (1.0 - 2.0) - 1.0])
    );
}

#[test]
fn genset_power_residual() {
    // ω_e τ_eng / 1000 − P_ref with ω_e = 170 + Δω_e and τ_eng = 200 + 330 Δt_δ − 0.3 Δω_e
    let mut a1 = DVector::zeros(6);
    a1[0] = 1.0 / 1000.0;
    let mut a2 = DVector::zeros(6);
    a2[0] = -0.3;
    a2[3] = 330.0;
    let r = QuadraticResidual::product(&a1, 0.17, &a2, 200.0, Some(0), 1.0).unwrap();
    let z = DVector::from_vec(vec![10.0, 0.0, 0.0, 0.1, 0.0, 0.0]);
    let p = DVector::from_vec(vec![30.0]);
    let power = 180.0 * (200.0 + 33.0 - 3.0) / 1000.0;
    assert!((r.eval(&z, &p) - (power - 30.0)).abs() < 1e-12);
}

#[test]
fn bad_inputs_are_errors() {
    let z2 = DVector::zeros(2);
    assert!(matches!(
        QuadraticResidual::new(DMatrix::zeros(2, 3), z2.clone(), 0.0, None, 1.0),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(matches!(
        QuadraticResidual::new(DMatrix::zeros(3, 3), z2.clone(), 0.0, None, 1.0),
        Err(Error::DimensionMismatch { .. })
    ));
    let mut bad = DMatrix::zeros(2, 2);
    bad[(1, 0)] = f64::NAN;
    assert!(matches!(
        QuadraticResidual::new(bad, z2.clone(), 0.0, None, 1.0),
        Err(Error::NonFinite { index: 2, .. })
    ));
    assert!(
        QuadraticResidual::new(DMatrix::zeros(2, 2), z2.clone(), f64::INFINITY, None, 1.0).is_err()
    );
    assert!(matches!(
        QuadraticResidual::new(DMatrix::zeros(2, 2), z2.clone(), 0.0, None, -1.0),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(QuadraticResidual::product(&z2, 0.0, &DVector::zeros(3), 0.0, None, 1.0).is_err());
    assert!(QuadraticResidual::affine(&z2, f64::NAN, None, 1.0).is_err());
    let r = QuadraticResidual::affine(&z2, 0.0, Some(1), 1.0).unwrap();
    assert!(r.compose_affine(&DMatrix::zeros(3, 2), &z2).is_err());
    assert!(r
        .compose_affine(&DMatrix::zeros(2, 2), &DVector::zeros(3))
        .is_err());
    assert!(r.residual(&DVector::zeros(3), &DVector::zeros(2)).is_err());
    assert!(r.residual(&z2, &DVector::zeros(1)).is_err());
    assert!(r.eval(&DVector::zeros(3), &DVector::zeros(2)).is_nan());
    // param index out of range, mixed dimensions, empty list
    assert!(matches!(
        ResidualCost::new(vec![r.clone()], 1),
        Err(Error::InvalidArgument { .. })
    ));
    let r3 = QuadraticResidual::affine(&DVector::zeros(3), 0.0, None, 1.0).unwrap();
    assert!(matches!(
        ResidualCost::new(vec![r.clone(), r3], 2),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(ResidualCost::new(vec![], 0).is_err());
    let cost = ResidualCost::new(vec![r], 2).unwrap();
    assert!(cost.value(&DVector::zeros(3), &DVector::zeros(2)).is_err());
    assert!(cost.value(&z2, &DVector::zeros(1)).is_err());
    assert!(cost
        .jacobian(&DVector::from_vec(vec![f64::NAN, 0.0]), &DVector::zeros(2))
        .is_err());
    assert!(cost
        .residuals(&z2, &DVector::from_vec(vec![0.0, f64::INFINITY]))
        .is_err());
}
