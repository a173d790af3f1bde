//! Closed-loop per-step statistics of the horizon solver on the genset-like instance (the same
//! loop as the criterion bench): median / p90 / p99 / max solve time, SQP and IP iterations.
//! `cargo run --release -p rempc-core --example mpc_profile [steps] [case, e.g. tracking/10]`;
//! `REMPC_COSTS=dir` records (first run) or compares (later runs) the per-step costs and targets.
//! CPU time is the thread's own (CLOCK_THREAD_CPUTIME_ID): the machine is shared.

use nalgebra::DVector;
use rempc_core::mpc::{SolveStatus, StageCost, Terminal};

#[path = "../tests/mpc_common/mod.rs"]
mod mpc_common;
use mpc_common::*;

#[repr(C)]
struct Timespec {
    sec: i64,
    nsec: i64,
}
extern "C" {
    fn clock_gettime(clk: i32, ts: *mut Timespec) -> i32;
}

/// On-CPU time of this thread in ns (the machine is shared: wall clock is noisy).
fn cpu_ns() -> u64 {
    let mut ts = Timespec { sec: 0, nsec: 0 };
    // SAFETY: CLOCK_THREAD_CPUTIME_ID (3) writes one timespec into a valid pointer
    unsafe { clock_gettime(3, &mut ts) };
    ts.sec as u64 * 1_000_000_000 + ts.nsec as u64
}

fn main() {
    let steps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let only = std::env::args().nth(2);
    let (a, b) = genset_ab();
    let mut tg = genset_targets();
    // the economic target is not unique (the cost ignores ω_t, x_vgt, ...): to compare plans
    // across versions, keep the targets with the reference costs
    if let Ok(dir) = std::env::var("REMPC_COSTS") {
        let path = format!("{dir}/targets.txt");
        match std::fs::read_to_string(&path) {
            Ok(txt) => {
                let v: Vec<f64> = txt.split_whitespace().map(|x| x.parse().unwrap()).collect();
                for (i, t) in tg.iter_mut().enumerate() {
                    t.1 = DVector::from_column_slice(&v[i * 6..i * 6 + 3]);
                    t.2 = DVector::from_column_slice(&v[i * 6 + 3..i * 6 + 6]);
                }
            }
            Err(_) => {
                let v: Vec<String> = tg
                    .iter()
                    .flat_map(|t| {
                        t.1.iter()
                            .chain(t.2.iter())
                            .map(|x| format!("{x:.17e}"))
                            .collect::<Vec<_>>()
                    })
                    .collect();
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(&path, v.join("\n")).unwrap();
            }
        }
    }
    for (name, n) in [
        ("economic_shifted", 10),
        ("economic_shifted", 16),
        ("tracking", 10),
    ] {
        if let Some(o) = &only {
            if *o != format!("{name}/{n}") {
                continue;
            }
        }
        let stage = if name == "tracking" {
            tracking_cost()
        } else {
            StageCost::EconomicShifted
        };
        let mut s = genset_solver(n, stage, Terminal::SteadyState, true);
        let mut x = DVector::from_vec(vec![2.0, 100.0, 0.5]);
        let mut times = Vec::new();
        let mut cpu = Vec::new();
        let mut costs = Vec::new();
        let (mut sqp, mut ip, mut bad, mut viol) = (0usize, 0usize, 0usize, 0.0f64);
        for k in 0..steps {
            let (p, xt, ut) = &tg[(k / 5) % tg.len()];
            let c0 = cpu_ns();
            let t0 = std::time::Instant::now();
            let sol = s
                .solve(&x, &DVector::from_vec(vec![*p]), xt, ut, false)
                .unwrap();
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            cpu.push((cpu_ns() - c0) as f64 * 1e-6);
            costs.push(sol.cost);
            sqp += sol.iterations;
            ip += sol.qp_iterations;
            viol = viol.max(sol.max_violation);
            if matches!(sol.status, SolveStatus::Solved | SolveStatus::MaxIterations) {
                if sol.status != SolveStatus::Solved {
                    bad += 1;
                }
                x = &a * &x + &b * sol.u.row(0).transpose();
            } else {
                bad += 1;
                s.reset_warm_start();
                x = xt.clone();
            }
        }
        // REMPC_COSTS=dir: write the per-step costs there, or compare with the file already there
        if let Ok(dir) = std::env::var("REMPC_COSTS") {
            let path = format!("{dir}/{name}_{n}.txt");
            match std::fs::read_to_string(&path) {
                Ok(txt) => {
                    let rel: Vec<f64> = txt
                        .split_whitespace()
                        .zip(&costs)
                        .map(|(r, c)| {
                            let r: f64 = r.parse().unwrap();
                            (r - c).abs() / (1.0 + r.abs())
                        })
                        .collect();
                    let worst = rel.iter().cloned().fold(0.0f64, f64::max);
                    let first = rel.iter().position(|&r| r > 1e-6);
                    println!("  worst relative cost difference to {path}: {worst:.2e} (first > 1e-6 at step {first:?}, first 5: {:?})", &rel[..5]);
                }
                Err(_) => {
                    let txt: Vec<String> = costs.iter().map(|c| format!("{c:.17e}")).collect();
                    std::fs::write(&path, txt.join("\n")).unwrap();
                }
            }
        }
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        cpu.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let q = |f: f64| times[((times.len() - 1) as f64 * f).round() as usize];
        let qc = |f: f64| cpu[((cpu.len() - 1) as f64 * f).round() as usize];
        println!(
            "{name}/{n}: wall median {:.3} ms p99 {:.3} | cpu median {:.3} p90 {:.3} p99 {:.3} max {:.3} | SQP/step {:.2} IP/step {:.1} | not solved {bad} | max viol {viol:.1e}",
            q(0.5), q(0.99), qc(0.5), qc(0.9), qc(0.99), qc(1.0),
            sqp as f64 / steps as f64, ip as f64 / steps as f64
        );
    }
}
