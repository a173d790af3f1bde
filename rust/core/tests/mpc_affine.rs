//! The known affine term `c` of `x⁺ = A x + B u + c` (docs/method.md §9): it enters the
//! horizon problem's dynamics and steady terminal, the target, the recovered residual and the
//! certificate; the candidate stays exact (dynamics and terminal steady state) when `c`
//! changes between steps; the observer update of a step from measurements is the filter's.

mod mpc_common;

use mpc_common::*;
use nalgebra::{DMatrix, DVector};
use rempc_core::mpc::{
    DisturbanceTest, Fallback, HorizonStep, Injection, ObserverSpec, StageCost, SteadyObserver,
    StepSpec, Terminal, PLAN_TOL,
};
use rempc_core::nilpotent;

fn spec(feedback: Vec<DMatrix<f64>>) -> StepSpec {
    StepSpec {
        w_test: DisturbanceTest::Nominal,
        feedback,
        x_offset: DVector::zeros(3),
        u_offset: DVector::zeros(3),
        y_offset: DVector::zeros(5),
        n_physical: 3,
        tracking: false,
    }
}

/// Worst `|x_{j+1} − A x_j − B u_j − c|` of a plan and `|(A − I) x_N + B u_{N−1} + c|`.
fn residuals(x: &DMatrix<f64>, u: &DMatrix<f64>, c: &DVector<f64>) -> (f64, f64) {
    let (a, b) = genset_ab();
    let nn = u.nrows();
    let mut dyn_res: f64 = 0.0;
    for j in 0..nn {
        let xj = x.row(j).transpose();
        let uj = u.row(j).transpose();
        let r = x.row(j + 1).transpose() - (&a * xj + &b * uj + c);
        dyn_res = dyn_res.max(r.amax());
    }
    let xn = x.row(nn).transpose();
    let un = u.row(nn - 1).transpose();
    let term = (&a * &xn + &b * un + c - xn).amax();
    (dyn_res, term)
}

fn c_vec(v: [f64; 3]) -> DVector<f64> {
    DVector::from_vec(v.to_vec())
}

#[test]
fn the_affine_term_enters_plan_target_and_residual() {
    let mut solver = genset_solver(8, StageCost::EconomicShifted, Terminal::SteadyState, true);
    let mut target = genset_target_solver();
    let mut step = HorizonStep::new(spec(vec![DMatrix::zeros(3, 3)]), &solver).unwrap();
    let p = DVector::from_vec(vec![40.0]);
    let c = c_vec([-0.4, 30.0, 0.05]);
    let x0 = DVector::zeros(3);
    let o = step
        .step_affine(&mut solver, &mut target, &x0, &p, &c, Injection::default())
        .unwrap();
    assert_eq!(o.fallback, Fallback::None);
    assert!(o.certificate.max() <= PLAN_TOL, "{:?}", o.certificate);
    let (dy, term) = residuals(&o.x, &o.u, &c);
    assert!(dy <= 1e-6 * (1.0 + o.x.amax()) && term <= 1e-6 * (1.0 + o.x.amax()));
    // the target is a steady state of the affine model, not of the plain one
    let (a, b) = genset_ab();
    let r = &a * &o.x_target + &b * &o.u_target + &c - &o.x_target;
    assert!(r.amax() <= 1e-6 * (1.0 + o.x_target.amax()), "{r}");
    let r0 = &a * &o.x_target + &b * &o.u_target - &o.x_target;
    assert!(r0.amax() >= 0.1 * c.amax());
    // the same plan certified against c = 0 fails the dynamics: c really is in the problem
    let kept = solver.affine().clone();
    solver.set_affine(&DVector::zeros(3)).unwrap();
    let cert0 = HorizonStep::certify(&solver, &o.x, &o.u, None);
    assert!(cert0.dynamics > 1e-3 * c.amax() / (1.0 + o.x.amax()));
    solver.set_affine(&kept).unwrap();
    // the next step's residual is x̂ − A x̂_prev − B u_prev − c
    let w_true = c_vec([0.2, -10.0, 0.01]);
    let x1 = DVector::from_fn(3, |i, _| o.x[(1, i)]) + &w_true;
    let o1 = step
        .step_affine(&mut solver, &mut target, &x1, &p, &c, Injection::default())
        .unwrap();
    assert!((o1.w.unwrap() - &w_true).amax() <= 1e-9 * (1.0 + x1.amax()));
    // a wrong-sized or non-finite c is an error
    let bad = DVector::zeros(4);
    assert!(step
        .step_affine(
            &mut solver,
            &mut target,
            &x1,
            &p,
            &bad,
            Injection::default()
        )
        .is_err());
    assert!(solver.set_affine(&c_vec([f64::NAN, 0.0, 0.0])).is_err());
    assert!(target.set_affine(&bad).is_err());
}

