//! Step time against the horizon N on the genset instance (CT-TEMPC: the shifted economic
//! cost, steady terminal set, offset cost): the dense reduced active-set QP, the stage-wise
//! (Riccati) one, the default choice between them and clarabel, each in a closed loop with
//! P_ref changing every 5 steps. Prints a table (median and p90 per step, ms; the share of
//! QPs clarabel solved) and the fitted growth exponent from N = 10 to 60.
//!
//! `cargo bench -p rempc-core --bench horizon_scaling [-- STEPS [N ...]]`

use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use rempc_core::mpc::{QpMethod, SolveStatus, SqpSettings, StageCost, Terminal};

#[path = "../tests/mpc_common/mod.rs"]
mod mpc_common;
use mpc_common::*;

/// Median and p90 step time (ms), the share of QPs clarabel solved, and the mean cost.
fn run(
    n: usize,
    method: QpMethod,
    steps: usize,
    tg: &[(f64, DVector<f64>, DVector<f64>)],
) -> (f64, f64, f64, f64) {
    let (a, b) = genset_ab();
    let mut s = genset_solver(n, StageCost::EconomicShifted, Terminal::SteadyState, true);
    s.set_settings(SqpSettings {
        qp_method: method,
        ..SqpSettings::default()
    })
    .unwrap();
    let mut x = DVector::from_vec(vec![2.0, 100.0, 0.5]);
    let mut times = Vec::with_capacity(steps);
    let (mut qps, mut clar, mut cost) = (0usize, 0usize, 0.0);
    for k in 0..steps {
        let (p, xt, ut) = &tg[(k / 5) % tg.len()];
        let t0 = Instant::now();
        let sol = s
            .solve(&x, &DVector::from_vec(vec![*p]), xt, ut, false)
            .unwrap();
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        qps += sol.iterations;
        clar += sol.clarabel_qps;
        cost += sol.cost;
        if matches!(sol.status, SolveStatus::Solved | SolveStatus::MaxIterations) {
            x = &a * &x + &b * sol.u.row(0).transpose();
        } else {
            s.reset_warm_start();
            x = xt.clone();
        }
    }
    times.sort_by(|p, q| p.total_cmp(q));
    let med = times[times.len() / 2];
    let p90 = times[(times.len() * 9) / 10];
    (
        med,
        p90,
        clar as f64 / qps.max(1) as f64,
        cost / steps as f64,
    )
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let steps = args.first().and_then(|s| s.parse().ok()).unwrap_or(60);
    let mut ns: Vec<usize> = args.iter().skip(1).filter_map(|s| s.parse().ok()).collect();
    if ns.is_empty() {
        ns = vec![5, 10, 16, 25, 40, 60];
    }
    let tg = genset_targets();
    let methods = [
        ("dense", QpMethod::Dense),
        ("structured", QpMethod::Structured),
        ("active_set (default)", QpMethod::ActiveSet),
        ("clarabel", QpMethod::Clarabel),
    ];
    println!("CT-TEMPC genset, {steps} closed-loop steps per case, P_ref changing every 5 steps");
    println!("| N | method | median ms | p90 ms | clarabel share of QPs | mean cost |");
    println!("|---|---|---|---|---|---|");
    let mut med = DMatrix::<f64>::zeros(ns.len(), methods.len());
    for (i, &n) in ns.iter().enumerate() {
        for (j, (name, m)) in methods.iter().enumerate() {
            let (md, p90, share, cost) = run(n, *m, steps, &tg);
            med[(i, j)] = md;
            println!(
                "| {n} | {name} | {md:.3} | {p90:.3} | {:.0} % | {cost:.6} |",
                100.0 * share
            );
        }
    }
    let (i10, i60) = (
        ns.iter().position(|&n| n == 10),
        ns.iter().position(|&n| n == 60),
    );
    if let (Some(a), Some(b)) = (i10, i60) {
        for (j, (name, _)) in methods.iter().enumerate() {
            let e = (med[(b, j)] / med[(a, j)]).ln() / 6f64.ln();
            println!("growth N = 10 → 60, {name}: N^{e:.2}");
        }
    }
}
