//! [`MpcSolver`]: the horizon problem of every controller, built once (a hard and a soft
//! variant) and solved each step.

// dense index loops over small matrices read better than iterator chains here
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::assembly::facet_scales;
use super::layout::{horizon_problem, Layout, Offsets, Rows, StepData};
use super::settings::SqpSettings;
use super::solution::{MpcSolution, SolveStatus};
use super::spec::{MpcSpec, StageCost, Terminal};
use super::sqp::{SqpOutcome, SqpWorkspace};
use crate::check;
use crate::error::{Error, Result};

/// The horizon problem of every controller, built once and solved each step.
pub struct MpcSolver {
    spec: MpcSpec,
    settings: SqpSettings,
    /// `H C`.
    hc: DMatrix<f64>,
    /// The hard problem, and the soft one (every output row relaxed by a penalised slack).
    hard: Variant,
    soft: Variant,
    offsets: Offsets,
    offsets_set: bool,
    /// Previous plan `[u_0, x_1, …, u_{N−1}, x_N]` for the warm start.
    prev: Option<Vec<f64>>,
    scratch_rows: Vec<f64>,
}

/// One of the two horizon problems: its variable and row layout and its workspace.
struct Variant {
    lay: Layout,
    rows: Rows,
    ws: SqpWorkspace,
}

impl Variant {
    fn build(
        spec: &MpcSpec,
        lay: Layout,
        hc: &DMatrix<f64>,
        settings: &SqpSettings,
    ) -> Result<Self> {
        let (problem, rows) = horizon_problem(spec, &lay, hc);
        let ws = SqpWorkspace::new(problem, settings)?;
        Ok(Self { lay, rows, ws })
    }

    /// The column scaling of the layout's QP from the states' and inputs' typical
    /// magnitudes (slacks unscaled).
    fn set_scaling(&mut self, xs: &[f64], us: &[f64], settings: &SqpSettings) -> Result<()> {
        let lay = &self.lay;
        let mut col = vec![1.0; lay.nv()];
        for j in 0..lay.horizon {
            col[lay.u(j)..lay.u(j) + lay.m].copy_from_slice(us);
            col[lay.x(j + 1)..lay.x(j + 1) + lay.n].copy_from_slice(xs);
        }
        self.ws.set_scaling(&col, settings)
    }
}

impl MpcSolver {
    /// Validate the spec and build the sparse problem (hard and soft variants) once.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] / [`Error::NonFinite`] for malformed matrices;
    /// [`Error::InvalidArgument`] for `N = 0`, a missing or mis-sized economic cost, a
    /// non-PSD `Q`/`R`, a non-positive soft penalty or bad settings; [`Error::TooLarge`] for
    /// a horizon whose workspace would exceed [`crate::MAX_WORKSPACE_BYTES`]; [`Error::Solver`] if
    /// clarabel rejects the problem.
    pub fn new(spec: MpcSpec, settings: SqpSettings) -> Result<Self> {
        settings.validate()?;
        let (spec, dims, (k1, k2)) = spec.validated()?;
        let horizon = spec.horizon;
        let steady = spec.terminal == Terminal::SteadyState;
        let lay = Layout {
            n: dims.n,
            m: dims.m,
            horizon,
            k1,
            k2,
            n_soft: 0,
        };
        let lay_soft = Layout {
            n_soft: dims.nf * (horizon + usize::from(steady)),
            ..lay
        };
        let hc = &spec.normals * &spec.c;
        let hard = Variant::build(&spec, lay, &hc, &settings)?;
        let soft = Variant::build(&spec, lay_soft, &hc, &settings)?;
        Ok(Self {
            offsets: Offsets {
                stage: DMatrix::zeros(horizon, dims.nf),
                steady: DVector::zeros(dims.nf),
                affine: DVector::zeros(dims.n),
            },
            offsets_set: dims.nf == 0,
            spec,
            settings,
            hard,
            soft,
            hc,
            prev: None,
            scratch_rows: vec![0.0; dims.l.max(1)],
        })
    }

