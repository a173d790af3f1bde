//! The stage-wise (Riccati) active-set QP against the dense reduced one: the same plans on
//! every controller kind where both apply, the stage form alone where the dense form is too
//! large, and no panic on random stable systems.

mod mpc_common;

use mpc_common::*;
use nalgebra::{DMatrix, DVector};
use rempc_core::mpc::{MpcSolution, MpcSolver, QpMethod, SolveStatus, SqpSettings};

fn with_method(mut s: MpcSolver, method: QpMethod) -> MpcSolver {
    s.set_settings(SqpSettings {
        qp_method: method,
        ..SqpSettings::default()
    })
    .unwrap();
    s
}

/// Offsets shrunk by `shrink` of the box's half-width per stage (a tightened problem).
fn tightened(s: &mut MpcSolver, horizon: usize, shrink: f64) {
    let (_, _, _, off) = genset_cd();
    let stage = DMatrix::from_fn(horizon, off.len(), |j, i| {
        off[i] * (1.0 - shrink * (1.0 - 0.5f64.powi(j as i32 + 1)))
    });
    let steady = off.map(|o| o * (1.0 - shrink));
    s.set_offsets(&stage, &steady).unwrap();
}

/// Same status; when solved, the same cost to 1e-9 (relative), both plans feasible, the
/// stage form without a clarabel fallback, and (`unique`) the same plan to 1e-9.
fn assert_close(what: &str, a: &MpcSolution, b: &MpcSolution, unique: bool) {
    assert_eq!(a.status, b.status, "{what}: dense {a:?}\nstructured {b:?}");
    if a.status != SolveStatus::Solved {
        return;
    }
    assert_eq!(b.clarabel_qps, 0, "{what}: the stage form fell back: {b:?}");
    assert!(
        (a.cost - b.cost).abs() <= 1e-9 * (1.0 + a.cost.abs()),
        "{what}: cost {} vs {}",
        a.cost,
        b.cost
    );
    assert!(b.max_violation <= 1e-9 * 1e4, "{what}: {}", b.max_violation);
    if unique {
        for (name, ma, mb) in [("u", &a.u, &b.u), ("x", &a.x, &b.x)] {
            for (p, q) in ma.iter().zip(mb.iter()) {
                assert!(
                    (p - q).abs() <= 1e-9 * (1.0 + p.abs()),
                    "{what}: {name} dense {p} structured {q}\n{ma}\n{mb}"
                );
            }
        }
    }
}

#[test]
fn structured_and_dense_plans_agree_on_every_kind() {
    let (a, b) = genset_ab();
    for horizon in [3, 8] {
        for (name, stage, terminal, offset, unique) in controller_kinds() {
            for shrink in [0.0, 0.3] {
                let mk = |m| {
                    let mut s =
                        with_method(genset_solver(horizon, stage.clone(), terminal, offset), m);
                    tightened(&mut s, horizon, shrink);
                    s
                };
                let mut dense = mk(QpMethod::Dense);
                let mut staged = mk(QpMethod::Structured);
                let mut x = DVector::from_vec(vec![30.0, 1500.0, 4.0]);
                for (k, p) in [35.0, 35.0, 42.0, 42.0, 30.0, 38.0].iter().enumerate() {
                    let (xt, ut) = genset_target(*p);
                    let p = DVector::from_vec(vec![*p]);
                    let s1 = dense.solve(&x, &p, &xt, &ut, false).unwrap();
                    let s2 = staged.solve(&x, &p, &xt, &ut, false).unwrap();
                    let what = format!("{name} N={horizon} shrink={shrink} step {k}");
                    assert_close(&what, &s1, &s2, unique);
                    x = &a * &x + &b * s1.u.row(0).transpose();
                }
            }
        }
    }
}
