//! Eigen-decomposition of the small symmetric stage Hessians by cyclic Jacobi rotations,
//! in place and allocation-free (nalgebra's allocates): the SQP clips their negative
//! eigenvalues (or takes their absolute values, for a warm start's first model) and factors
//! them for the reduced QP every iteration.

use nalgebra::DMatrix;

use crate::tolerances::JACOBI_OFF_DIAGONAL_TOL;

/// Eigen-decomposition of the small symmetric `a` by cyclic Jacobi rotations, in place and
/// allocation-free: on return `w` holds the eigenvalues, the columns of `v` the eigenvectors
/// (`a` is overwritten). Sweeps until the off-diagonal mass is at rounding level relative to
/// the whole matrix (quadratic convergence: a handful of sweeps for |act| ≤ 10).
pub(super) fn jacobi_eigen(a: &mut DMatrix<f64>, v: &mut DMatrix<f64>, w: &mut [f64]) {
    let n = a.nrows();
    v.fill_with_identity();
    for _sweep in 0..64 {
        let mut off = 0.0;
        let mut diag = 0.0;
        for q in 0..n {
            diag += a[(q, q)] * a[(q, q)];
            for p in 0..q {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off <= JACOBI_OFF_DIAGONAL_TOL * (diag + off) || off == 0.0 {
            break;
        }
        for q in 1..n {
            for p in 0..q {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[(k, p)], v[(k, q)]);
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    for (i, wi) in w.iter_mut().enumerate() {
        *wi = a[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::jacobi_eigen;
    use nalgebra::DMatrix;

    #[test]
    fn jacobi_matches_nalgebra_and_reconstructs() {
        for seed in 0..20u64 {
            let n = 1 + (seed as usize % 9);
            let b = DMatrix::from_fn(n, n, |i, j| {
                (((i * 31 + j * 17 + seed as usize * 7) % 23) as f64 - 11.0) / 5.0
            });
            let a = &b + b.transpose();
            let (mut work, mut v, mut w) = (a.clone(), DMatrix::zeros(n, n), vec![0.0; n]);
            jacobi_eigen(&mut work, &mut v, &mut w);
            let rec = &v
                * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w.clone()))
                * v.transpose();
            assert!((rec - &a).abs().max() <= 1e-12 * (1.0 + a.abs().max()));
            let mut mine = w.clone();
            mine.sort_by(f64::total_cmp);
            let mut theirs: Vec<f64> = a.symmetric_eigenvalues().iter().copied().collect();
            theirs.sort_by(f64::total_cmp);
            for (x, y) in mine.iter().zip(&theirs) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()));
            }
        }
    }
}
