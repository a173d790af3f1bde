//! Whole-horizon constraint tightening (paper eq. 4–5; docs/method.md §2).
//!
//! With the nilpotent feedback `(L_j, M_j)` and the output map `y = Cx + Du`,
//! the disturbance entering `j` steps earlier moves the output by
//! `E_j w`, `E_j = C L_j + D M_j`. The tightened output sets keep the normals
//! `H` of `Y` and shrink the offsets:
//!
//! ```text
//!     h_{0,i} = h_i,    h_{j+1,i} = h_{j,i} − h_W(E_jᵀ H_iᵀ),     j = 0 … N−1,
//! ```
//!
//! with `E_j = 0` for `j ≥ N_np`. The steady-state set is
//! `Y^s = Y_N ⊖ B_ε`, `B_ε` the ∞-ball of radius `ε`: offsets shrink by
//! `ε ‖H_i‖₁`.
//!
//! For a zonotope `W = {c + Gξ}` every shrink is closed form,
//! `h_W(a) = aᵀc + ‖Gᵀa‖₁` (one `m × p` product per stage); for a polytope
//! `W` each is an exact (polished) LP. Because the sets are nested
//! (`Y_0 ⊇ Y_1 ⊇ … ⊇ Y_N ⊇ Y^s`), non-emptiness of all stages follows from
//! that of `Y^s`, which is first checked at the (cached) Chebyshev centre of
//! `Y`; only if that point fails is an LP solved. An empty stage is reported as
//! [`Error::EmptySet`] with the first empty stage, a facet and a Farkas
//! certificate.

use crate::check;
use crate::lp::Phase1;
use crate::nilpotent::{check_output_maps, NilpotentFeedback};
use crate::sets::{Polytope, SetRef, SupportFunction, Zonotope};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// Offsets of the tightened sets `Y_0 … Y_N` and `Y^s` (normals those of `Y`).
#[derive(Clone, Debug, PartialEq)]
pub struct Tightening {
    /// `(N+1) × n_facets`: row `j` holds the offsets of `Y_j`.
    pub offsets: DMatrix<f64>,
    /// Offsets of `Y^s = Y_N ⊖ B_ε`.
    pub steady: DVector<f64>,
}

impl Tightening {
    /// Horizon `N` (number of rows of `offsets` minus one).
    pub fn horizon(&self) -> usize {
        self.offsets.nrows().saturating_sub(1)
    }

    /// Stage `j` as a polytope (normals of `y`): `Y_j` for `j ≤ N`, and
    /// `Y^s` for `j = N + 1`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `j > N + 1`; [`Error::DimensionMismatch`]
    /// if `y` has a different number of facets than this tightening.
    pub fn stage(&self, y: &Polytope, j: usize) -> Result<Polytope> {
        let nf = self.offsets.ncols();
        if y.n_facets() != nf {
            return Err(Error::dim(
                "Y",
                format!("{nf} facets"),
                format!("{} facets", y.n_facets()),
            ));
        }
        let nh = self.horizon();
        let h = if j <= nh {
            self.offsets.row(j).transpose()
        } else if j == nh + 1 {
            self.steady.clone()
        } else {
            return Err(Error::invalid(
                "j",
                format!("stage index must be ≤ N + 1 = {}, got {j}", nh + 1),
            ));
        };
        Polytope::with_tolerances(y.normals().clone(), h, *y.tolerances())
    }

    /// `Y^s` as a polytope (normals of `y`).
    ///
    /// # Errors
    /// As [`Tightening::stage`].
    pub fn steady_set(&self, y: &Polytope) -> Result<Polytope> {
        self.stage(y, self.horizon() + 1)
    }
}

