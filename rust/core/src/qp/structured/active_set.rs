//! The active-set method on the stage form: the guess, the block rounds and the
//! Goldfarb–Idnani dual iterations, each working set solved by the recursion of
//! `super::riccati`.

#![allow(clippy::needless_range_loop)]

use nalgebra::DVector;

use super::{StructuredQp, Var, VecData, BLOCK_MIN_ROWS, BLOCK_ROUNDS, DUAL_TOL, FEAS_TOL};

impl StructuredQp {
    /// The dual active-set method on the stage form; the answer lands in `v`, `y`.
    pub(super) fn active_set(&mut self, b: &[f64]) -> Option<usize> {
        self.in_w.iter_mut().for_each(|x| *x = false);
        for i in 0..self.n_eq {
            self.in_w[i] = !self.empty[i];
        }
        for &i in &self.guess {
            if i < self.n_rows && !self.empty[i] {
                self.in_w[i] = true;
            }
        }
        let mut iters = 1;
        // a dual-feasible start: the guess less its rows with negative multipliers
        if self.drop_negatives(&mut iters).is_none() {
            // the guess is not a usable working set: start from the equalities alone
            for i in self.n_eq..self.n_rows {
                self.set_working(i, false);
            }
            self.drop_negatives(&mut iters)?;
        }
        // block steps (primal-dual active set): every violated row added at once, then the
        // rows whose multiplier turns negative dropped. Where the active set moves by many
        // rows (a new reference) this costs a few factorisations where Goldfarb–Idnani
        // costs one per row; it may cycle, so it is tried a few times from a dual-feasible
        // point and the dual method below finishes from the last one
        let mut saved = self.in_w.clone();
        let mut per_stage = false;
        for _ in 0..BLOCK_ROUNDS {
            let violated = self.violated_rows(b, per_stage);
            if violated.is_empty() {
                return Some(iters);
            }
            if violated.len() < BLOCK_MIN_ROWS {
                break;
            }
            saved.copy_from_slice(&self.in_w);
            for i in violated {
                self.set_working(i, true);
            }
            iters += 1;
            if self.drop_negatives(&mut iters).is_none() {
                for i in self.n_eq..self.n_rows {
                    let was = saved[i];
                    self.set_working(i, was);
                }
                self.drop_negatives(&mut iters)?;
                if per_stage {
                    break;
                }
                // too many rows at once (dependent): one per stage from here on
                per_stage = true;
            }
        }
        // Goldfarb–Idnani: add the most violated row, dropping rows whose multiplier would
        // turn negative on the way
        loop {
            let Some(p) = self.most_violated(b) else {
                return Some(iters);
            };
            let mut slack = self.av[p] - b[p];
            let mut yp = 0.0;
            loop {
                iters += 1;
                if iters > self.max_iter() {
                    return None;
                }
                self.direction(p)?;
                let curv = -self.a_rows[p]
                    .iter()
                    .map(|&(v, a)| a * self.dv[v])
                    .sum::<f64>();
                let mut t1 = f64::INFINITY;
                let mut block = usize::MAX;
                for i in self.n_eq..self.n_rows {
                    if self.in_w[i] && self.dy[i] < 0.0 {
                        let t = self.y[i].max(0.0) / -self.dy[i];
                        if t < t1 {
                            t1 = t;
                            block = i;
                        }
                    }
                }
                let t2 = if curv > 0.0 {
                    slack / curv
                } else {
                    f64::INFINITY
                };
                if !t1.is_finite() && !t2.is_finite() {
                    return None;
                }
                let t = t1.min(t2);
                if t2.is_finite() {
                    for (x, d) in self.v.iter_mut().zip(&self.dv) {
                        *x += t * d;
                    }
                }
                for i in 0..self.n_rows {
                    if self.in_w[i] {
                        self.y[i] += t * self.dy[i];
                    }
                }
                yp += t;
                slack -= t * curv;
                if t2 <= t1 {
                    self.set_working(p, true);
                    self.y[p] = yp;
                    if !(self.factor() && self.solve_vec(false)) {
                        return None;
                    }
                    // the exact solve of the new working set may put a multiplier a little
                    // below zero where the stepped one sat at it (ill-conditioned flat
                    // directions): drop such rows as in the start
                    while let Some(i) = self.most_negative() {
                        iters += 1;
                        if iters > self.max_iter() {
                            return None;
                        }
                        self.set_working(i, false);
                        if !(self.factor() && self.solve_vec(false)) {
                            return None;
                        }
                    }
                    break;
                }
                self.set_working(block, false);
                self.y[block] = 0.0;
                if !self.factor() {
                    return None;
                }
            }
        }
    }

    /// Factor and solve the working set, dropping every row with a clearly negative multiplier
    /// until none is left (each round one factorisation). None when a factorisation or solve
    /// fails (a degenerate working set).
    pub(super) fn drop_negatives(&mut self, iters: &mut usize) -> Option<()> {
        loop {
            if *iters > self.max_iter() {
                return None;
            }
            if !(self.factor() && self.solve_vec(false)) {
                return None;
            }
            if self.most_negative().is_none() {
                return Some(());
            }
            let ymax = (self.n_eq..self.n_rows)
                .filter(|&i| self.in_w[i])
                .fold(0.0f64, |a, i| a.max(self.y[i].abs()));
            let cut = -DUAL_TOL * (1.0 + ymax);
            for i in self.n_eq..self.n_rows {
                if self.in_w[i] && (self.y[i] < cut || self.y[i].is_nan()) {
                    self.set_working(i, false);
                }
            }
            *iters += 1;
        }
    }

