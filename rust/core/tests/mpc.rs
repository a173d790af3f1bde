//! Certificates for the MPC solver: feasibility of every plan, optimality checked
//! independently (dense KKT for Tracking, first-order checks by feasible perturbations for
//! the economic SQP), infeasibility as a status, warm-start effect.

mod mpc_common;

use mpc_common::*;
use nalgebra::{DMatrix, DVector};
use rempc_core::mpc::{
    MpcSolution, MpcSolver, MpcSpec, QpMethod, SolveStatus, SqpSettings, StageCost,
    SteadyTargetSolver, Terminal,
};

fn target(p_ref: f64) -> (DVector<f64>, DVector<f64>) {
    target_with(p_ref, true)
}

/// The target with or without the tie-break on the flat set of economic minimisers.
fn target_with(p_ref: f64, tie_break: bool) -> (DVector<f64>, DVector<f64>) {
    let mut ts = genset_target_solver();
    ts.set_tie_break(tie_break);
    genset_target_with(&mut ts, p_ref)
}

/// Independent evaluation of the economic(-shifted) objective of a plan.
fn econ_objective(
    sol_x: &DMatrix<f64>,
    sol_u: &DMatrix<f64>,
    p: f64,
    xt: &DVector<f64>,
    ut: &DVector<f64>,
    shifted: bool,
    offset: bool,
) -> f64 {
    let cost = genset_cost();
    let nn = sol_u.nrows();
    let pv = DVector::from_vec(vec![p]);
    let xa = sol_x.row(nn).transpose();
    let ua = sol_u.row(nn - 1).transpose();
    let mut f = 0.0;
    for j in 0..nn {
        let mut z = DVector::zeros(6);
        for k in 0..3 {
            z[k] = sol_x[(j, k)];
            z[3 + k] = sol_u[(j, k)];
        }
        if shifted {
            for k in 0..3 {
                z[k] += xt[k] - xa[k];
                z[3 + k] += ut[k] - ua[k];
            }
        }
        f += cost.value(&z, &pv).unwrap();
    }
    if offset {
        let spec = genset_spec(nn, StageCost::Economic, Terminal::SteadyState, true);
        let oc = spec.offset_cost.unwrap();
        f += (&oc.qv * (&xa - xt)).abs().sum() + (&oc.rv * (&ua - ut)).abs().sum();
    }
    f
}

/// Independent feasibility check of a plan against the genset constraints (untightened box).
fn violation(sol: &MpcSolution, x0: &DVector<f64>, terminal: Terminal, xt: &DVector<f64>) -> f64 {
    let (a, b) = genset_ab();
    let (c, d, h, off) = genset_cd();
    let nn = sol.u.nrows();
    let mut worst: f64 = (sol.x.row(0).transpose() - x0).amax();
    for j in 0..nn {
        let xj = sol.x.row(j).transpose();
        let uj = sol.u.row(j).transpose();
        let xn = sol.x.row(j + 1).transpose();
        worst = worst.max((&xn - &a * &xj - &b * &uj).amax());
        let y = &c * &xj + &d * &uj;
        worst = worst.max((&y - sol.y.row(j).transpose()).amax());
        worst = worst.max((&h * &y - &off).max());
    }
    let xa = sol.x.row(nn).transpose();
    let ua = sol.u.row(nn - 1).transpose();
    match terminal {
        Terminal::Free => {}
        Terminal::Fixed => worst = worst.max((&xa - xt).amax()),
        Terminal::SteadyState => {
            worst = worst.max((&xa - &a * &xa - &b * &ua).amax());
            worst = worst.max((&h * (&c * &xa + &d * &ua) - &off).max());
        }
    }
    worst.max(0.0)
}

