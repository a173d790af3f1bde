//! `DenseQp::solve`, `resolve` and their warm-start variants allocate nothing once the workspace exists (a counting
//! global allocator; only allocations made on the test's own thread while counting count).

use nalgebra::DMatrix;
use rempc_core::qp::{DenseQp, QpStatus};

mod alloc_common;
use alloc_common::allocations;

#[test]
fn solve_and_resolve_allocate_nothing() {
    // deterministic data: a dense SPD H, rows through a known feasible point
    let (n, n_eq, n_in) = (30, 4, 90);
    let m = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 13) % 17) as f64 / 17.0 - 0.5);
    let h = m.transpose() * &m + DMatrix::identity(n, n) * 0.1;
    let f: Vec<f64> = (0..n).map(|i| 5.0 * ((i * 37 % 11) as f64 - 5.0)).collect();
    let a_eq = DMatrix::from_fn(n_eq, n, |i, j| (((i + 1) * (j + 3)) % 7) as f64 - 3.0);
    let a_in = DMatrix::from_fn(n_in, n, |i, j| ((i * 5 + j * 11) % 13) as f64 / 6.5 - 1.0);
    let b_eq = vec![0.0; n_eq];
    let b_in: Vec<f64> = (0..n_in).map(|i| (i % 3) as f64 * 0.3).collect();
    let mut qp = DenseQp::new(n, n_eq, n_in);
    // the counter sees allocations
    let (v, count) = allocations(|| vec![1.0f64; 8]);
    assert_eq!((v.len(), count), (8, 1));
    let (st, count) = allocations(|| qp.solve(&h, &f, &a_eq, &b_eq, &a_in, &b_in, 500));
    assert_eq!(st.unwrap(), QpStatus::Solved);
    assert!(qp.active().len() > 3, "{:?}", qp.active());
    assert!(qp.iterations() > 3);
    assert_eq!(count, 0, "solve allocated");
    let (st, count) = allocations(|| qp.resolve(&f, &a_eq, &b_eq, &a_in, &b_in, 500));
    assert_eq!(st.unwrap(), QpStatus::Solved);
    assert_eq!(count, 0, "resolve allocated");
    // warm starts: from the optimal active set, from a perturbed guess (skipped, dependent
    // and dropped rows) and after a change of b
    let guess: Vec<usize> = qp.active().to_vec();
    let mut rough: Vec<usize> = guess.iter().skip(1).copied().collect();
    rough.extend([0, 1, 2, 3, n_in, guess[1]]);
    rough.extend(0..n_in);
    let (st, count) =
        allocations(|| qp.solve_warm(&h, &f, &a_eq, &b_eq, &a_in, &b_in, &guess, 500));
    assert_eq!(st.unwrap(), QpStatus::Solved);
    assert_eq!(qp.iterations(), 0);
    assert_eq!(count, 0, "solve_warm allocated");
    let (st, count) = allocations(|| qp.resolve_warm(&f, &a_eq, &b_eq, &a_in, &b_in, &rough, 500));
    assert_eq!(st.unwrap(), QpStatus::Solved);
    assert!(qp.warm_dropped() > 0);
    assert_eq!(count, 0, "resolve_warm allocated");
    let looser: Vec<f64> = b_in.iter().map(|v| v + 1e-3).collect();
    let (st, count) =
        allocations(|| qp.resolve_warm(&f, &a_eq, &b_eq, &a_in, &looser, &guess, 500));
    assert_eq!(st.unwrap(), QpStatus::Solved);
    assert_eq!(count, 0, "resolve_warm allocated");
    // infeasible and non-convex outcomes allocate nothing either
    let mut bad = b_in.clone();
    bad[0] = -1e3;
    bad[1] = -1e3;
    let (_, count) = allocations(|| qp.resolve(&f, &a_eq, &b_eq, &a_in, &bad, 500));
    assert_eq!(count, 0);
    let (_, count) = allocations(|| qp.resolve_warm(&f, &a_eq, &b_eq, &a_in, &bad, &guess, 500));
    assert_eq!(count, 0);
    let neg = -&h;
    let (st, count) = allocations(|| qp.solve(&neg, &f, &a_eq, &b_eq, &a_in, &b_in, 500));
    assert_eq!(st.unwrap(), QpStatus::NotConvex);
    assert_eq!(count, 0);
}
