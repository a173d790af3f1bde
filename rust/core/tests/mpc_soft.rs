//! The soft horizon problem on the active-set path (its slacks eliminated, the relaxed rows
//! exact penalties of the hard problem's reduced QP): no QP left to clarabel, the same plan
//! as clarabel's on steps where the hard problem is infeasible, and the hard problem's plan
//! wherever that one is feasible, on every controller kind.

mod mpc_common;

use mpc_common::*;
use nalgebra::{DMatrix, DVector};
use rempc_core::mpc::{
    MpcSolution, MpcSolver, QpMethod, SolveStatus, SqpSettings, StageCost, Terminal,
};

fn solver(
    horizon: usize,
    cost: StageCost,
    terminal: Terminal,
    offset: bool,
    method: QpMethod,
    tol: f64,
) -> MpcSolver {
    let mut s = genset_solver(horizon, cost, terminal, offset);
    s.set_settings(SqpSettings {
        qp_method: method,
        tol,
        max_iter: 200,
        ..SqpSettings::default()
    })
    .unwrap();
    s
}

fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax()
}

/// The soft problem's penalty in `genset_spec`.
const RHO: f64 = 1e4;

/// States of the genset around the operating point, some outside Y (ω_e below −13).
fn states() -> Vec<DVector<f64>> {
    vec![
        DVector::from_vec(vec![-20.0, 0.0, 0.0]),
        DVector::from_vec(vec![-16.0, 2000.0, 3.0]),
        DVector::from_vec(vec![-14.5, -1500.0, -2.0]),
        DVector::from_vec(vec![-2.0, -300.0, 0.5]),
    ]
}

#[test]
fn soft_steps_stay_on_the_active_set_path_and_match_clarabel() {
    let p = DVector::from_vec(vec![30.0]);
    let (xt, ut) = genset_target(30.0);
    let mut soft_steps = 0;
    for (name, cost, terminal, offset, _) in controller_kinds() {
        let mut fast = solver(
            10,
            cost.clone(),
            terminal,
            offset,
            QpMethod::ActiveSet,
            1e-10,
        );
        let mut ipm = solver(10, cost, terminal, offset, QpMethod::Clarabel, 1e-10);
        for x0 in states() {
            let hard = fast.solve(&x0, &p, &xt, &ut, false).unwrap();
            let a = fast.solve(&x0, &p, &xt, &ut, true).unwrap();
            let b = ipm.solve(&x0, &p, &xt, &ut, true).unwrap();
            let what = format!("{name} {:?}", x0.as_slice());
            assert_eq!(a.status, SolveStatus::Solved, "{what}: {a:?}");
            assert_eq!(b.status, SolveStatus::Solved, "{what}: {b:?}");
            assert_eq!(a.clarabel_qps, 0, "{what}: a soft QP left the fast path");
            if hard.status == SolveStatus::Infeasible {
                soft_steps += 1;
                assert!(a.soft_slack > 0.0, "{what}: the hard problem is infeasible");
            }
            // clarabel's interior point stops at its tolerance: its relaxed rows are
            // violated beyond their slacks by ~1e-9 relative to the rows' terms (ω_e ~ 1e3),
            // which ρ = 1e4 turns into up to ~1e-6 of objective in its favour. The exact
            // answer is never dearer than clarabel's beyond that, and they agree to 1e-6
            // (the penalised QP itself to 1e-8: tests/qp_penalty.rs)
            let unpaid = RHO * (a.soft_slack - b.soft_slack).max(0.0);
            assert!(
                a.cost <= b.cost + unpaid + 1e-9 * (1.0 + b.cost.abs()),
                "{what}: cost {} vs clarabel {} (slacks {} vs {})",
                a.cost,
                b.cost,
                a.soft_slack,
                b.soft_slack
            );
            let gap = (a.cost - b.cost).abs() - RHO * (a.soft_slack - b.soft_slack).abs();
            assert!(
                gap <= 1e-6 * (1.0 + b.cost.abs()),
                "{what}: cost {} vs clarabel {}",
                a.cost,
                b.cost
            );
            let slack_rel = (a.soft_slack - b.soft_slack).abs() / (1.0 + b.soft_slack);
            assert!(
                slack_rel <= 1e-6,
                "{what}: slack {} vs {}",
                a.soft_slack,
                b.soft_slack
            );
        }
    }
    assert!(
        soft_steps >= 10,
        "only {soft_steps} steps with an infeasible hard problem"
    );
}

/// Where the hard problem is feasible, the soft one (penalty 1e4) has the same optimum: the
/// exact penalty is above every multiplier of the hard problem.
fn assert_same_plan(what: &str, hard: &MpcSolution, soft: &MpcSolution, unique: bool) {
    assert_eq!(soft.status, SolveStatus::Solved, "{what}: {soft:?}");
    assert_eq!(soft.clarabel_qps, 0, "{what}: a soft QP left the fast path");
    assert!(soft.soft_slack <= 1e-9, "{what}: slack {}", soft.soft_slack);
    let rel = (hard.cost - soft.cost).abs() / (1.0 + hard.cost.abs());
    assert!(rel <= 1e-9, "{what}: cost {} vs {}", hard.cost, soft.cost);
    if unique {
        let scale = 1.0 + hard.u.amax();
        assert!(max_abs_diff(&hard.u, &soft.u) <= 1e-9 * scale, "{what}");
        assert!(max_abs_diff(&hard.x, &soft.x) <= 1e-9 * (1.0 + hard.x.amax()));
    }
}

#[test]
fn soft_and_hard_give_the_same_plan_where_the_hard_problem_is_feasible() {
    // along a closed loop with request changes, each problem solved from the same start (a
    // fresh solver: the economic costs are non-convex and blind to some directions, so two
    // SQPs from different warm starts may stop at different points of a flat optimal set or
    // in different local minima); CT-TMPC's unique plan also warm-started
    let (a, b) = genset_ab();
    for (name, cost, terminal, offset, unique) in controller_kinds() {
        let fresh = || {
            solver(
                10,
                cost.clone(),
                terminal,
                offset,
                QpMethod::ActiveSet,
                1e-11,
            )
        };
        let mut warm = fresh();
        let mut x = DVector::from_vec(vec![-2.0, -300.0, 0.5]);
        let mut compared = 0;
        for (k, p_ref) in [30.0, 30.0, 34.0, 38.0, 38.0, 31.0].into_iter().enumerate() {
            let (xt, ut) = genset_target(p_ref);
            let p = DVector::from_vec(vec![p_ref]);
            let hard = fresh().solve(&x, &p, &xt, &ut, false).unwrap();
            let soft = fresh().solve(&x, &p, &xt, &ut, true).unwrap();
            if hard.status == SolveStatus::Solved {
                compared += 1;
                let what = format!("{name} step {k}");
                assert_same_plan(&what, &hard, &soft, unique);
                if unique {
                    let wh = warm.solve(&x, &p, &xt, &ut, false).unwrap();
                    let ws = warm.solve(&x, &p, &xt, &ut, true).unwrap();
                    assert_same_plan(&format!("{what} (warm)"), &wh, &ws, true);
                }
            }
            x = &a * &x + &b * hard.u.row(0).transpose();
        }
        assert!(compared >= 4, "{name}: only {compared} feasible steps");
    }
}
