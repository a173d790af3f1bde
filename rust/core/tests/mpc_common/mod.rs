//! The genset-like instance shared by the MPC tests and benches (deviation coordinates).
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use rempc_core::cost::{QuadraticResidual, ResidualCost};
use rempc_core::mpc::{
    MpcSolver, MpcSpec, OffsetCost, SqpSettings, StageCost, SteadyTargetSolver, Terminal,
};

/// Operating point: ω_e, ω_t, x_vgt, t_δ, τ_load, u_vgt.
pub const OP: [f64; 6] = [170.0, 10000.0, 75.0, 0.6, 200.0, 75.0];

pub fn genset_ab() -> (DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(
        3,
        3,
        &[0.949, 3.5e-4, -0.054, 15.9, 0.789, 19.6, 0.0, 0.0, 0.368],
    );
    let b = DMatrix::from_row_slice(
        3,
        3,
        &[94.0, -0.162, -0.033, 2797.0, -1.39, 12.2, 0.0, 0.0, 0.632],
    );
    (a, b)
}

/// y = [ω_e, ω_t, t_δ, τ, u_vgt] (deviations), Y a box: H = [I; −I].
pub fn genset_cd() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
    let mut c = DMatrix::zeros(5, 3);
    c[(0, 0)] = 1.0;
    c[(1, 1)] = 1.0;
    let mut d = DMatrix::zeros(5, 3);
    d[(2, 0)] = 1.0;
    d[(3, 1)] = 1.0;
    d[(4, 2)] = 1.0;
    let lo = [
        157.0 - OP[0],
        5236.0 - OP[1],
        0.35 - OP[3],
        0.0 - OP[4],
        65.0 - OP[5],
    ];
    let hi = [
        262.0 - OP[0],
        14661.0 - OP[1],
        1.0 - OP[3],
        400.0 - OP[4],
        85.0 - OP[5],
    ];
    let mut h = DMatrix::zeros(10, 5);
    let mut off = DVector::zeros(10);
    for i in 0..5 {
        h[(i, i)] = 1.0;
        h[(5 + i, i)] = -1.0;
        off[i] = hi[i];
        off[5 + i] = -lo[i];
    }
    (c, d, h, off)
}

/// (ω_e τ_eng/1000 − P_ref)² + (Ψ ṁ_f)² with τ_eng, ṁ_f affine in z, Ψ = 100.
pub fn genset_cost() -> ResidualCost {
    let mut a1 = DVector::zeros(6);
    a1[0] = 1e-3;
    let mut a2 = DVector::zeros(6);
    a2[0] = -0.3;
    a2[3] = 330.0;
    let power = QuadraticResidual::product(&a1, OP[0] * 1e-3, &a2, 200.0, Some(0), 1.0).unwrap();
    let mut af = DVector::zeros(6);
    af[0] = 100.0 * 1.5e-5;
    af[3] = 100.0 * 4e-3;
    let fuel = QuadraticResidual::affine(&af, 100.0 * 2.5e-3, None, 1.0).unwrap();
    ResidualCost::new(vec![power, fuel], 1).unwrap()
}

pub fn genset_spec(
    horizon: usize,
    stage_cost: StageCost,
    terminal: Terminal,
    offset: bool,
) -> MpcSpec {
    let (a, b) = genset_ab();
    let (c, d, h, _) = genset_cd();
    let offset_cost = offset.then(|| OffsetCost {
        qv: DMatrix::from_diagonal(&DVector::from_vec(vec![0.5, 1e-3, 0.1])),
        rv: DMatrix::from_diagonal(&DVector::from_vec(vec![10.0, 0.05, 0.1])),
    });
    MpcSpec {
        a,
        b,
        c,
        d,
        normals: h,
        horizon,
        stage_cost,
        terminal,
        offset_cost,
        economic: Some(genset_cost()),
        soft_penalty: 1e4,
    }
}

pub fn tracking_cost() -> StageCost {
    StageCost::Tracking {
        q: DMatrix::from_diagonal(&DVector::from_vec(vec![1e-2, 1e-6, 1e-2])),
        r: DMatrix::from_diagonal(&DVector::from_vec(vec![10.0, 1e-4, 1e-2])),
    }
}

/// A solver with the untightened box as every stage's and the steady set's offsets.
pub fn genset_solver(
    horizon: usize,
    stage_cost: StageCost,
    terminal: Terminal,
    offset: bool,
) -> MpcSolver {
    let (_, _, _, off) = genset_cd();
    let mut s = MpcSolver::new(
        genset_spec(horizon, stage_cost, terminal, offset),
        SqpSettings::default(),
    )
    .unwrap();
    let stage = DMatrix::from_fn(horizon, off.len(), |_, i| off[i]);
    s.set_offsets(&stage, &off).unwrap();
    s
}

/// The economic steady-state target solver of the instance (default settings).
pub fn genset_target_solver() -> SteadyTargetSolver {
    let (a, b) = genset_ab();
    let (c, d, h, _) = genset_cd();
    SteadyTargetSolver::new(a, b, c, d, h, genset_cost(), SqpSettings::default()).unwrap()
}

/// `(x*_s, u*_s)` of the request `p_ref` (kW) by [`genset_target_solver`]; it must solve.
pub fn genset_target(p_ref: f64) -> (DVector<f64>, DVector<f64>) {
    genset_target_with(&mut genset_target_solver(), p_ref)
}

/// `(x*_s, u*_s)` of the request `p_ref` (kW) by the target solver `ts`; it must solve.
pub fn genset_target_with(ts: &mut SteadyTargetSolver, p_ref: f64) -> (DVector<f64>, DVector<f64>) {
    let (_, _, _, off) = genset_cd();
    let t = ts
        .solve(&off, &DVector::from_vec(vec![p_ref]), None)
        .unwrap();
    assert_eq!(t.status, rempc_core::mpc::SolveStatus::Solved);
    (t.x, t.u)
}

/// The power requests (kW) the closed-loop benches cycle through.
pub const BENCH_REQUESTS: [f64; 6] = [30.0, 34.0, 38.0, 42.0, 36.0, 31.0];

/// `(p, x*_s, u*_s)` of every request of [`BENCH_REQUESTS`] (each target must solve).
pub fn genset_targets() -> Vec<(f64, DVector<f64>, DVector<f64>)> {
    let mut ts = genset_target_solver();
    BENCH_REQUESTS
        .iter()
        .map(|&p| {
            let (x, u) = genset_target_with(&mut ts, p);
            (p, x, u)
        })
        .collect()
}

/// The controller kinds as horizon problems (the structured, soft and dense paths are each
/// checked on every one): CT-TEMPC (and its tightened variants TEMPC,
/// CT-TEMPC-H, which differ only in their offsets), CT-TMPC, CT-EMPC, CT-EMPC-D.
/// The last flag: whether the plan is unique. CT-TMPC's is (a strictly convex QP); the
/// economic costs are blind to some directions (the genset's two residuals against six
/// stage variables), where the optimum is a flat set held only by the 1e-9 proximal term:
/// the two paths' rounding picks different points of it, at the same cost.
pub fn controller_kinds() -> Vec<(&'static str, StageCost, Terminal, bool, bool)> {
    vec![
        (
            "CtTempc",
            StageCost::EconomicShifted,
            Terminal::SteadyState,
            true,
            false,
        ),
        ("CtTmpc", tracking_cost(), Terminal::SteadyState, true, true),
        ("CtEmpc", StageCost::Economic, Terminal::Free, false, false),
        (
            "CtEmpcD",
            StageCost::Economic,
            Terminal::Fixed,
            false,
            false,
        ),
    ]
}