#[test]
fn target_is_feasible_and_locally_optimal() {
    let (a, b) = genset_ab();
    let (_, _, _, off) = genset_cd();
    let mut ts = genset_target_solver();
    let p = DVector::from_vec(vec![40.0]);
    let t = ts.solve(&off, &p, None).unwrap();
    assert_eq!(t.status, SolveStatus::Solved);
    assert!((&t.x - &a * &t.x - &b * &t.u).amax() < 1e-7);
    assert!(ts.violation(&t.x, &t.u) < 1e-7);
    // power close to the request (fuel pulls slightly below)
    let power = (OP[0] + t.x[0]) * (200.0 + 330.0 * t.u[0] - 0.3 * t.x[0]) / 1000.0;
    assert!((power - 40.0).abs() < 1.0, "power {power}");
    // the same optimum from another start
    let z0 = DVector::from_vec(vec![0.0; 6]);
    let t2 = ts.solve(&off, &p, Some(&z0)).unwrap();
    assert_eq!(t2.status, SolveStatus::Solved);
    assert!((t2.cost - t.cost).abs() <= 1e-6 * (1.0 + t.cost));
    // empty Z_s: contradictory offsets
    let mut bad = off.clone();
    bad[0] = -20.0; // ω_e ≤ −20 and ω_e ≥ −13
    let t3 = ts.solve(&bad, &p, None).unwrap();
    assert_eq!(t3.status, SolveStatus::Infeasible);
}

#[test]
fn tracking_matches_dense_kkt_without_active_inequalities() {
    // a small plant, huge bounds: only the dynamics and the steady terminal are active
    let a = DMatrix::from_row_slice(2, 2, &[0.9, 0.2, -0.1, 0.8]);
    let b = DMatrix::from_row_slice(2, 1, &[0.5, 1.0]);
    let c = DMatrix::<f64>::identity(2, 2);
    let d = DMatrix::zeros(2, 1);
    let h = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]);
    let q = DMatrix::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
    let r = DMatrix::from_element(1, 1, 0.7);
    let nn = 4;
    let spec = MpcSpec {
        a: a.clone(),
        b: b.clone(),
        c,
        d,
        normals: h,
        horizon: nn,
        stage_cost: StageCost::Tracking {
            q: q.clone(),
            r: r.clone(),
        },
        terminal: Terminal::SteadyState,
        offset_cost: None,
        economic: None,
        soft_penalty: 1e4,
    };
    let mut s = MpcSolver::new(spec, SqpSettings::default()).unwrap();
    s.set_offsets(
        &DMatrix::from_element(nn, 4, 1e3),
        &DVector::from_element(4, 1e3),
    )
    .unwrap();
    let x0 = DVector::from_vec(vec![1.0, -2.0]);
    let sol = s
        .solve(
            &x0,
            &DVector::zeros(0),
            &DVector::zeros(2),
            &DVector::zeros(1),
            false,
        )
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Solved);
    assert_eq!(sol.iterations, 1);
    // dense KKT in w = [u_0..u_{N-1}, x_1..x_N] (n = 2, m = 1)
    let (n, m) = (2usize, 1usize);
    let nw = nn * (n + m);
    let ui = |j: usize| j * m;
    let xi = |j: usize| nn * m + (j - 1) * n; // j ≥ 1
    let mut pm = DMatrix::<f64>::zeros(nw, nw);
    let mut qv = DVector::<f64>::zeros(nw);
    // Σ_j ‖x_j − x_N‖²_Q + ‖u_j − u_{N−1}‖²_R via selection matrices
    for j in 0..nn {
        let mut sx = DMatrix::<f64>::zeros(n, nw);
        let mut cx = DVector::<f64>::zeros(n);
        if j == 0 {
            cx.copy_from(&x0);
        } else {
            sx.view_mut((0, xi(j)), (n, n))
                .copy_from(&DMatrix::identity(n, n));
        }
        let mut t = sx.view((0, xi(nn)), (n, n)).clone_owned();
        t -= DMatrix::identity(n, n);
        sx.view_mut((0, xi(nn)), (n, n)).copy_from(&t);
        pm += 2.0 * sx.transpose() * &q * &sx;
        qv += 2.0 * sx.transpose() * &q * &cx;
        let mut su = DMatrix::<f64>::zeros(m, nw);
        su[(0, ui(j))] += 1.0;
        su[(0, ui(nn - 1))] -= 1.0;
        pm += 2.0 * su.transpose() * &r * &su;
    }
    let neq = nn * n + n;
    let mut ae = DMatrix::<f64>::zeros(neq, nw);
    let mut be = DVector::<f64>::zeros(neq);
    for j in 0..nn {
        let r0 = j * n;
        ae.view_mut((r0, xi(j + 1)), (n, n))
            .copy_from(&DMatrix::identity(n, n));
        ae.view_mut((r0, ui(j)), (n, m)).copy_from(&(-&b));
        if j == 0 {
            be.rows_mut(0, n).copy_from(&(&a * &x0));
        } else {
            ae.view_mut((r0, xi(j)), (n, n)).copy_from(&(-&a));
        }
    }
    ae.view_mut((nn * n, xi(nn)), (n, n))
        .copy_from(&(&a - DMatrix::identity(n, n)));
    ae.view_mut((nn * n, ui(nn - 1)), (n, m)).copy_from(&b);
    let mut kkt = DMatrix::<f64>::zeros(nw + neq, nw + neq);
    kkt.view_mut((0, 0), (nw, nw)).copy_from(&pm);
    kkt.view_mut((0, nw), (nw, neq)).copy_from(&ae.transpose());
    kkt.view_mut((nw, 0), (neq, nw)).copy_from(&ae);
    let mut rhs = DVector::<f64>::zeros(nw + neq);
    rhs.rows_mut(0, nw).copy_from(&(-&qv));
    rhs.rows_mut(nw, neq).copy_from(&be);
    let w = kkt.lu().solve(&rhs).expect("KKT regular");
    for j in 0..nn {
        assert!(
            (sol.u[(j, 0)] - w[ui(j)]).abs() < 1e-6,
            "u_{j}: {} vs {}",
            sol.u[(j, 0)],
            w[ui(j)]
        );
        for k in 0..n {
            assert!((sol.x[(j + 1, k)] - w[xi(j + 1) + k]).abs() < 1e-6);
        }
    }
    // the constant of stage 0 is x0ᵀQx0 (its x_N part is in pm and qv)
    let w = w.rows(0, nw).clone_owned();
    let f_kkt = 0.5 * w.dot(&(&pm * &w)) + qv.dot(&w) + x0.dot(&(&q * &x0));
    assert!(
        (sol.cost - f_kkt).abs() < 1e-6 * (1.0 + f_kkt.abs()),
        "{} vs {}",
        sol.cost,
        f_kkt
    );
    assert!(sol.max_violation < 1e-7);
}