#[test]
fn the_candidate_is_exact_under_a_changed_affine_term() {
    let (a, b) = genset_ab();
    let fb = nilpotent::deadbeat(&a, &b).unwrap();
    let mut solver = genset_solver(8, StageCost::EconomicShifted, Terminal::SteadyState, true);
    let mut target = genset_target_solver();
    let mut step = HorizonStep::new(spec(fb.m.clone()), &solver).unwrap();
    let p = DVector::from_vec(vec![40.0]);
    let c1 = c_vec([-0.4, 30.0, 0.05]);
    let c2 = c_vec([-0.1, -20.0, 0.02]);
    let o = step
        .step_affine(
            &mut solver,
            &mut target,
            &DVector::zeros(3),
            &p,
            &c1,
            Injection::default(),
        )
        .unwrap();
    let (dy, term) = residuals(&o.x, &o.u, &c1);
    assert!(dy <= 1e-6 && term <= 1e-6);
    let w = c_vec([0.05, 3.0, 0.0]);
    let x1 = DVector::from_fn(3, |i, _| o.x[(1, i)]) + &w;
    let inject = Injection {
        count: 1,
        status: None,
    };
    let o1 = step
        .step_affine(&mut solver, &mut target, &x1, &p, &c2, inject)
        .unwrap();
    assert_eq!(o1.fallback, Fallback::Candidate);
    // Theorem 1's shifted plan plus M_j w plus (Σ_{i<j} M_i) δ
    let delta = &c2 - &c1;
    let nn = o.u.nrows();
    let mut acc = DVector::zeros(3);
    for j in 0..nn {
        let mut uj: DVector<f64> = o.u.row((j + 1).min(nn - 1)).transpose();
        if j < fb.m.len() {
            uj += &fb.m[j] * &w;
        }
        uj += &acc;
        if j < fb.m.len() {
            acc += &fb.m[j] * &delta;
        }
        let got = o1.u.row(j).transpose();
        assert!((got - uj).amax() <= 1e-9 * (1.0 + o.u.amax()));
    }
    // its predictions under c2 satisfy the dynamics and end in a steady state of c2
    let (dy, term) = residuals(&o1.x, &o1.u, &c2);
    let scale = 1.0 + o1.x.amax();
    assert!(dy <= 1e-9 * scale, "dynamics {dy}");
    assert!(term <= 1e-9 * scale, "terminal {term}");
    // without the δ correction the terminal state would not be steady under c2
    let shifted = DMatrix::from_fn(nn, 3, |j, k| {
        o1.u[(j, k)] - {
            let mut s = DVector::zeros(3);
            for mi in fb.m.iter().take(j.min(fb.m.len())) {
                s += mi * &delta;
            }
            s[k]
        }
    });
    let mut xs = DMatrix::zeros(nn + 1, 3);
    xs.row_mut(0).copy_from(&x1.transpose());
    for j in 0..nn {
        let nx = &a * xs.row(j).transpose() + &b * shifted.row(j).transpose() + &c2;
        xs.row_mut(j + 1).copy_from(&nx.transpose());
    }
    let (_, term_plain) = residuals(&xs, &shifted, &c2);
    assert!(term_plain > 1e3 * term.max(1e-12));
}