    /// The inequality rows off the working set violated beyond [`FEAS_TOL`], or (`per_stage`)
    /// only the most violated of each stage (a block of new rows that stays independent in
    /// all but odd cases); and `av = Ã v`.
    fn violated_rows(&mut self, b: &[f64], per_stage: bool) -> Vec<usize> {
        let _ = self.most_violated(b);
        let mut best: Vec<(f64, usize)> = vec![(0.0, usize::MAX); self.stages.len()];
        let mut all = Vec::new();
        for i in self.n_eq..self.n_rows {
            if self.in_w[i] || self.empty[i] {
                continue;
            }
            let mut mag = b[i].abs();
            for &(v, a) in &self.a_rows[i] {
                mag += a.abs() * (self.v[v].abs() + 1.0);
            }
            let rel = (self.av[i] - b[i]) / mag;
            let slot = &mut best[if per_stage { self.row_stage[i] } else { 0 }];
            if !per_stage && rel > FEAS_TOL {
                all.push(i);
            }
            if rel > FEAS_TOL && rel > slot.0 {
                *slot = (rel, i);
            }
        }
        if !per_stage {
            return all;
        }
        best.into_iter()
            .filter(|b| b.1 != usize::MAX)
            .map(|b| b.1)
            .collect()
    }

    /// The working inequality row with the most negative multiplier beyond [`DUAL_TOL`].
    fn most_negative(&self) -> Option<usize> {
        let ymax = (self.n_eq..self.n_rows)
            .filter(|&i| self.in_w[i])
            .fold(0.0f64, |a, i| a.max(self.y[i].abs()));
        let mut best = None;
        let mut worst = -DUAL_TOL * (1.0 + ymax);
        for i in self.n_eq..self.n_rows {
            if self.in_w[i] && (self.y[i] < worst || self.y[i].is_nan()) {
                worst = self.y[i];
                best = Some(i);
            }
        }
        best
    }

    /// `av = Ã v` and the inequality row violated most relative to its terms (none: `v` is
    /// primal feasible to [`FEAS_TOL`]).
    fn most_violated(&mut self, b: &[f64]) -> Option<usize> {
        let mut best = None;
        let mut worst = 0.0;
        for i in 0..self.n_rows {
            let mut s = 0.0;
            let mut mag = b[i].abs();
            for &(v, a) in &self.a_rows[i] {
                s += a * self.v[v];
                mag += a.abs() * (self.v[v].abs() + 1.0);
            }
            self.av[i] = s;
            if i < self.n_eq || self.in_w[i] || self.empty[i] {
                continue;
            }
            let rel = (s - b[i]) / mag;
            if rel > FEAS_TOL && rel > worst {
                worst = rel;
                best = Some(i);
            }
        }
        best
    }

    /// `dv`, `dy`: the step of the working set's KKT system for the row `p` (see the module
    /// docs).
    fn direction(&mut self, p: usize) -> Option<()> {
        // swap the data for the direction's: g = ã_p, c = 0, d = 0
        let mut dir = VecData {
            g: self
                .data
                .g
                .iter()
                .map(|g| DVector::zeros(g.len()))
                .collect(),
            c: self
                .data
                .c
                .iter()
                .map(|c| DVector::zeros(c.len()))
                .collect(),
            d: vec![0.0; self.n_rows],
        };
        for &(v, a) in &self.a_rows[p] {
            match self.vars[v] {
                Var::Stage { s, loc } => dir.g[s][loc] += a,
                Var::Border { k } => dir.g[0][k] += a,
            }
        }
        std::mem::swap(&mut self.data, &mut dir);
        let (v, y) = (std::mem::take(&mut self.v), std::mem::take(&mut self.y));
        self.v = vec![0.0; self.nv];
        self.y = vec![0.0; self.n_rows];
        let ok = self.solve_vec(true);
        std::mem::swap(&mut self.data, &mut dir);
        self.dv = std::mem::replace(&mut self.v, v);
        self.dy = std::mem::replace(&mut self.y, y);
        ok.then_some(())
    }

    /// The stage matrices `H_s`, gradients, dynamics offsets and right-hand sides of one QP.
    pub(super) fn load(&mut self, p_scaled: &[f64], q_scaled: &[f64], b: &[f64]) -> Option<()> {
        self.dirty = Some(self.stages.len() - 1);
        for h in self.h.iter_mut() {
            h.fill(0.0);
        }
        for (k, &(s, i, j)) in self.p_map.iter().enumerate() {
            let val = p_scaled[k];
            let h = &mut self.h[s];
            h[(i, j)] += val;
            if i != j {
                h[(j, i)] += val;
            }
        }
        for g in self.data.g.iter_mut() {
            g.fill(0.0);
        }
        for (v, &q) in q_scaled.iter().enumerate() {
            match self.vars[v] {
                Var::Stage { s, loc } => self.data.g[s][loc] += q,
                Var::Border { k } => self.data.g[0][k] += q,
            }
        }
        for (s, st) in self.stages.iter().enumerate() {
            let c = &mut self.data.c[s];
            c.fill(0.0);
            if let Some(r0) = st.dyn_row {
                let n = st.einv.nrows();
                for i in 0..n {
                    let mut acc = 0.0;
                    for k in 0..n {
                        acc += st.einv[(i, k)] * b[r0 + k];
                    }
                    c[i] = acc;
                }
            }
        }
        self.data.d.copy_from_slice(b);
        (self.h.iter().all(|h| h.iter().all(|x| x.is_finite()))
            && q_scaled.iter().all(|x| x.is_finite())
            && b.iter().all(|x| x.is_finite()))
        .then_some(())
    }
}