fn check_econ(terminal: Terminal, shifted: bool, horizon: usize) {
    let (xt, ut) = target(35.0);
    let stage = if shifted {
        StageCost::EconomicShifted
    } else {
        StageCost::Economic
    };
    let mut s = genset_solver(horizon, stage, terminal, shifted);
    let x0 = DVector::from_vec(vec![5.0, 300.0, 1.0]);
    let p = 38.0;
    let sol = s
        .solve(&x0, &DVector::from_vec(vec![p]), &xt, &ut, false)
        .unwrap();
    assert_eq!(
        sol.status,
        SolveStatus::Solved,
        "{terminal:?} shifted={shifted}"
    );
    let viol = violation(&sol, &x0, terminal, &xt);
    assert!(viol < 1e-6, "violation {viol}");
    assert!(sol.max_violation < 1e-6);
    assert!((sol.max_violation - viol).abs() < 1e-6);
    let f = econ_objective(&sol.x, &sol.u, p, &xt, &ut, shifted, shifted);
    assert!(
        (f - sol.cost).abs() <= 1e-9 * (1.0 + f),
        "{f} vs {}",
        sol.cost
    );
    // first-order check: moving towards other feasible plans never decreases the cost
    let mut others = Vec::new();
    for p_other in [25.0, 32.0, 45.0, 52.0] {
        let mut s2 = genset_solver(horizon, StageCost::Economic, terminal, false);
        let o = s2
            .solve(&x0, &DVector::from_vec(vec![p_other]), &xt, &ut, false)
            .unwrap();
        assert_eq!(o.status, SolveStatus::Solved);
        others.push(o);
    }
    for o in &others {
        for eps in [1e-3, 1e-2, 1e-1] {
            let xm = &sol.x + (&o.x - &sol.x) * eps;
            let um = &sol.u + (&o.u - &sol.u) * eps;
            let fm = econ_objective(&xm, &um, p, &xt, &ut, shifted, shifted);
            assert!(fm >= f - 1e-7 * (1.0 + f), "eps {eps}: {fm} < {f}");
        }
    }
    // the same optimum from a cold start and from a warm start at the same state
    s.reset_warm_start();
    let cold = s
        .solve(&x0, &DVector::from_vec(vec![p]), &xt, &ut, false)
        .unwrap();
    assert!((cold.cost - sol.cost).abs() <= 1e-7 * (1.0 + f));
}

