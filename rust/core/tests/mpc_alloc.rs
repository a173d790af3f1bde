//! Per-step allocations of the horizon solver once it is built and warm (the default
//! reduced active-set QPs): only the returned plan's three matrices. A counting global
//! allocator (only allocations made on the test's own thread while counting count).

use nalgebra::DVector;
use rempc_core::mpc::{SolveStatus, StageCost, Terminal};

#[path = "mpc_common/mod.rs"]
mod mpc_common;
use mpc_common::*;

mod alloc_common;
use alloc_common::allocations;

#[test]
fn warm_steps_allocate_only_the_returned_plan() {
    let (a, b) = genset_ab();
    let (_, _, _, off) = genset_cd();
    let mut ts = genset_target_solver();
    let t = ts
        .solve(&off, &DVector::from_vec(vec![35.0]), None)
        .unwrap();
    for stage in [StageCost::EconomicShifted, tracking_cost()] {
        let mut s = genset_solver(10, stage, Terminal::SteadyState, true);
        let p = DVector::from_vec(vec![35.0]);
        let mut x = DVector::from_vec(vec![20.0, 1000.0, 3.0]);
        let mut counts = Vec::new();
        for _ in 0..12 {
            let (sol, n) = allocations(|| s.solve(&x, &p, &t.x, &t.u, false).unwrap());
            assert_eq!(sol.status, SolveStatus::Solved);
            counts.push(n);
            x = &a * &x + &b * sol.u.row(0).transpose();
        }
        // after the first solve (the warm-start buffer), only u, x and y of the solution
        assert!(
            counts[1..].iter().all(|&k| k == 3),
            "allocations per solve: {counts:?}"
        );
    }
}