/// Tightens `Y` over the horizon: `Y_{j+1} = Y_j ⊖ (C L_j + D M_j) W` for
/// `j = 0 … N−1` and `Y^s = Y_N ⊖ B_ε`, `W` a set on the state space.
///
/// `c` is `l × n`, `d` is `l × m` (`l = Y.dim()`), `feedback` holds `L_j`
/// (`n × n`) and `M_j` (`m × n`), `n` is the horizon `N`, `eps ≥ 0`.
///
/// # Errors
/// [`Error::DimensionMismatch`], [`Error::NonFinite`],
/// [`Error::InvalidArgument`] (negative `eps`, empty `W`); [`Error::TooLarge`] when the
/// offsets of `N` stages would exceed [`crate::MAX_WORKSPACE_BYTES`];
/// [`Error::EmptySet`] with `stage = Some(j)` (the first empty `Y_j`, or
/// `N + 1` for `Y^s`), `facet = Some(i)` (the facet whose tightening
/// contributes most to the Farkas combination, or whose offset became
/// `−∞`) and the certificate.
pub fn tighten(
    y: &Polytope,
    w: SetRef<'_>,
    c: &DMatrix<f64>,
    d: &DMatrix<f64>,
    feedback: &NilpotentFeedback,
    n: usize,
    eps: f64,
) -> Result<Tightening> {
    check_output_maps(feedback.n_states(), feedback.n_inputs(), c, d, y, &w)?;
    if !eps.is_finite() || eps < 0.0 {
        return Err(Error::invalid(
            "eps",
            format!("must be finite and ≥ 0, got {eps}"),
        ));
    }
    let m = y.n_facets();
    // the offsets are (N + 1) × m, the steady set m more: refuse before allocating
    check::workspace(
        "N",
        n,
        n.checked_add(2).and_then(|k| k.checked_mul(m.max(1))),
    )?;
    let mut offsets = DMatrix::zeros(n + 1, m);
    for (i, &h) in y.offsets().iter().enumerate() {
        offsets[(0, i)] = h;
    }
    let active = feedback.steps().min(n);
    let rows = SparseRows::of(y);
    let mut st = Stages::new(y, w, feedback);
    for j in 0..active {
        st.stage_map(feedback, j, c, d);
        match w {
            SetRef::Zonotope(z) => st.zonotope_shrink(z, &rows),
            SetRef::Polytope(_) => st.polytope_shrink(w, &rows)?,
        }
        for i in 0..m {
            let v = offsets[(j, i)] - st.shrink[i];
            if v == f64::NEG_INFINITY || v.is_nan() {
                return Err(Error::EmptySet {
                    context: format!("tightened stage {}, facet {i}: W is unbounded along this facet's direction", j + 1),
                    stage: Some(j + 1),
                    facet: Some(i),
                    certificate: None,
                });
            }
            offsets[(j + 1, i)] = v;
        }
    }
    if active < n {
        // stages after N_np are copies; column-major storage: one contiguous run per facet
        let len = n + 1;
        let data = offsets.as_mut_slice();
        for i in 0..m {
            let col = &mut data[i * len..(i + 1) * len];
            let v = col[active];
            col[active + 1..].fill(v);
        }
    }
    let steady = DVector::from_fn(m, |i, _| {
        offsets[(n, i)] - eps * rows.row(i).iter().map(|(_, h)| h.abs()).sum::<f64>()
    });
    let result = Tightening { offsets, steady };
    // fast path: the (cached) Chebyshev centre of Y lies in Y^s, hence in every stage
    if centre_in_steady_set(y, &rows, &result.steady)? {
        return Ok(result);
    }
    check_nonempty(y, &result)?;
    Ok(result)
}

/// The nonzeros of each row of `H` (box sets and selector maps are sparse).
struct SparseRows {
    nz: Vec<(u32, f64)>,
    /// Row `i` is `nz[at[i]..at[i + 1]]`.
    at: Vec<usize>,
}

impl SparseRows {
    fn of(y: &Polytope) -> Self {
        let (m, ly) = (y.n_facets(), y.dim());
        let hr = y.row_major();
        let mut nz: Vec<(u32, f64)> = Vec::with_capacity(m * 2);
        let mut at: Vec<usize> = Vec::with_capacity(m + 1);
        for i in 0..m {
            at.push(nz.len());
            for (r, &h) in hr[i * ly..(i + 1) * ly].iter().enumerate() {
                if h != 0.0 {
                    nz.push((r as u32, h));
                }
            }
        }
        at.push(nz.len());
        Self { nz, at }
    }