#[test]
fn economic_free_terminal_is_feasible_and_stationary() {
    check_econ(Terminal::Free, false, 10);
}

#[test]
fn economic_shifted_steady_terminal_is_feasible_and_stationary() {
    check_econ(Terminal::SteadyState, true, 10);
}

#[test]
fn economic_fixed_terminal_is_feasible_and_stationary() {
    check_econ(Terminal::Fixed, false, 10);
}

#[test]
fn tracking_genset_plan_is_feasible() {
    let (xt, ut) = target(30.0);
    let mut s = genset_solver(10, tracking_cost(), Terminal::SteadyState, true);
    let x0 = DVector::from_vec(vec![-5.0, -400.0, 2.0]);
    let sol = s
        .solve(&x0, &DVector::from_vec(vec![30.0]), &xt, &ut, false)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Solved);
    assert!(violation(&sol, &x0, Terminal::SteadyState, &xt) < 1e-6);
}

#[test]
fn infeasible_problems_are_statuses() {
    let (xt, ut) = target(30.0);
    let mut s = genset_solver(10, StageCost::EconomicShifted, Terminal::SteadyState, true);
    let (_, _, _, off) = genset_cd();
    let mut bad = DMatrix::from_fn(10, off.len(), |_, i| off[i]);
    bad[(4, 0)] = -20.0; // ω_e ≤ −20 at stage 4, but ω_e ≥ −13
    s.set_offsets(&bad, &off).unwrap();
    let x0 = DVector::zeros(3);
    let sol = s
        .solve(&x0, &DVector::from_vec(vec![30.0]), &xt, &ut, false)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Infeasible);
}

#[test]
fn fixed_terminal_unreachable_is_infeasible() {
    // from the lower speed bound to a far target in one step is impossible with bounded inputs
    let (xt, ut) = target(55.0);
    let mut s = genset_solver(1, StageCost::Economic, Terminal::Fixed, false);
    let x0 = DVector::from_vec(vec![-12.0, -4000.0, -9.0]);
    let sol = s
        .solve(&x0, &DVector::from_vec(vec![55.0]), &xt, &ut, false)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Infeasible);
}

#[test]
fn soft_mode_recovers_from_a_state_outside_y() {
    let (xt, ut) = target(30.0);
    let mut s = genset_solver(10, StageCost::EconomicShifted, Terminal::SteadyState, true);
    // ω_e far below its lower bound: stage 0 output constraint cannot hold
    let x0 = DVector::from_vec(vec![-20.0, 0.0, 0.0]);
    let p = DVector::from_vec(vec![30.0]);
    let hard = s.solve(&x0, &p, &xt, &ut, false).unwrap();
    assert_eq!(hard.status, SolveStatus::Infeasible);
    let soft = s.solve(&x0, &p, &xt, &ut, true).unwrap();
    assert_eq!(soft.status, SolveStatus::Solved);
    assert!(soft.soft_slack > 1.0);
    assert!(soft.max_violation >= 7.0 - 1e-6); // the stage-0 violation is reported
                                               // dynamics and terminal steady state still hold exactly
    let (a, b) = genset_ab();
    for j in 0..10 {
        let r = soft.x.row(j + 1).transpose()
            - &a * soft.x.row(j).transpose()
            - &b * soft.u.row(j).transpose();
        assert!(r.amax() < 1e-6);
    }
}

