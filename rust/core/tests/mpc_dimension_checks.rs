//! Every malformed input to the MPC and target solvers is an `Err`, never a panic.

mod mpc_common;

use mpc_common::*;
use nalgebra::{DMatrix, DVector};
use rempc_core::mpc::{
    MpcSolver, OffsetCost, SqpSettings, StageCost, SteadyTargetSolver, Terminal,
};
use rempc_core::Error;

fn spec() -> rempc_core::mpc::MpcSpec {
    genset_spec(5, StageCost::EconomicShifted, Terminal::SteadyState, true)
}

#[test]
fn spec_shapes_are_checked() {
    let ok = SqpSettings::default();
    let mut s = spec();
    s.a = DMatrix::zeros(3, 2);
    assert!(matches!(
        MpcSolver::new(s, ok),
        Err(Error::DimensionMismatch { .. })
    ));
    let mut s = spec();
    s.b = DMatrix::zeros(2, 3);
    assert!(matches!(
        MpcSolver::new(s, ok),
        Err(Error::DimensionMismatch { .. })
    ));
    let mut s = spec();
    s.c = DMatrix::zeros(5, 2);
    assert!(MpcSolver::new(s, ok).is_err());
    let mut s = spec();
    s.d = DMatrix::zeros(4, 3);
    assert!(MpcSolver::new(s, ok).is_err());
    let mut s = spec();
    s.normals = DMatrix::zeros(10, 4);
    assert!(MpcSolver::new(s, ok).is_err());
    let mut s = spec();
    s.a[(1, 1)] = f64::NAN;
    assert!(matches!(
        MpcSolver::new(s, ok),
        Err(Error::NonFinite { .. })
    ));
    let mut s = spec();
    s.horizon = 0;
    assert!(matches!(
        MpcSolver::new(s, ok),
        Err(Error::InvalidArgument { .. })
    ));
    let mut s = spec();
    s.economic = None;
    assert!(matches!(
        MpcSolver::new(s, ok),
        Err(Error::InvalidArgument { .. })
    ));
    let mut s = spec();
    s.offset_cost = Some(OffsetCost {
        qv: DMatrix::zeros(2, 2),
        rv: DMatrix::zeros(1, 3),
    });
    assert!(MpcSolver::new(s, ok).is_err());
    let mut s = spec();
    s.soft_penalty = -1.0;
    assert!(MpcSolver::new(s, ok).is_err());
    let mut s = spec();
    s.stage_cost = StageCost::Tracking {
        q: DMatrix::zeros(2, 2),
        r: DMatrix::identity(3, 3),
    };
    assert!(MpcSolver::new(s, ok).is_err());
    let mut s = spec();
    s.stage_cost = StageCost::Tracking {
        q: -DMatrix::identity(3, 3),
        r: DMatrix::identity(3, 3),
    };
    assert!(matches!(
        MpcSolver::new(s, ok),
        Err(Error::InvalidArgument { .. })
    ));
    for bad in [
        SqpSettings { tol: 0.0, ..ok },
        SqpSettings {
            qp_tol: f64::NAN,
            ..ok
        },
        SqpSettings { max_iter: 0, ..ok },
        SqpSettings {
            qp_max_iter: 0,
            ..ok
        },
        SqpSettings {
            time_limit_s: -1.0,
            ..ok
        },
    ] {
        assert!(MpcSolver::new(spec(), bad).is_err());
    }
}

#[test]
fn step_data_is_checked() {
    let mut s = MpcSolver::new(spec(), SqpSettings::default()).unwrap();
    let (z3, p) = (DVector::zeros(3), DVector::from_vec(vec![30.0]));
    // offsets never set
    assert!(matches!(
        s.solve(&z3, &p, &z3, &z3, false),
        Err(Error::InvalidArgument { .. })
    ));
    assert!(s
        .set_offsets(&DMatrix::zeros(4, 10), &DVector::zeros(10))
        .is_err());
    assert!(s
        .set_offsets(&DMatrix::zeros(5, 10), &DVector::zeros(9))
        .is_err());
    assert!(s
        .set_offsets(
            &DMatrix::from_element(5, 10, f64::INFINITY),
            &DVector::zeros(10)
        )
        .is_err());
    s.set_offsets(
        &DMatrix::from_element(5, 10, 1.0),
        &DVector::from_element(10, 1.0),
    )
    .unwrap();
    assert!(matches!(
        s.solve(&DVector::zeros(2), &p, &z3, &z3, false),
        Err(Error::DimensionMismatch { .. })
    ));
    assert!(s.solve(&z3, &DVector::zeros(2), &z3, &z3, false).is_err());
    assert!(s.solve(&z3, &p, &DVector::zeros(4), &z3, false).is_err());
    assert!(s.solve(&z3, &p, &z3, &DVector::zeros(2), false).is_err());
    assert!(matches!(
        s.solve(
            &DVector::from_vec(vec![f64::NAN, 0.0, 0.0]),
            &p,
            &z3,
            &z3,
            false
        ),
        Err(Error::NonFinite { .. })
    ));
    assert!(s
        .set_settings(SqpSettings {
            tol: -1.0,
            ..SqpSettings::default()
        })
        .is_err());
}

#[test]
fn target_inputs_are_checked() {
    let (a, b) = genset_ab();
    let (c, d, h, off) = genset_cd();
    let ok = SqpSettings::default();
    assert!(SteadyTargetSolver::new(
        a.clone(),
        b.clone(),
        c.clone(),
        d.clone(),
        DMatrix::zeros(10, 4),
        genset_cost(),
        ok
    )
    .is_err());
    assert!(SteadyTargetSolver::new(
        DMatrix::zeros(2, 3),
        b.clone(),
        c.clone(),
        d.clone(),
        h.clone(),
        genset_cost(),
        ok
    )
    .is_err());
    let small = genset_cost()
        .compose_affine(&DMatrix::zeros(6, 5), &DVector::zeros(6))
        .unwrap();
    assert!(SteadyTargetSolver::new(
        a.clone(),
        b.clone(),
        c.clone(),
        d.clone(),
        h.clone(),
        small,
        ok
    )
    .is_err());
    let mut t = SteadyTargetSolver::new(a, b, c, d, h, genset_cost(), ok).unwrap();
    let p = DVector::from_vec(vec![30.0]);
    assert!(t.solve(&DVector::zeros(9), &p, None).is_err());
    assert!(t.solve(&off, &DVector::zeros(2), None).is_err());
    assert!(t.solve(&off, &p, Some(&DVector::zeros(5))).is_err());
    assert!(t
        .solve(&off, &DVector::from_vec(vec![f64::NAN]), None)
        .is_err());
}

/// A horizon whose workspace exceeds the stated limit is refused before allocating.
#[test]
fn huge_horizon_is_refused_before_allocating() {
    for n in [1_000_000_000usize, usize::MAX] {
        let mut s = spec();
        s.horizon = n;
        match MpcSolver::new(s, SqpSettings::default()) {
            Err(Error::TooLarge { what, value, .. }) => {
                assert_eq!((what.as_str(), value), ("N", n))
            }
            Err(e) => panic!("N = {n}: expected TooLarge, got {e:?}"),
            Ok(_) => panic!("N = {n}: accepted"),
        }
    }
}