    /// Set the tightened output offsets: `stage` (N × nf) for `Y_0 … Y_{N−1}`, `steady` (nf) for `Y^s`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong shapes, [`Error::NonFinite`] for NaN/∞ entries.
    pub fn set_offsets(&mut self, stage: &DMatrix<f64>, steady: &DVector<f64>) -> Result<()> {
        let nf = self.spec.normals.nrows();
        check::matrix("stage_offsets", stage, self.spec.horizon, nf)?;
        check::vector("steady_offsets", steady.as_slice(), nf)?;
        self.offsets.stage.copy_from(stage);
        self.offsets.steady.copy_from(steady);
        self.offsets_set = true;
        let (xs, us) = self.variable_scales();
        self.hard.set_scaling(&xs, &us, &self.settings)?;
        self.soft.set_scaling(&xs, &us, &self.settings)?;
        Ok(())
    }

    /// Set the known affine term `c` of the prediction model `x⁺ = A x + B u + c` (`n`;
    /// zero until set): on the offset-free controllers `c = B_d d̂`, the disturbance
    /// estimate held constant over the horizon (docs/method.md §9). It enters only the
    /// right-hand side: the dynamics rows and, for a steady terminal, `(A − I) x_N +
    /// B u_{N−1} = −c`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a wrong length, [`Error::NonFinite`] for NaN/∞.
    pub fn set_affine(&mut self, c: &DVector<f64>) -> Result<()> {
        check::vector("affine", c.as_slice(), self.spec.a.nrows())?;
        self.offsets.affine.copy_from(c);
        Ok(())
    }

    /// The affine term `c` last set (zero by default).
    pub fn affine(&self) -> &DVector<f64> {
        &self.offsets.affine
    }

    /// Typical magnitudes of each state and input: the largest bound an output row that
    /// involves only that variable puts on it (over all stages and `Y^s`), 1 when no row
    /// bounds it alone. The QP is posed in `v / scale` so that ω_t (~1e3) and t_δ (~0.1)
    /// are both O(1) and clarabel's relative tolerances mean the same for every variable.
    fn variable_scales(&self) -> (Vec<f64>, Vec<f64>) {
        let hd = &self.spec.normals * &self.spec.d;
        let (stage, steady) = (&self.offsets.stage, &self.offsets.steady);
        let horizon = self.spec.horizon;
        facet_scales(&self.hc, &hd, |f| {
            (0..horizon)
                .map(move |j| stage[(j, f)])
                .chain(std::iter::once(steady[f]))
        })
    }

    /// Replace the tolerances and limits (the problem structure is kept).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for non-positive tolerances or limits.
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<()> {
        settings.validate()?;
        self.settings = settings;
        self.hard.ws.update_settings(&settings);
        self.soft.ws.update_settings(&settings);
        Ok(())
    }

    /// The current settings.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Forget the previous solution: the next solve starts cold.
    pub fn reset_warm_start(&mut self) {
        self.prev = None;
    }

    /// The horizon `N`.
    pub fn horizon(&self) -> usize {
        self.spec.horizon
    }

    /// The problem's definition.
    pub fn spec(&self) -> &MpcSpec {
        &self.spec
    }

    /// The offsets of `Y_0 … Y_{N−1}` (N × nf) and of `Y^s` (nf) last set.
    pub fn offsets(&self) -> (&DMatrix<f64>, &DVector<f64>) {
        (&self.offsets.stage, &self.offsets.steady)
    }

    /// The controller's objective of a plan built elsewhere (the candidate of Theorem 1):
    /// `u` (N × m), `x` ((N+1) × n, `x_0 = x̂`), evaluated as [`MpcSolution::cost`] is for
    /// the hard problem (stage costs and `V_O`, the offset slacks at their optimum).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong shapes.
    pub fn plan_objective(
        &mut self,
        u: &DMatrix<f64>,
        x: &DMatrix<f64>,
        p: &DVector<f64>,
        x_target: &DVector<f64>,
        u_target: &DVector<f64>,
    ) -> Result<f64> {
        let lay = self.hard.lay;
        let (n, m, nn) = (lay.n, lay.m, lay.horizon);
        check::shape("u", u, nn, m)?;
        check::shape("x", x, nn + 1, n)?;
        let x0 = DVector::from_fn(n, |k, _| x[(0, k)]);
        let step = StepData {
            x0: &x0,
            x_target,
            u_target,
        };
        let shifted = matches!(self.spec.stage_cost, StageCost::EconomicShifted);
        fill_stage_constants(&mut self.hard.ws, &lay, shifted, step);
        let mut v = vec![0.0; lay.nv()];
        for j in 0..nn {
            for k in 0..m {
                v[lay.u(j) + k] = u[(j, k)];
            }
            for k in 0..n {
                v[lay.x(j + 1) + k] = x[(j + 1, k)];
            }
        }
        Ok(self.plan_cost(&v, p, step, (u, x), 0.0, false))
    }

