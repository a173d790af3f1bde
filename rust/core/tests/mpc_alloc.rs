//! Per-step allocations of the horizon solver once it is built and warm (the default
//! reduced active-set QPs): only the returned plan's three matrices. A counting global
//! allocator (only allocations made on the test's own thread while counting count).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::DVector;
use rempc_core::mpc::{SolveStatus, SqpSettings, StageCost, SteadyTargetSolver, Terminal};

#[path = "mpc_common/mod.rs"]
mod mpc_common;
use mpc_common::*;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, COUNT.with(|c| c.get()))
}

#[test]
fn warm_steps_allocate_only_the_returned_plan() {
    let (a, b) = genset_ab();
    let (c, d, h, off) = genset_cd();
    let mut ts = SteadyTargetSolver::new(
        a.clone(),
        b.clone(),
        c,
        d,
        h,
        genset_cost(),
        SqpSettings::default(),
    )
    .unwrap();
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