#[test]
fn warm_start_reduces_iterations() {
    let (a, b) = genset_ab();
    // SQP iterations are 2 per step either way after the first (one accepted QP step from the
    // start, one that confirms stationarity); the warm start cuts the interior-point work
    let run = |warm: bool| -> (usize, usize) {
        let mut s = genset_solver(10, StageCost::EconomicShifted, Terminal::SteadyState, true);
        s.set_settings(SqpSettings {
            warm_start: warm,
            ..SqpSettings::default()
        })
        .unwrap();
        // the instance this test was designed on: the untied target (ω_t ≈ 1e3 away from the
        // operating point); with the tied target the cold start (the target repeated) is
        // itself close and warm and cold do about the same work
        let (xt, ut) = target_with(35.0, false);
        let mut x = DVector::from_vec(vec![40.0, 2000.0, 5.0]);
        let (mut total, mut qp) = (0, 0);
        for _ in 0..6 {
            let sol = s
                .solve(&x, &DVector::from_vec(vec![35.0]), &xt, &ut, false)
                .unwrap();
            assert_eq!(sol.status, SolveStatus::Solved);
            total += sol.iterations;
            qp += sol.qp_iterations;
            x = &a * &x + &b * sol.u.row(0).transpose();
        }
        (total, qp)
    };
    let cold = run(false);
    let warm = run(true);
    assert!(
        warm.0 <= cold.0 && warm.1 < cold.1,
        "warm {warm:?} vs cold {cold:?}"
    );
}

#[test]
fn certified_stop_reaches_the_tight_optimum() {
    // The SQP stops without a confirming QP when the true gradient at the new point matches
    // the QP model's prediction (the QP's multipliers then certify KKT of the real problem).
    // Cross-check every closed-loop step against a far tighter cold solve.
    let (a, b) = genset_ab();
    let (xt, ut) = target(35.0);
    let mut s = genset_solver(10, StageCost::EconomicShifted, Terminal::SteadyState, true);
    let mut tight = genset_solver(10, StageCost::EconomicShifted, Terminal::SteadyState, true);
    tight
        .set_settings(SqpSettings {
            tol: 1e-13,
            qp_tol: 1e-11,
            max_iter: 200,
            warm_start: false,
            ..SqpSettings::default()
        })
        .unwrap();
    let mut x = DVector::from_vec(vec![40.0, 2000.0, 5.0]);
    let p = DVector::from_vec(vec![35.0]);
    for k in 0..6 {
        let sol = s.solve(&x, &p, &xt, &ut, false).unwrap();
        let refs = tight.solve(&x, &p, &xt, &ut, false).unwrap();
        assert_eq!(sol.status, SolveStatus::Solved, "step {k}");
        assert!(refs.iterations >= sol.iterations, "step {k}");
        assert!(sol.max_violation < 1e-6, "step {k}");
        assert!(
            (sol.cost - refs.cost).abs() <= 1e-7 * (1.0 + refs.cost.abs()),
            "step {k}: {} vs tight {}",
            sol.cost,
            refs.cost
        );
        x = &a * &x + &b * sol.u.row(0).transpose();
    }
}

