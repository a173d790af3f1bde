//! The steady target where `I − A` is singular (an integrating state): the SQP then runs on an
//! orthonormal basis of the steady states rather than on `u`. The genset with an extra
//! integrator that neither the cost nor the dynamics of the rest see must give the genset's
//! own target, and an affine term that pushes the integrator has no steady state at all.

mod mpc_common;

use mpc_common::*;
use nalgebra::{DMatrix, DVector};
use rempc_core::mpc::{SolveStatus, SqpSettings, SteadyTargetSolver};

/// The genset with a fourth state `x₄⁺ = x₄` bounded by |x₄| ≤ 5 (z = (x₁..x₄, u₁..u₃)).
fn with_integrator() -> SteadyTargetSolver {
    let (a3, b3) = genset_ab();
    let (c3, d3, h3, _) = genset_cd();
    let mut a = DMatrix::zeros(4, 4);
    a.view_mut((0, 0), (3, 3)).copy_from(&a3);
    a[(3, 3)] = 1.0;
    let mut b = DMatrix::zeros(4, 3);
    b.view_mut((0, 0), (3, 3)).copy_from(&b3);
    let mut c = DMatrix::zeros(6, 4);
    c.view_mut((0, 0), (5, 3)).copy_from(&c3);
    c[(5, 3)] = 1.0;
    let mut d = DMatrix::zeros(6, 3);
    d.view_mut((0, 0), (5, 3)).copy_from(&d3);
    let mut h = DMatrix::zeros(12, 6);
    h.view_mut((0, 0), (5, 5))
        .copy_from(&h3.view((0, 0), (5, 5)));
    h.view_mut((6, 0), (5, 5))
        .copy_from(&h3.view((5, 0), (5, 5)));
    h[(5, 5)] = 1.0;
    h[(11, 5)] = -1.0;
    // the genset's cost on (x₁..x₃, u): z₆ = S z₇
    let mut s = DMatrix::zeros(6, 7);
    for (r, col) in [0, 1, 2, 4, 5, 6].into_iter().enumerate() {
        s[(r, col)] = 1.0;
    }
    let cost = genset_cost()
        .compose_affine(&s, &DVector::zeros(6))
        .unwrap();
    SteadyTargetSolver::new(a, b, c, d, h, cost, SqpSettings::default()).unwrap()
}

fn offsets4() -> DVector<f64> {
    let (_, _, _, off) = genset_cd();
    let mut o = DVector::zeros(12);
    o.rows_mut(0, 5).copy_from(&off.rows(0, 5));
    o[5] = 5.0;
    o.rows_mut(6, 5).copy_from(&off.rows(5, 5));
    o[11] = 5.0;
    o
}

#[test]
fn the_integrator_plant_has_the_genset_target() {
    let mut ts4 = with_integrator();
    let mut ts3 = genset_target_solver();
    let (_, _, _, off) = genset_cd();
    let off4 = offsets4();
    for (p_ref, c3) in [
        (30.0, [0.0, 0.0, 0.0]),
        (45.0, [0.0, 0.0, 0.0]),
        (40.0, [-0.4, 30.0, 0.05]),
    ] {
        let p = DVector::from_vec(vec![p_ref]);
        let c3 = DVector::from_vec(c3.to_vec());
        let mut c4 = DVector::zeros(4);
        c4.rows_mut(0, 3).copy_from(&c3);
        ts3.set_affine(&c3).unwrap();
        ts4.set_affine(&c4).unwrap();
        let t3 = ts3.solve(&off, &p, None).unwrap();
        let t4 = ts4.solve(&off4, &p, None).unwrap();
        assert_eq!(t3.status, SolveStatus::Solved);
        assert_eq!(t4.status, SolveStatus::Solved, "p {p_ref}");
        assert!(ts4.violation(&t4.x, &t4.u) < 1e-7);
        assert!(
            (t4.cost - t3.cost).abs() <= 1e-8 * (1.0 + t3.cost.abs()),
            "p {p_ref}: {} vs {}",
            t4.cost,
            t3.cost
        );
        // the same point (the tie-break picks one in both), to the flat optimum's accuracy
        let scale = [105.0, 9425.0, 0.65, 400.0, 20.0, 20.0];
        let z3: Vec<f64> = t3.x.iter().chain(t3.u.iter()).copied().collect();
        let z4: Vec<f64> = t4.x.rows(0, 3).iter().chain(t4.u.iter()).copied().collect();
        for k in 0..6 {
            assert!(
                (z3[k] - z4[k]).abs() <= 1e-4 * scale[k],
                "p {p_ref}: component {k}: {} vs {}",
                z4[k],
                z3[k]
            );
        }
        // from a start off the steady states: the same optimum
        let z0 = DVector::from_vec(vec![1.0, -50.0, 2.0, 3.0, 0.1, 5.0, -2.0]);
        let t5 = ts4.solve(&off4, &p, Some(&z0)).unwrap();
        assert_eq!(t5.status, SolveStatus::Solved);
        assert!((t5.cost - t3.cost).abs() <= 1e-7 * (1.0 + t3.cost.abs()));
        assert!(ts4.violation(&t5.x, &t5.u) < 1e-7);
    }
}

#[test]
fn an_affine_term_that_drives_the_integrator_has_no_steady_state() {
    let mut ts4 = with_integrator();
    let p = DVector::from_vec(vec![40.0]);
    ts4.set_affine(&DVector::from_vec(vec![0.0, 0.0, 0.0, 0.1]))
        .unwrap();
    let t = ts4.solve(&offsets4(), &p, None).unwrap();
    assert_eq!(t.status, SolveStatus::Infeasible);
    // and back to a reachable c: solved again
    ts4.set_affine(&DVector::zeros(4)).unwrap();
    let t = ts4.solve(&offsets4(), &p, None).unwrap();
    assert_eq!(t.status, SolveStatus::Solved);
}
