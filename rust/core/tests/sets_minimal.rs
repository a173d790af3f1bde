//! Redundancy removal: same rows as a brute-force LP check, row-order independent,
//! correct at large offsets, duplicates, empty and unbounded sets.

mod sets_util;

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rempc_core::lp::{maximize, LpOutcome};
use rempc_core::sets::Polytope;
use sets_util::*;

/// Reference: row i is irredundant iff max H_i x over all other rows > h_i (+ tol),
/// decided with the public LP (independent of the pre-filters).
fn brute_force(p: &Polytope) -> Vec<usize> {
    let m = p.n_facets();
    let n = p.dim();
    let mut keep = vec![];
    for i in 0..m {
        let others: Vec<usize> = (0..m).filter(|&k| k != i).collect();
        let h = DMatrix::from_fn(others.len(), n, |r, j| p.normals()[(others[r], j)]);
        let b = DVector::from_fn(others.len(), |r, _| p.offsets()[others[r]]);
        let c = p.normals().row(i).transpose();
        let irredundant = match maximize(&h, &b, &c).unwrap() {
            LpOutcome::Unbounded { .. } => true,
            LpOutcome::Optimal { value, .. } => {
                value > p.offsets()[i] + 1e-7 * p.offsets()[i].abs().max(1.0)
            }
            LpOutcome::Infeasible { .. } => panic!("non-empty by construction"),
        };
        if irredundant {
            keep.push(i);
        }
    }
    keep
}

#[test]
fn minimal_matches_brute_force_on_random_polytopes() {
    for (n, m) in [(2, 15), (3, 40), (4, 60), (6, 80)] {
        for seed in 0..4 {
            let p = random_polytope(n, m, 1000 * n as u64 + seed);
            let got = p.minimal_indices().unwrap();
            assert_eq!(got, brute_force(&p), "n {n} m {m} seed {seed}");
        }
    }
}

#[test]
fn minimal_keeps_the_set_sampled_both_ways() {
    let mut rng = Rng(5);
    for n in [2, 3, 5] {
        let p = random_polytope(n, 10 * n, 77 + n as u64);
        let q = p.minimal().unwrap();
        let pts = samples(&mut rng, &vec![-1.5; n], &vec![1.5; n], 2000);
        assert_eq!(
            p.contains(&pts, Some(0.0)).unwrap(),
            q.contains(&pts, Some(0.0)).unwrap()
        );
        assert!(q.contains_set(&p).unwrap() && p.contains_set(&q).unwrap());
    }
}

#[test]
fn minimal_is_row_order_independent() {
    for (n, m) in [(3, 60), (6, 100)] {
        let p = random_polytope(n, m, 42 + n as u64);
        let keep = p.minimal_indices().unwrap();
        let mut rng = Rng(9);
        for _ in 0..4 {
            // random permutation
            let mut perm: Vec<usize> = (0..m).collect();
            for i in (1..m).rev() {
                perm.swap(i, rng.index(i + 1));
            }
            let h = DMatrix::from_fn(m, n, |r, j| p.normals()[(perm[r], j)]);
            let b = DVector::from_fn(m, |r, _| p.offsets()[perm[r]]);
            let q = Polytope::new(h, b).unwrap();
            let mut mapped: Vec<usize> = q
                .minimal_indices()
                .unwrap()
                .iter()
                .map(|&r| perm[r])
                .collect();
            mapped.sort();
            assert_eq!(mapped, keep);
        }
    }
}

#[test]
fn minimal_correct_at_large_offsets() {
    // the same polytope translated far away keeps exactly the same rows
    let p = random_polytope(3, 50, 8);
    let keep = p.minimal_indices().unwrap();
    for shift in [1e3, 1e5] {
        let t = p.translate(&DVector::from_element(3, shift)).unwrap();
        assert_eq!(t.minimal_indices().unwrap(), keep, "shift {shift}");
    }
}

