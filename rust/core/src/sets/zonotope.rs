//! The zonotope `{c + G ξ : ‖ξ‖∞ ≤ 1}`: exact linear images and Minkowski sums, the
//! closed-form support function `aᵀc + ‖Gᵀa‖₁`, and the exact H-representation in
//! dimension ≤ 4.

use super::{check_box, check_directions, Polytope, SupportFunction};
use crate::check;
use crate::tolerances::{
    Tolerances, COMPLEMENT_TOL, CROSS_PRODUCT_TOL, GENERATOR_RANK_TOL, ZERO_GENERATOR_TOL,
};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;

/// A zonotope `{c + G ξ : ‖ξ‖∞ ≤ 1}` (centre `c ∈ Rⁿ`, generators `G`, `n × p`).
#[derive(Clone, Debug, PartialEq)]
pub struct Zonotope {
    center: DVector<f64>,
    generators: DMatrix<f64>,
}

impl Zonotope {
    /// A zonotope from its centre and generators (`p = 0` gives a point).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `c` is empty or `G` has a different
    /// number of rows; [`Error::NonFinite`].
    pub fn new(center: DVector<f64>, generators: DMatrix<f64>) -> Result<Self> {
        let n = center.len();
        if n == 0 {
            return Err(Error::dim("center", "length n ≥ 1", "length 0"));
        }
        if generators.nrows() != n {
            return Err(Error::dim(
                "generators",
                format!("({n}, p)"),
                format!("{:?}", generators.shape()),
            ));
        }
        check::finite("center", center.as_slice())?;
        check::finite_matrix("generators", &generators)?;
        Ok(Zonotope { center, generators })
    }

    /// The box `[lo, hi]`: centre `(lo + hi)/2`, generators `diag((hi − lo)/2)`.
    ///
    /// # Errors
    /// As [`Polytope::from_box`].
    pub fn from_box(lo: &DVector<f64>, hi: &DVector<f64>) -> Result<Self> {
        check_box(lo, hi)?;
        // halve first: (hi − lo) of ±1e308 would overflow although the half-widths do not
        let c = lo * 0.5 + hi * 0.5;
        let g = DMatrix::from_diagonal(&(hi * 0.5 - lo * 0.5));
        Ok(Zonotope {
            center: c,
            generators: g,
        })
    }

    /// Centre `c`.
    pub fn center(&self) -> &DVector<f64> {
        &self.center
    }
    /// Generators `G` (`n × p`).
    pub fn generators(&self) -> &DMatrix<f64> {
        &self.generators
    }
    /// Ambient dimension `n`.
    pub fn dim(&self) -> usize {
        self.center.len()
    }

    /// Linear image `M Z = {M c + M G ξ}` for `M` of shape `k × n`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] (also for `k = 0`), [`Error::NonFinite`].
    pub fn map(&self, m: &DMatrix<f64>) -> Result<Zonotope> {
        if m.ncols() != self.dim() || m.nrows() == 0 {
            return Err(Error::dim(
                "M",
                format!("(k, {}) with k ≥ 1", self.dim()),
                format!("{:?}", m.shape()),
            ));
        }
        check::finite_matrix("M", m)?;
        let z = Zonotope {
            center: m * &self.center,
            generators: m * &self.generators,
        };
        z.representable("linear image of a zonotope")?;
        Ok(z)
    }

    /// Minkowski sum: centres added, generators concatenated.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if the dimensions differ.
    pub fn minkowski_sum(&self, other: &Zonotope) -> Result<Zonotope> {
        let n = self.dim();
        check::dimension("other", other.dim(), n)?;
        let (p1, p2) = (self.generators.ncols(), other.generators.ncols());
        let mut g = DMatrix::zeros(n, p1 + p2);
        g.columns_mut(0, p1).copy_from(&self.generators);
        g.columns_mut(p1, p2).copy_from(&other.generators);
        let z = Zonotope {
            center: &self.center + &other.center,
            generators: g,
        };
        z.representable("Minkowski sum")?;
        Ok(z)
    }