#[test]
fn a_step_from_a_measurement_runs_the_filter_update() {
    let (a, b) = genset_ab();
    let mut solver = genset_solver(6, StageCost::EconomicShifted, Terminal::SteadyState, true);
    let mut target = genset_target_solver();
    let mut step = HorizonStep::new(spec(vec![DMatrix::zeros(3, 3)]), &solver).unwrap();
    let p = DVector::from_vec(vec![40.0]);
    // state disturbance model B_d = I, C_d = 0, all states measured; a fixed gain
    let gain = DMatrix::from_fn(6, 3, |i, k| if i % 3 == k { 0.5 } else { 0.0 });
    let obs = SteadyObserver::new(ObserverSpec {
        a: a.clone(),
        b: b.clone(),
        b_d: DMatrix::identity(3, 3),
        c_m: DMatrix::identity(3, 3),
        c_d: DMatrix::zeros(3, 3),
        gain: gain.clone(),
        bound: DVector::from_element(3, 1.0),
        x0: DVector::zeros(3),
        d0: DVector::zeros(3),
    })
    .unwrap();
    assert!(
        step.step_measured(
            &mut solver,
            &mut target,
            &DVector::zeros(3),
            &p,
            Injection::default()
        )
        .is_err(),
        "no observer yet"
    );
    step.set_observer(&solver, obs, DVector::zeros(3)).unwrap();
    let y0 = c_vec([0.2, 0.5, 0.0]);
    let o0 = step
        .step_measured(&mut solver, &mut target, &y0, &p, Injection::default())
        .unwrap();
    let r0 = o0.observer.clone().unwrap();
    // first update only corrects: x̂ = 0 + L_x y0, d̂ = L_d y0
    assert!((&r0.x_hat - &y0 * 0.5).amax() <= 1e-12);
    assert!((&r0.d_hat - &y0 * 0.5).amax() <= 1e-12);
    assert!(r0.innovation_ok);
    let u0 = o0.u.row(0).transpose();
    let y1 = c_vec([5.0, 0.0, 0.0]);
    let o1 = step
        .step_measured(&mut solver, &mut target, &y1, &p, Injection::default())
        .unwrap();
    let r1 = o1.observer.unwrap();
    let prior = &a * &r0.x_hat + &b * &u0 + &r0.d_hat;
    let e = &y1 - &prior;
    assert!((&r1.innovation - &e).amax() <= 1e-9 * (1.0 + e.amax()));
    assert!((&r1.x_hat - (&prior + &e * 0.5)).amax() <= 1e-9 * (1.0 + prior.amax()));
    assert!((&r1.d_hat - (&r0.d_hat + &e * 0.5)).amax() <= 1e-9);
    // the jump is reported, not an error; the step used c = B_d d̂ and the new x̂
    assert!(!r1.innovation_ok);
    assert!((o1.x.row(0).transpose() - &r1.x_hat).amax() <= 1e-12);
    assert_eq!(solver.affine(), &r1.d_hat);
    // bad measurements are errors and leave the estimate as it was
    let before = step.observer().unwrap().x().clone();
    for bad in [DVector::zeros(2), c_vec([f64::NAN, 0.0, 0.0])] {
        assert!(step
            .step_measured(&mut solver, &mut target, &bad, &p, Injection::default())
            .is_err());
    }
    assert_eq!(step.observer().unwrap().x(), &before);
    // an observer on another model is rejected
    let obs2 = SteadyObserver::new(ObserverSpec {
        a: &a * 0.5,
        b,
        b_d: DMatrix::identity(3, 3),
        c_m: DMatrix::identity(3, 3),
        c_d: DMatrix::zeros(3, 3),
        gain,
        bound: DVector::from_element(3, 1.0),
        x0: DVector::zeros(3),
        d0: DVector::zeros(3),
    })
    .unwrap();
    assert!(step.set_observer(&solver, obs2, DVector::zeros(3)).is_err());
}