#[test]
fn duplicates_and_parallel_rows() {
    // x ≤ 1 three times (scaled), x ≤ 2 (parallel, redundant), box otherwise
    let h = dmatrix![1.0, 0.0; 2.0, 0.0; -1.0, 0.0; 0.0, 1.0; 0.0, -1.0; 3.0, 0.0; 1.0, 0.0];
    let b = dvector![1.0, 2.0, 1.0, 1.0, 1.0, 3.0, 2.0];
    let p = Polytope::new(h, b).unwrap();
    assert_eq!(p.minimal_indices().unwrap(), vec![0, 2, 3, 4]);
    // a row touching only a vertex is (weakly) redundant
    let h = dmatrix![1.0, 0.0; -1.0, 0.0; 0.0, 1.0; 0.0, -1.0; 1.0, 1.0];
    let p = Polytope::new(h, dvector![1.0, 1.0, 1.0, 1.0, 2.0]).unwrap();
    assert_eq!(p.minimal_indices().unwrap(), vec![0, 1, 2, 3]);
}

#[test]
fn unbounded_flat_and_empty() {
    // a wedge with a redundant row
    let h = dmatrix![-1.0, 0.0; 0.0, -1.0; -1.0, -1.0];
    let p = Polytope::new(h, dvector![0.0, 0.0, 1.0]).unwrap();
    assert_eq!(p.minimal_indices().unwrap(), vec![0, 1]);
    // a segment in 2-D (flat): equality pair kept, the redundant row dropped
    let h = dmatrix![0.0, 1.0; 0.0, -1.0; 1.0, 0.0; -1.0, 0.0; 1.0, 0.0];
    let p = Polytope::new(h, dvector![0.0, 0.0, 1.0, 1.0, 5.0]).unwrap();
    assert_eq!(p.minimal_indices().unwrap(), vec![0, 1, 2, 3]);
    // empty: no irredundant form, an EmptySet error whose certificate names the
    // infeasible subsystem (rows 0 and 1)
    let h = dmatrix![1.0, 0.0; -1.0, 0.0; 0.0, 1.0; 0.0, -1.0];
    let p = Polytope::new(h, dvector![-1.0, -1.0, 5.0, 5.0]).unwrap();
    for r in [p.minimal().map(|_| ()), p.minimal_indices().map(|_| ())] {
        match r {
            Err(rempc_core::Error::EmptySet {
                certificate: Some(y),
                ..
            }) => {
                let rows: Vec<usize> = (0..4).filter(|&i| y[i] > 0.0).collect();
                assert_eq!(rows, vec![0, 1]);
            }
            other => panic!("expected EmptySet, got {other:?}"),
        }
    }
}

#[test]
fn degenerate_apex_and_scaled_duplicates() {
    // a pyramid: 24 facets through the apex (0, 0, 1), a base, and redundant rows
    let k = 24;
    let mut h = DMatrix::zeros(k + 3, 3);
    let mut b = DVector::zeros(k + 3);
    for i in 0..k {
        let t = std::f64::consts::TAU * i as f64 / k as f64;
        h[(i, 0)] = t.cos();
        h[(i, 1)] = t.sin();
        h[(i, 2)] = 1.0;
        b[i] = 1.0;
    }
    h[(k, 2)] = -1.0; // base z ≥ 0
    h[(k + 1, 2)] = 1.0; // z ≤ 1 touches only the apex: weakly redundant
    b[k + 1] = 1.0;
    h[(k + 2, 2)] = 1.0; // z ≤ 2: redundant
    b[k + 2] = 2.0;
    let p = Polytope::new(h, b).unwrap();
    assert_eq!(p.minimal_indices().unwrap(), (0..=k).collect::<Vec<_>>());
    // every row duplicated with a random positive scale: the first copy of each facet is kept
    let q = random_polytope(4, 40, 5);
    let keep = q.minimal_indices().unwrap();
    let mut rng = Rng(1);
    let m = q.n_facets();
    let scale: Vec<f64> = (0..2 * m)
        .map(|r| {
            if r >= m {
                1.0 + 9.0 * rng.uniform()
            } else {
                1.0
            }
        })
        .collect();
    let h2 = DMatrix::from_fn(2 * m, 4, |r, j| q.normals()[(r % m, j)] * scale[r]);
    let b2 = DVector::from_fn(2 * m, |r, _| {
        let s = h2.row(r).norm();
        q.offsets()[r % m] * s
    });
    let d = Polytope::new(h2, b2).unwrap();
    let got = d.minimal_indices().unwrap();
    assert_eq!(got, keep);
}
