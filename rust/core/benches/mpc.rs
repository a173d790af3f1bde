//! Per-step solve time of the horizon problem on the genset-like instance, warm started over a
//! sequence of steps with a changing P_ref (the closed loop runs on the controller's own model).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::DVector;
use rempc_core::mpc::{SolveStatus, StageCost, Terminal};

#[path = "../tests/mpc_common/mod.rs"]
mod mpc_common;
use mpc_common::*;

fn bench(c: &mut Criterion) {
    let tg = genset_targets();
    let (a, b) = genset_ab();
    let mut group = c.benchmark_group("mpc_step");
    let cases: [(&str, usize); 3] = [
        ("economic_shifted", 10),
        ("economic_shifted", 16),
        ("tracking", 10),
    ];
    for (name, n) in cases {
        let stage = if name == "tracking" {
            tracking_cost()
        } else {
            StageCost::EconomicShifted
        };
        let mut s = genset_solver(n, stage, Terminal::SteadyState, true);
        let mut x = DVector::from_vec(vec![2.0, 100.0, 0.5]);
        let mut k = 0usize;
        group.bench_function(BenchmarkId::new(name, n), |bch| {
            bch.iter(|| {
                // P_ref changes every 5 steps; the plant follows the first input
                let (p, xt, ut) = &tg[(k / 5) % tg.len()];
                let sol = s
                    .solve(&x, &DVector::from_vec(vec![*p]), xt, ut, false)
                    .unwrap();
                if matches!(sol.status, SolveStatus::Solved | SolveStatus::MaxIterations) {
                    x = &a * &x + &b * sol.u.row(0).transpose();
                } else {
                    s.reset_warm_start();
                    x = xt.clone();
                }
                k += 1;
                sol.iterations
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
