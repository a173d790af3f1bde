//! Sparse assembly of the SQP's QPs: affine stage arguments ([`StageMap`]), the upper CSC
//! pattern of the Hessian ([`Pattern`]), constraint triplets ([`Triplets`]), the
//! accumulation of a stage Hessian into `P` ([`add_local`]) and the support of the stage
//! Hessians ([`active_components`]), and the QPs' variable scales ([`facet_scales`]).

use nalgebra::DMatrix;

use crate::cost::ResidualCost;
use crate::tolerances::VARIABLE_SCALE_RANGE;

/// `ζ = Σ coef · v[globals[pos]] + konst`, component by component.
#[derive(Clone, Debug)]
pub(super) struct StageMap {
    pub(super) globals: Vec<usize>,
    pub(super) terms: Vec<Vec<(usize, f64)>>,
    pub(super) konst: Vec<f64>,
    /// Upper pairs (a ≤ b in local positions, packed b(b+1)/2 + a) → index into P's values.
    pub(super) pair_idx: Vec<usize>,
}

impl StageMap {
    /// Build from `(component, global, coef)` triples, merging repeated variables.
    pub(super) fn new(nz: usize, raw: &[(usize, usize, f64)]) -> Self {
        let mut globals: Vec<usize> = raw.iter().map(|t| t.1).collect();
        globals.sort_unstable();
        globals.dedup();
        let mut terms = vec![Vec::<(usize, f64)>::new(); nz];
        for &(k, g, coef) in raw {
            let pos = globals.partition_point(|&x| x < g);
            match terms[k].iter_mut().find(|t| t.0 == pos) {
                Some(t) => t.1 += coef,
                None => terms[k].push((pos, coef)),
            }
        }
        for t in terms.iter_mut() {
            t.retain(|x| x.1 != 0.0);
        }
        Self {
            globals,
            terms,
            konst: vec![0.0; nz],
            pair_idx: Vec::new(),
        }
    }

    pub(super) fn zeta(&self, v: &[f64], out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            let mut s = self.konst[k];
            for &(pos, coef) in &self.terms[k] {
                s += coef * v[self.globals[pos]];
            }
            *o = s;
        }
    }

    /// `out[pos] = Σ_k g[k] ∂ζ_k/∂v[globals[pos]]`.
    pub(super) fn pull_back(&self, g: &[f64], out: &mut [f64]) {
        out[..self.globals.len()].iter_mut().for_each(|x| *x = 0.0);
        for (k, terms) in self.terms.iter().enumerate() {
            for &(pos, coef) in terms {
                out[pos] += coef * g[k];
            }
        }
    }
}

/// Upper-triangular CSC pattern builder with a (row, col) → value-index lookup.
pub(super) struct Pattern {
    pub(super) colptr: Vec<usize>,
    pub(super) rowval: Vec<usize>,
}

impl Pattern {
    pub(super) fn new(nv: usize, mut entries: Vec<(usize, usize)>) -> Self {
        for e in entries.iter_mut() {
            if e.0 > e.1 {
                *e = (e.1, e.0);
            }
        }
        entries.sort_unstable_by_key(|&(r, c)| (c, r));
        entries.dedup();
        let mut colptr = vec![0; nv + 1];
        for &(_, c) in &entries {
            colptr[c + 1] += 1;
        }
        for c in 0..nv {
            colptr[c + 1] += colptr[c];
        }
        Self {
            colptr,
            rowval: entries.iter().map(|e| e.0).collect(),
        }
    }

    pub(super) fn index(&self, r: usize, c: usize) -> usize {
        let (r, c) = if r > c { (c, r) } else { (r, c) };
        let col = &self.rowval[self.colptr[c]..self.colptr[c + 1]];
        // every queried entry was inserted when the pattern was built
        self.colptr[c] + col.partition_point(|&x| x < r)
    }
}

/// Triplet list for the constraint matrix.
#[derive(Default)]
pub(super) struct Triplets {
    pub(super) i: Vec<usize>,
    pub(super) j: Vec<usize>,
    pub(super) v: Vec<f64>,
}