#[test]
fn target_tie_break_is_unique_and_keeps_the_economic_cost() {
    let (a, b) = genset_ab();
    let (c, d, h, off) = genset_cd();
    let new = || {
        SteadyTargetSolver::new(
            a.clone(),
            b.clone(),
            c.clone(),
            d.clone(),
            h.clone(),
            genset_cost(),
            SqpSettings::default(),
        )
        .unwrap()
    };
    let mut tied = new();
    let mut untied = new();
    untied.set_tie_break(false);
    let cost = genset_cost();
    // each variable's range in Y^s (box rows ω_e, ω_t, then t_δ, τ, u_vgt; x_vgt = u_vgt)
    let r = |i: usize| off[i] + off[5 + i];
    let range = [r(0), r(1), r(4), r(2), r(3), r(4)];
    let mut spread_untied: f64 = 0.0;
    for p_ref in [30.0, 38.0, 45.0] {
        let p = DVector::from_vec(vec![p_ref]);
        // different starts land on different points of the flat set without the tie-break
        let starts = [
            None,
            Some(DVector::from_vec(vec![0.0; 6])),
            Some(DVector::from_vec(vec![3.0, 400.0, 2.0, 0.05, 0.3, 1.0])),
            Some(DVector::from_vec(vec![
                -3.0, -500.0, -1.0, -0.05, -0.2, -1.0,
            ])),
        ];
        let base = untied.solve(&off, &p, None).unwrap();
        assert_eq!(base.status, SolveStatus::Solved);
        let mut first: Option<DVector<f64>> = None;
        let base_z = DVector::from_iterator(6, base.x.iter().chain(base.u.iter()).copied());
        for z0 in &starts {
            let t = tied.solve(&off, &p, z0.as_ref()).unwrap();
            assert_eq!(t.status, SolveStatus::Solved);
            // feasible
            assert!((&t.x - &a * &t.x - &b * &t.u).amax() < 1e-7);
            assert!(tied.violation(&t.x, &t.u) < 1e-7);
            // the economic cost of the untied optimum (independently evaluated)
            let z = DVector::from_iterator(6, t.x.iter().chain(t.u.iter()).copied());
            let f = cost.value(&z, &p).unwrap();
            assert!((f - t.cost).abs() <= 1e-12 * (1.0 + f));
            assert!(
                (f - base.cost).abs() <= 1e-8 * (1.0 + base.cost.abs()),
                "p {p_ref}: tied {f} vs untied {}",
                base.cost
            );
            // unique: the same point from every start, to the economic problem's own
            // accuracy (its optimum is flat in ω_e: a 1e-3 rad/s move changes l by ~1e-11),
            // relative to each variable's range in Y^s; without the tie-break ω_t alone moves
            // by hundreds of rad/s across these starts
            let zu = untied.solve(&off, &p, z0.as_ref()).unwrap();
            let zu = DVector::from_iterator(6, zu.x.iter().chain(zu.u.iter()).copied());
            match &first {
                None => first = Some(z),
                Some(z1) => {
                    for k in 0..6 {
                        assert!(
                            (z[k] - z1[k]).abs() <= 1e-4 * range[k],
                            "p {p_ref}: component {k}: {} vs {}",
                            z[k],
                            z1[k]
                        );
                    }
                }
            }
            spread_untied = spread_untied.max((zu[1] - base_z[1]).abs() / range[1]);
        }
    }
    // the flat set is real: the untied targets do move (else this test shows nothing)
    assert!(spread_untied > 1e-2, "untied spread {spread_untied}");
}

#[test]
fn active_set_and_clarabel_reach_the_same_optimum() {
    // The reduced dense active-set QP (the default) and clarabel's interior point on the
    // sparse problem solve the same QPs: over a closed loop of every controller type, the
    // plans' costs agree to the SQP tolerance and both are feasible.
    let (a, b) = genset_ab();
    let (xt, ut) = target(35.0);
    let cases = [
        (StageCost::EconomicShifted, Terminal::SteadyState, true),
        (StageCost::Economic, Terminal::Free, false),
        (StageCost::Economic, Terminal::Fixed, false),
        (tracking_cost(), Terminal::SteadyState, true),
    ];
    for (stage, terminal, offset) in cases {
        let mut fast = genset_solver(10, stage.clone(), terminal, offset);
        let mut ipm = genset_solver(10, stage.clone(), terminal, offset);
        ipm.set_settings(SqpSettings {
            qp_method: QpMethod::Clarabel,
            ..SqpSettings::default()
        })
        .unwrap();
        let mut x = DVector::from_vec(vec![30.0, 1500.0, 4.0]);
        for (k, p) in [35.0, 35.0, 42.0, 42.0, 30.0, 30.0, 38.0, 38.0]
            .iter()
            .enumerate()
        {
            let p = DVector::from_vec(vec![*p]);
            let s1 = fast.solve(&x, &p, &xt, &ut, false).unwrap();
            let s2 = ipm.solve(&x, &p, &xt, &ut, false).unwrap();
            assert_eq!(
                s1.status,
                SolveStatus::Solved,
                "{terminal:?} step {k}: {s1:?}"
            );
            assert_eq!(s2.status, SolveStatus::Solved, "{terminal:?} step {k}");
            assert!(s1.max_violation < 1e-6, "{terminal:?} step {k}");
            assert!(
                (s1.cost - s2.cost).abs() <= 1e-7 * (1.0 + s2.cost.abs()),
                "{terminal:?} step {k}: active set {} vs clarabel {}",
                s1.cost,
                s2.cost
            );
            x = &a * &x + &b * s1.u.row(0).transpose();
        }
    }
}