    fn row(&self, i: usize) -> &[(u32, f64)] {
        &self.nz[self.at[i]..self.at[i + 1]]
    }
}

/// The buffers of the stage loop: `E_j = C L_j + D M_j` (ly × nx, column-major), for a
/// zonotope `T_j = E_j [G c]`, the support directions for a polytope, and the shrink of
/// each facet. Zeros of `L_j`, `M_j`, `G` and `H` are skipped.
struct Stages {
    ly: usize,
    nx: usize,
    nu: usize,
    /// Columns of `[G c]` (0 for a polytope `W`).
    pc: usize,
    e: Vec<f64>,
    t: Vec<f64>,
    dirs: DMatrix<f64>,
    shrink: Vec<f64>,
}

impl Stages {
    fn new(y: &Polytope, w: SetRef<'_>, feedback: &NilpotentFeedback) -> Self {
        let (m, ly) = (y.n_facets(), y.dim());
        let (nx, nu) = (feedback.n_states(), feedback.n_inputs());
        let pc = match w {
            SetRef::Zonotope(z) => z.generators().ncols() + 1,
            SetRef::Polytope(_) => 0,
        };
        let dirs = match w {
            SetRef::Polytope(_) => DMatrix::zeros(m, nx),
            SetRef::Zonotope(_) => DMatrix::zeros(0, nx),
        };
        Self {
            ly,
            nx,
            nu,
            pc,
            e: vec![0.0; ly * nx],
            t: vec![0.0; ly * pc],
            dirs,
            shrink: vec![0.0; m],
        }
    }

    /// `E_j = C L_j + D M_j`.
    fn stage_map(
        &mut self,
        feedback: &NilpotentFeedback,
        j: usize,
        c: &DMatrix<f64>,
        d: &DMatrix<f64>,
    ) {
        let (ly, nx, nu) = (self.ly, self.nx, self.nu);
        let (cs, ds) = (c.as_slice(), d.as_slice());
        let (lj, mj) = (feedback.l[j].as_slice(), feedback.m[j].as_slice());
        self.e.fill(0.0);
        for k in 0..nx {
            let ek = &mut self.e[k * ly..(k + 1) * ly];
            for r in 0..nx {
                let v = lj[k * nx + r];
                if v != 0.0 {
                    for (x, cv) in ek.iter_mut().zip(&cs[r * ly..(r + 1) * ly]) {
                        *x += v * cv;
                    }
                }
            }
            for s in 0..nu {
                let v = mj[k * nu + s];
                if v != 0.0 {
                    for (x, dv) in ek.iter_mut().zip(&ds[s * ly..(s + 1) * ly]) {
                        *x += v * dv;
                    }
                }
            }
        }
    }

    /// Zonotope `W`: the shrink of facet `i` is `Σ_q |H_i E_j G_q| + H_i E_j c`.
    fn zonotope_shrink(&mut self, z: &Zonotope, rows: &SparseRows) {
        let (ly, nx, pc) = (self.ly, self.nx, self.pc);
        let (g, cz) = (z.generators(), z.center());
        self.t.fill(0.0);
        for q in 0..pc {
            let tq = &mut self.t[q * ly..(q + 1) * ly];
            for k in 0..nx {
                let v = if q + 1 < pc { g[(k, q)] } else { cz[k] };
                if v != 0.0 {
                    for (x, ev) in tq.iter_mut().zip(&self.e[k * ly..(k + 1) * ly]) {
                        *x += v * ev;
                    }
                }
            }
        }
        for (i, sh) in self.shrink.iter_mut().enumerate() {
            let row = rows.row(i);
            let mut v = 0.0;
            for q in 0..pc {
                let tq = &self.t[q * ly..(q + 1) * ly];
                let u: f64 = row.iter().map(|&(r, h)| h * tq[r as usize]).sum();
                v += if q + 1 < pc { u.abs() } else { u };
            }
            *sh = v;
        }
    }