    /// Every entry of the centre and generators is finite.
    fn representable(&self, what: &str) -> Result<()> {
        check::no_overflow(what, self.center.iter().chain(self.generators.iter()))
    }

    /// `h_Z(a) = aᵀc + ‖Gᵀa‖₁` for each row `a` of `directions`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`].
    pub fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>> {
        check_directions(directions, self.dim())?;
        let v = self.support_unchecked(directions);
        check::no_overflow("support function of a zonotope", v.iter())?;
        Ok(v)
    }

    fn support_unchecked(&self, directions: &DMatrix<f64>) -> DVector<f64> {
        let k = directions.nrows();
        let n = self.dim();
        let p = self.generators.ncols();
        DVector::from_fn(k, |r, _| {
            let mut v = 0.0;
            for j in 0..n {
                v += directions[(r, j)] * self.center[j];
            }
            for g in 0..p {
                let mut s = 0.0;
                for j in 0..n {
                    s += directions[(r, j)] * self.generators[(j, g)];
                }
                v += s.abs();
            }
            v
        })
    }

    /// Axis-aligned bounding box `c ± Σ_g |G_{·g}|`.
    ///
    /// # Errors
    /// [`Error::Overflow`] if a bound is not representable.
    pub fn bounding_box(&self) -> Result<(DVector<f64>, DVector<f64>)> {
        let r = DVector::from_fn(self.dim(), |j, _| {
            self.generators.row(j).iter().map(|v| v.abs()).sum::<f64>()
        });
        let (lo, hi) = (&self.center - &r, &self.center + &r);
        check::no_overflow("bounding box of a zonotope", lo.iter().chain(hi.iter()))?;
        Ok((lo, hi))
    }