    /// Solve one step. `x0` (n), `p` (n_params), targets `x*_s` (n), `u*_s` (m).
    ///
    /// # Errors
    /// Only for bad dimensions / non-finite input, or offsets never set (when `nf > 0`):
    /// every solver outcome is a [`SolveStatus`].
    pub fn solve(
        &mut self,
        x0: &DVector<f64>,
        p: &DVector<f64>,
        x_target: &DVector<f64>,
        u_target: &DVector<f64>,
        soft: bool,
    ) -> Result<MpcSolution> {
        let clock = Instant::now();
        let step = StepData {
            x0,
            x_target,
            u_target,
        };
        self.check_step(step, p)?;
        self.load_step(step, soft);
        let var = if soft { &mut self.soft } else { &mut self.hard };
        var.ws.take_clarabel_qps();
        let settings = self.settings;
        let is_tracking = matches!(self.spec.stage_cost, StageCost::Tracking { .. });
        let var = if soft { &mut self.soft } else { &mut self.hard };
        let out = if is_tracking {
            var.ws.solve_fixed_qp()
        } else {
            var.ws.sqp(p.as_slice(), &settings, false, &clock)
        };
        // the plan (v is handed back to the workspace below: no copy per step)
        let v = std::mem::take(&mut var.ws.v);
        let lay = var.lay;
        let (u, x, y) = self.plan_of(&v, &lay, x0);
        // a slack a rounding error below zero (a row held at its penalty that ends just
        // inside its half-space) is no violation: it neither counts nor earns ρ·s
        let soft_slack: f64 = if soft {
            v[lay.s()..lay.nv()].iter().map(|s| s.max(0.0)).sum()
        } else {
            0.0
        };
        let cost = self.plan_cost(&v, p, step, (&u, &x), soft_slack, soft);
        if matches!(
            out.status,
            SolveStatus::Solved | SolveStatus::MaxIterations | SolveStatus::TimeLimit
        ) {
            self.remember(&v[..lay.n_plan()]);
        }
        let var = if soft { &mut self.soft } else { &mut self.hard };
        var.ws.v = v;
        let clarabel_qps = var.ws.take_clarabel_qps();
        let max_violation = self.plan_violation(&x, &u, x_target);
        let SqpOutcome {
            status,
            iterations,
            qp_iterations,
        } = out;
        Ok(MpcSolution {
            status,
            u,
            x,
            y,
            cost,
            iterations,
            qp_iterations,
            solve_time_s: clock.elapsed().as_secs_f64(),
            max_violation,
            soft_slack,
            clarabel_qps,
        })
    }

    /// The step's data: shapes and finiteness, and offsets set.
    fn check_step(&self, step: StepData<'_>, p: &DVector<f64>) -> Result<()> {
        let (n, m) = (self.hard.lay.n, self.hard.lay.m);
        check::vector("x0", step.x0.as_slice(), n)?;
        match &self.spec.economic {
            Some(c) => check::vector("p", p.as_slice(), c.n_params())?,
            // Tracking without an economic cost: p is not used
            None => check::finite("p", p.as_slice())?,
        }
        check::vector("x_target", step.x_target.as_slice(), n)?;
        check::vector("u_target", step.u_target.as_slice(), m)?;
        if !self.offsets_set {
            return Err(Error::invalid("offsets", "call set_offsets before solve"));
        }
        Ok(())
    }