impl Triplets {
    pub(super) fn push(&mut self, i: usize, j: usize, v: f64) {
        if v != 0.0 {
            self.i.push(i);
            self.j.push(j);
            self.v.push(v);
        }
    }
    /// Add the block `scale · M` at (row0, col0).
    pub(super) fn block(&mut self, row0: usize, col0: usize, m: &DMatrix<f64>, scale: f64) {
        for c in 0..m.ncols() {
            for r in 0..m.nrows() {
                self.push(row0 + r, col0 + c, scale * m[(r, c)]);
            }
        }
    }
}

/// `P += scale · Mᵀ H M` (upper entries) for a stage map `M = ∂ζ/∂v_local`, where `H` is
/// supported on `act × act` (`h` is the `|act| × |act|` block).
pub(super) fn add_local(
    p_nz: &mut [f64],
    st: &StageMap,
    act: &[usize],
    h: &DMatrix<f64>,
    scale: f64,
) {
    for (i1, &k1) in act.iter().enumerate() {
        for (i2, &k2) in act.iter().enumerate() {
            let hk = h[(i1, i2)];
            if hk == 0.0 {
                continue;
            }
            for &(pa, ca) in &st.terms[k1] {
                for &(pb, cb) in &st.terms[k2] {
                    if pa <= pb {
                        p_nz[st.pair_idx[pb * (pb + 1) / 2 + pa]] += scale * hk * ca * cb;
                    }
                }
            }
        }
    }
}

/// The components of `ζ` the stage Hessian can touch: those of `W`'s nonzero rows (Tracking),
/// or every component some weighted residual depends on (its gradient `2 Q_i ζ + q_i` and its
/// curvature `Q_i` vanish elsewhere, so the Hessian is exactly zero outside `act × act`).
/// Building `P`'s pattern on this support only keeps structural zeros out of the KKT factor.
pub(super) fn active_components(
    nz: usize,
    econ: Option<&ResidualCost>,
    track_w: Option<&DMatrix<f64>>,
) -> Vec<usize> {
    (0..nz)
        .filter(|&k| {
            if let Some(w) = track_w {
                return (0..nz).any(|j| w[(k, j)] != 0.0 || w[(j, k)] != 0.0);
            }
            econ.is_some_and(|c| {
                c.residual_terms().iter().any(|r| {
                    r.weight() != 0.0
                        && (r.q_vec()[k] != 0.0
                            || (0..nz)
                                .any(|j| r.q_mat()[(k, j)] != 0.0 || r.q_mat()[(j, k)] != 0.0))
                })
            })
        })
        .collect()
}

/// Typical magnitudes of the states and inputs, for the QPs' column scaling: the largest
/// `|h / coef|` a facet of the output set that involves one variable alone puts on it, over
/// that facet's offsets `offsets(f)`, clamped to [`VARIABLE_SCALE_RANGE`]; 1 where no facet
/// bounds the variable alone. `hc = H C` (nf × n), `hd = H D` (nf × m).
pub(super) fn facet_scales<I: Iterator<Item = f64>>(
    hc: &DMatrix<f64>,
    hd: &DMatrix<f64>,
    offsets: impl Fn(usize) -> I,
) -> (Vec<f64>, Vec<f64>) {
    let (n, m) = (hc.ncols(), hd.ncols());
    let mut xs = vec![0.0f64; n];
    let mut us = vec![0.0f64; m];
    for f in 0..hc.nrows() {
        let nzx: Vec<usize> = (0..n).filter(|&k| hc[(f, k)] != 0.0).collect();
        let nzu: Vec<usize> = (0..m).filter(|&k| hd[(f, k)] != 0.0).collect();
        let (slot, coef) = match (nzx.as_slice(), nzu.as_slice()) {
            ([k], []) => (&mut xs[*k], hc[(f, *k)]),
            ([], [k]) => (&mut us[*k], hd[(f, *k)]),
            _ => continue,
        };
        let worst = offsets(f).fold(0.0f64, |a, h| a.max((h / coef).abs()));
        *slot = slot.max(worst);
    }
    let clean = |v: &mut Vec<f64>| {
        v.iter_mut().for_each(|x| {
            *x = if x.is_finite() && *x > 0.0 {
                x.clamp(VARIABLE_SCALE_RANGE.0, VARIABLE_SCALE_RANGE.1)
            } else {
                1.0
            }
        })
    };
    clean(&mut xs);
    clean(&mut us);
    (xs, us)
}