    /// Exact H-representation, for dimension ≤ 4.
    ///
    /// For a full-dimensional zonotope the facet normals are the normals of
    /// the hyperplanes spanned by `(n−1)`-subsets of linearly independent
    /// generators, each with offset `h_Z(±ν)`. A flat zonotope (rank `r < n`)
    /// gets equality pairs `±v` for a basis of the orthogonal complement of
    /// `range G` plus the facets of the `r`-dimensional zonotope in its affine
    /// hull. Parallel normals are merged.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for dimension above 4 (the facet count grows
    /// as `p^(n−1)`; use support functions instead).
    pub fn to_polytope(&self) -> Result<Polytope> {
        let n = self.dim();
        if n > 4 {
            return Err(Error::invalid(
                "zonotope",
                format!("to_polytope is implemented for dimension ≤ 4 (exact facet enumeration), got {n}; use support functions"),
            ));
        }
        let gmax = self
            .generators
            .column_iter()
            .map(|g| g.norm())
            .fold(0.0, f64::max);
        let gens: Vec<DVector<f64>> = self
            .generators
            .column_iter()
            .filter(|g| g.norm() > ZERO_GENERATOR_TOL * gmax && g.norm() > 0.0)
            .map(|g| g.into_owned())
            .collect();
        let p = gens.len();
        let mut normals: Vec<DVector<f64>> = Vec::new();
        let (u_basis, rank) = if p == 0 {
            (DMatrix::zeros(n, 0), 0)
        } else {
            let gm = DMatrix::from_columns(&gens);
            let svd = gm.clone().svd(true, false);
            let u = svd.u.ok_or_else(|| Error::Solver {
                context: "zonotope SVD".into(),
                status: "no U".into(),
            })?;
            let smax = svd.singular_values.max();
            let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
            order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
            let r = order
                .iter()
                .filter(|&&i| {
                    svd.singular_values[i] > GENERATOR_RANK_TOL * smax * (n.max(p) as f64)
                })
                .count();
            let cols: Vec<DVector<f64>> = order[..r]
                .iter()
                .map(|&i| u.column(i).into_owned())
                .collect();
            (
                if r == 0 {
                    DMatrix::zeros(n, 0)
                } else {
                    DMatrix::from_columns(&cols)
                },
                r,
            )
        };
        // orthogonal complement of range(G): equality pairs
        if rank < n {
            let mut basis: Vec<DVector<f64>> =
                (0..rank).map(|k| u_basis.column(k).into_owned()).collect();
            for e in 0..n {
                let mut v = DVector::zeros(n);
                v[e] = 1.0;
                for _ in 0..2 {
                    for q in &basis {
                        let s = q.dot(&v);
                        v -= q * s;
                    }
                }
                let nv = v.norm();
                if nv > COMPLEMENT_TOL {
                    v /= nv;
                    normals.push(v.clone());
                    normals.push(-v.clone());
                    basis.push(v);
                }
                if basis.len() == n {
                    break;
                }
            }
        }
        if rank == 1 {
            let u = u_basis.column(0).into_owned();
            normals.push(u.clone());
            normals.push(-u);
        } else if rank >= 2 {
            // generators in coordinates of range(G)
            let gr: Vec<DVector<f64>> = gens.iter().map(|g| u_basis.transpose() * g).collect();
            let k = rank - 1;
            let mut subset: Vec<usize> = (0..k).collect();
            loop {
                let rows: Vec<&DVector<f64>> = subset.iter().map(|&s| &gr[s]).collect();
                if let Some(nu) = generalized_cross(&rows, rank) {
                    let lifted = &u_basis * nu;
                    normals.push(lifted.clone());
                    normals.push(-lifted);
                }
                // next k-subset of 0..p
                let mut i = k;
                loop {
                    if i == 0 {
                        break;
                    }
                    i -= 1;
                    if subset[i] < p - k + i {
                        subset[i] += 1;
                        for j in i + 1..k {
                            subset[j] = subset[j - 1] + 1;
                        }
                        i = usize::MAX;
                        break;
                    }
                }
                if i != usize::MAX {
                    break;
                }
            }
        }
        // merge parallel normals
        let mut seen: HashMap<Vec<i64>, ()> = HashMap::new();
        let mut uniq: Vec<DVector<f64>> = Vec::new();
        for v in normals {
            let key: Vec<i64> = v
                .iter()
                .map(|x| (x * 1_099_511_627_776.0).round() as i64)
                .collect();
            if seen.insert(key, ()).is_none() {
                uniq.push(v);
            }
        }
        let mut hm = DMatrix::zeros(uniq.len(), n);
        for (r, v) in uniq.iter().enumerate() {
            hm.row_mut(r).copy_from(&v.transpose());
        }
        let hv = self.support_unchecked(&hm);
        check::no_overflow("H-representation of a zonotope", hv.iter())?;
        Ok(Polytope::from_normalised(hm, hv, Tolerances::default()))
    }
}

/// Unit normal of the hyperplane spanned by `r − 1` vectors of `Rʳ` (r ≤ 4),
/// by cofactors; `None` if they are linearly dependent.
fn generalized_cross(rows: &[&DVector<f64>], r: usize) -> Option<DVector<f64>> {
    let k = rows.len();
    debug_assert_eq!(k + 1, r);
    let mut nu = DVector::zeros(r);
    let mut scale = 1.0;
    for v in rows {
        scale *= v.norm();
    }
    for col in 0..r {
        let mut minor = DMatrix::zeros(k, k);
        for (i, v) in rows.iter().enumerate() {
            let mut cc = 0;
            for j in 0..r {
                if j != col {
                    minor[(i, cc)] = v[j];
                    cc += 1;
                }
            }
        }
        let det = if k == 0 { 1.0 } else { minor.determinant() };
        nu[col] = if col % 2 == 0 { det } else { -det };
    }
    let nn = nu.norm();
    if nn <= CROSS_PRODUCT_TOL * scale || nn == 0.0 {
        return None;
    }
    Some(nu / nn)
}

impl SupportFunction for Zonotope {
    fn dim(&self) -> usize {
        Zonotope::dim(self)
    }
    fn support(&self, directions: &DMatrix<f64>) -> Result<DVector<f64>> {
        Zonotope::support(self, directions)
    }
}