    /// Load one step into the variant's workspace: the right-hand side, the stage maps'
    /// constants (`x̂` at stage 0, the target shift of EconomicShifted) and the initial
    /// point — the shifted previous plan, or (cold) the target at every stage.
    fn load_step(&mut self, step: StepData<'_>, soft: bool) {
        let Self {
            spec,
            settings,
            hc,
            hard,
            soft: soft_var,
            offsets,
            prev,
            ..
        } = self;
        let var = if soft { soft_var } else { hard };
        let (lay, ws) = (&var.lay, &mut var.ws);
        let (n, m) = (lay.n, lay.m);
        var.rows.fill_b(lay, spec, hc, offsets, step, &mut ws.b);
        let shifted = matches!(spec.stage_cost, StageCost::EconomicShifted);
        fill_stage_constants(ws, lay, shifted, step);
        let StepData {
            u_target, x_target, ..
        } = step;
        // the first QP from a shifted plan is taken whole: its model keeps negative curvature
        // (on the dense path, where that was measured to pay)
        ws.abs_curvature = prev.is_some() && settings.warm_start && ws.dense_first();
        match (prev.as_ref(), settings.warm_start) {
            (Some(prev), true) => {
                let sz = m + n;
                let nn = lay.horizon;
                for j in 0..nn {
                    let src = (j + 1).min(nn - 1);
                    ws.v[j * sz..(j + 1) * sz].copy_from_slice(&prev[src * sz..(src + 1) * sz]);
                }
            }
            _ => {
                // a cold start carries nothing over, not even the active set
                ws.clear_guess();
                for j in 0..lay.horizon {
                    ws.v[lay.u(j)..lay.u(j) + m].copy_from_slice(u_target.as_slice());
                    ws.v[lay.x(j + 1)..lay.x(j + 1) + n].copy_from_slice(x_target.as_slice());
                }
            }
        }
        ws.v[lay.n_plan()..].iter_mut().for_each(|x| *x = 0.0);
    }

