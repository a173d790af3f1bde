//! Timing of one set operation, for profiling (`cargo run --release -p rempc-core --example
//! sets_profile FILE REPS K`: the projection onto the first K coordinates; `... FILE REPS
//! FILE2`: the Minkowski sum). A FILE holds the rows `H | h` of a polytope, one per line.
use nalgebra::{DMatrix, DVector};
use rempc_core::sets::Polytope;
use std::time::Instant;

fn read(path: &str) -> (DMatrix<f64>, DVector<f64>) {
    let text = std::fs::read_to_string(path).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let (m, n) = (rows.len(), rows[0].len() - 1);
    (
        DMatrix::from_fn(m, n, |i, j| rows[i][j]),
        DVector::from_fn(m, |i, _| rows[i][n]),
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (h, b) = read(&args[1]);
    let (m, n) = h.shape();
    let reps: usize = args.get(2).map_or(1000, |s| s.parse().unwrap());
    let third = args.get(3).map_or("3", |s| s.as_str());
    if let Ok(k) = third.parse::<usize>() {
        project(&h, &b, reps, k);
        return;
    }
    let other = read(third);
    let q = Polytope::new(other.0, other.1).unwrap();
    let mut times = Vec::with_capacity(reps);
    let mut facets = 0;
    for _ in 0..reps {
        let t = Instant::now();
        let p = Polytope::new(h.clone(), b.clone()).unwrap();
        facets = p.minkowski_sum(&q).unwrap().n_facets();
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "{m}×{n} ⊕ {}: {facets} facets, median {:.1} µs, min {:.1} µs",
        q.n_facets(),
        times[reps / 2],
        times[0]
    );
}

fn project(h: &DMatrix<f64>, b: &DVector<f64>, reps: usize, k: usize) {
    let (m, n) = h.shape();
    let keep: Vec<usize> = (0..k).collect();
    let mut times = Vec::with_capacity(reps);
    let mut facets = 0;
    // REMPC_THRASH=KiB: walk a buffer of that size between the calls (cold caches)
    let thrash: usize = std::env::var("REMPC_THRASH")
        .ok()
        .map_or(0, |v| v.parse().unwrap());
    let mut buf = vec![1u64; thrash * 128];
    let mut sink = 0u64;
    for _ in 0..reps {
        for v in buf.iter_mut().step_by(8) {
            *v = v.wrapping_mul(3);
            sink = sink.wrapping_add(*v);
        }
        let t = Instant::now();
        let p = Polytope::new(h.clone(), b.clone()).unwrap();
        let q = p.project(&keep).unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e6);
        facets = q.n_facets();
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    std::hint::black_box(sink);
    println!(
        "{m}×{n} → {k}-D: {facets} facets, median {:.1} µs, min {:.1} µs",
        times[reps / 2],
        times[0]
    );
}
