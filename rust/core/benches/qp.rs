//! Dense Goldfarb–Idnani QP at the size of the MPC SQP subproblems: n = 40 variables,
//! 6 equalities, 180 inequalities, about 15 active at the solution.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, DVector};
use rempc_core::qp::{DenseQp, QpStatus};

/// splitmix64, uniform in [-1, 1).
struct Rng(u64);
impl Rng {
    fn sym(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

struct Problem {
    h: DMatrix<f64>,
    f: Vec<f64>,
    a_eq: DMatrix<f64>,
    b_eq: Vec<f64>,
    a_in: DMatrix<f64>,
    b_in: Vec<f64>,
}

/// Random feasible QP (rows satisfied at a known point with slack in [0, 1)); the linear
/// term's scale is chosen so that about 15 rows are active.
fn problem(f_scale: f64) -> Problem {
    let (n, n_eq, n_in) = (40, 6, 180);
    let mut rng = Rng(42);
    let m = DMatrix::from_fn(n, n, |_, _| rng.sym());
    let h = m.transpose() * &m / n as f64 + DMatrix::identity(n, n) * 0.05;
    let f: Vec<f64> = (0..n).map(|_| f_scale * rng.sym()).collect();
    let x0 = DVector::from_fn(n, |_, _| 0.2 * rng.sym());
    let a_eq = DMatrix::from_fn(n_eq, n, |_, _| rng.sym());
    let b_eq = (&a_eq * &x0).as_slice().to_vec();
    let a_in = DMatrix::from_fn(n_in, n, |_, _| rng.sym());
    let b_in = (&a_in * &x0)
        .iter()
        .map(|v| v + 0.5 * (1.0 + rng.sym()))
        .collect();
    Problem {
        h,
        f,
        a_eq,
        b_eq,
        a_in,
        b_in,
    }
}

fn bench(c: &mut Criterion) {
    // pick the scale of f giving ≈ 15 active rows
    let mut qp = DenseQp::new(40, 6, 180);
    let mut chosen = None;
    for k in 0..100 {
        let s = 0.01 * 1.1f64.powi(k);
        let p = problem(s);
        let st = qp
            .solve(&p.h, &p.f, &p.a_eq, &p.b_eq, &p.a_in, &p.b_in, 1000)
            .unwrap();
        assert_eq!(st, QpStatus::Solved);
        if qp.active().len() >= 15 {
            chosen = Some(p);
            break;
        }
    }
    let p = chosen.expect("no scale gives 15 active rows");
    qp.solve(&p.h, &p.f, &p.a_eq, &p.b_eq, &p.a_in, &p.b_in, 1000)
        .unwrap();
    eprintln!(
        "dense_qp: n 40, 6 eq, 180 in: {} active, {} iterations",
        qp.active().len(),
        qp.iterations()
    );
    let mut group = c.benchmark_group("dense_qp");
    group.bench_function("solve_n40_eq6_in180", |b| {
        b.iter(|| {
            let st = qp
                .solve(
                    black_box(&p.h),
                    black_box(&p.f),
                    &p.a_eq,
                    &p.b_eq,
                    &p.a_in,
                    &p.b_in,
                    1000,
                )
                .unwrap();
            debug_assert_eq!(st, QpStatus::Solved);
            qp.iterations()
        })
    });
    group.bench_function("resolve_n40_eq6_in180", |b| {
        b.iter(|| {
            let st = qp
                .resolve(black_box(&p.f), &p.a_eq, &p.b_eq, &p.a_in, &p.b_in, 1000)
                .unwrap();
            debug_assert_eq!(st, QpStatus::Solved);
            qp.iterations()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