    /// The plan in `v`: inputs (N × m), states (N+1 × n, `x_0 = x̂`) and outputs
    /// `y_j = C x_j + D u_j` (N × l).
    fn plan_of(
        &self,
        v: &[f64],
        lay: &Layout,
        x0: &DVector<f64>,
    ) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (n, m, nn) = (lay.n, lay.m, lay.horizon);
        let l = self.spec.c.nrows();
        let mut u = DMatrix::zeros(nn, m);
        let mut x = DMatrix::zeros(nn + 1, n);
        let mut y = DMatrix::zeros(nn, l);
        for k in 0..n {
            x[(0, k)] = x0[k];
        }
        for j in 0..nn {
            for k in 0..m {
                u[(j, k)] = v[lay.u(j) + k];
            }
            for k in 0..n {
                x[(j + 1, k)] = v[lay.x(j + 1) + k];
            }
        }
        for j in 0..nn {
            for i in 0..l {
                let mut s = 0.0;
                for k in 0..n {
                    s += self.spec.c[(i, k)] * x[(j, k)];
                }
                for k in 0..m {
                    s += self.spec.d[(i, k)] * u[(j, k)];
                }
                y[(j, i)] = s;
            }
        }
        (u, x, y)
    }

    /// The controller's own objective of the plan: stage costs, `V_O` and (soft)
    /// `ρ Σ s`.
    fn plan_cost(
        &mut self,
        v: &[f64],
        p: &DVector<f64>,
        step: StepData<'_>,
        (u, x): (&DMatrix<f64>, &DMatrix<f64>),
        soft_slack: f64,
        soft: bool,
    ) -> f64 {
        let (n, m, nn) = (self.hard.lay.n, self.hard.lay.m, self.hard.lay.horizon);
        let n_params = self.spec.economic.as_ref().map_or(0, |c| c.n_params());
        let p_slice = if p.len() == n_params {
            p.as_slice()
        } else {
            &[]
        };
        let ws = if soft {
            &mut self.soft.ws
        } else {
            &mut self.hard.ws
        };
        let mut cost = ws.stage_cost_value(v, p_slice);
        if let Some(oc) = &self.spec.offset_cost {
            for i in 0..oc.qv.nrows() {
                let r: f64 = (0..n)
                    .map(|k| oc.qv[(i, k)] * (x[(nn, k)] - step.x_target[k]))
                    .sum();
                cost += r.abs();
            }
            for i in 0..oc.rv.nrows() {
                let r: f64 = (0..m)
                    .map(|k| oc.rv[(i, k)] * (u[(nn - 1, k)] - step.u_target[k]))
                    .sum();
                cost += r.abs();
            }
        }
        if soft {
            cost += self.spec.soft_penalty * soft_slack;
        }
        cost
    }

    /// Keep a usable plan for the next step's warm start (no allocation once sized).
    fn remember(&mut self, plan: &[f64]) {
        match self.prev.as_mut() {
            Some(prev) if prev.len() == plan.len() => prev.copy_from_slice(plan),
            _ => self.prev = Some(plan.to_vec()),
        }
    }

    /// Worst violation of dynamics, output constraints and the terminal condition by a plan.
    fn plan_violation(
        &mut self,
        x: &DMatrix<f64>,
        u: &DMatrix<f64>,
        x_target: &DVector<f64>,
    ) -> f64 {
        let lay = &self.hard.lay;
        let (n, m, nn) = (lay.n, lay.m, lay.horizon);
        let nf = self.spec.normals.nrows();
        let l = self.spec.c.nrows();
        let s = &self.spec;
        let mut worst: f64 = 0.0;
        let y_at = |xr: usize, ur: usize, i: usize| -> f64 {
            let mut v = 0.0;
            for k in 0..n {
                v += s.c[(i, k)] * x[(xr, k)];
            }
            for k in 0..m {
                v += s.d[(i, k)] * u[(ur, k)];
            }
            v
        };
        let yb = &mut self.scratch_rows;
        for j in 0..nn {
            for i in 0..n {
                let mut r = x[(j + 1, i)] - self.offsets.affine[i];
                for k in 0..n {
                    r -= s.a[(i, k)] * x[(j, k)];
                }
                for k in 0..m {
                    r -= s.b[(i, k)] * u[(j, k)];
                }
                worst = worst.max(r.abs());
            }
            for i in 0..l {
                yb[i] = y_at(j, j, i);
            }
            for f in 0..nf {
                let hy: f64 = (0..l).map(|i| s.normals[(f, i)] * yb[i]).sum();
                worst = worst.max(hy - self.offsets.stage[(j, f)]);
            }
        }
        match s.terminal {
            Terminal::Free => {}
            Terminal::Fixed => {
                for i in 0..n {
                    worst = worst.max((x[(nn, i)] - x_target[i]).abs());
                }
            }
            Terminal::SteadyState => {
                for i in 0..n {
                    let mut r = self.offsets.affine[i] - x[(nn, i)];
                    for k in 0..n {
                        r += s.a[(i, k)] * x[(nn, k)];
                    }
                    for k in 0..m {
                        r += s.b[(i, k)] * u[(nn - 1, k)];
                    }
                    worst = worst.max(r.abs());
                }
                for i in 0..l {
                    yb[i] = y_at(nn, nn - 1, i);
                }
                for f in 0..nf {
                    let hy: f64 = (0..l).map(|i| s.normals[(f, i)] * yb[i]).sum();
                    worst = worst.max(hy - self.offsets.steady[f]);
                }
            }
        }
        worst.max(0.0)
    }
}

/// The stage maps' constants of one step: `x̂` at stage 0 and, for EconomicShifted, the
/// target shift `z*_s` at every stage.
fn fill_stage_constants(ws: &mut SqpWorkspace, lay: &Layout, shifted: bool, step: StepData<'_>) {
    let (n, m) = (lay.n, lay.m);
    let StepData {
        x0,
        x_target,
        u_target,
    } = step;
    for (j, st) in ws.stages.iter_mut().enumerate() {
        for k in 0..n {
            st.konst[k] =
                if j == 0 { x0[k] } else { 0.0 } + if shifted { x_target[k] } else { 0.0 };
        }
        for k in 0..m {
            st.konst[n + k] = if shifted { u_target[k] } else { 0.0 };
        }
    }
}