    /// Polytope `W`: the shrink of facet `i` is `h_W((H_i E_j)ᵀ)`, one batch of support LPs.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when `W` is empty; the support function's errors.
    fn polytope_shrink(&mut self, w: SetRef<'_>, rows: &SparseRows) -> Result<()> {
        let (ly, nx) = (self.ly, self.nx);
        for i in 0..self.shrink.len() {
            let row = rows.row(i);
            for k in 0..nx {
                let ek = &self.e[k * ly..(k + 1) * ly];
                self.dirs[(i, k)] = row.iter().map(|&(r, h)| h * ek[r as usize]).sum();
            }
        }
        let sv = w.support(&self.dirs)?;
        if sv.iter().any(|v| *v == f64::NEG_INFINITY) {
            return Err(Error::invalid("W", "the disturbance set is empty"));
        }
        self.shrink.copy_from_slice(sv.as_slice());
        Ok(())
    }
}

/// Whether `Y`'s (cached) Chebyshev centre satisfies every row of `Y^s` (then every stage
/// is non-empty), to `Y`'s feasibility tolerance relative to the row's terms.
fn centre_in_steady_set(y: &Polytope, rows: &SparseRows, steady: &DVector<f64>) -> Result<bool> {
    let Phase1::Feasible { center, .. } = y.phase1()? else {
        return Ok(false);
    };
    let tol = y.tolerances().feasibility;
    Ok((0..y.n_facets()).all(|i| {
        let (mut s, mut mag) = (0.0, 0.0);
        for &(r, h) in rows.row(i) {
            let v = h * center[r as usize];
            s += v;
            mag += v.abs();
        }
        let h = steady[i];
        s - h <= tol * h.abs().max(mag)
    }))
}

/// Non-emptiness of every stage; see the module docs.
fn check_nonempty(y: &Polytope, t: &Tightening) -> Result<()> {
    let m = y.n_facets();
    if m == 0 {
        return Ok(());
    }
    let nh = t.horizon();
    if let Some(cert) = y.emptiness_certificate()? {
        let facet = (0..m).max_by(|&a, &b| cert[a].total_cmp(&cert[b]));
        return Err(Error::EmptySet {
            context: "the output set Y (stage 0) is empty".into(),
            stage: Some(0),
            facet,
            certificate: Some(cert.iter().copied().collect()),
        });
    }
    let stage_poly = |j: usize| -> Result<Polytope> { t.stage(y, j) };
    let steady = stage_poly(nh + 1)?;
    if !steady.is_empty()? {
        return Ok(());
    }
    // first empty stage by bisection over the nested sequence (Y_0 is non-empty)
    let (mut lo, mut hi) = (0usize, nh + 1); // Y_lo non-empty, Y_hi empty
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if stage_poly(mid)?.is_empty()? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let p = stage_poly(hi)?;
    let cert = p
        .emptiness_certificate()?
        .unwrap_or_else(|| DVector::zeros(m));
    let shrink_at = |i: usize| -> f64 {
        let prev = if hi == nh + 1 {
            t.offsets[(nh, i)]
        } else {
            t.offsets[(hi - 1, i)]
        };
        let cur = if hi == nh + 1 {
            t.steady[i]
        } else {
            t.offsets[(hi, i)]
        };
        prev - cur
    };
    let facet = (0..m)
        .filter(|&i| cert[i] > 0.0)
        .max_by(|&a, &b| (cert[a] * shrink_at(a)).total_cmp(&(cert[b] * shrink_at(b))))
        .or_else(|| (0..m).max_by(|&a, &b| cert[a].total_cmp(&cert[b])));
    let what = if hi == nh + 1 {
        "the steady-state set Y^s".to_string()
    } else {
        format!("tightened stage {hi}")
    };
    let off = facet
        .map(|i| {
            if hi == nh + 1 {
                t.steady[i]
            } else {
                t.offsets[(hi, i)]
            }
        })
        .unwrap_or(f64::NAN);
    Err(Error::EmptySet {
        context: format!(
            "{what} is empty (facet {} with offset {off:.6e} closes it); reduce W, the horizon's tightening or eps",
            facet.map(|f| f.to_string()).unwrap_or_else(|| "?".into())
        ),
        stage: Some(hi),
        facet,
        certificate: Some(cert.iter().copied().collect()),
    })
}
