//! Dense (and one sparse) linear-algebra kernels of the QP solvers, on column-major slices.
//!
//! Written for the small matrices of an MPC step (a few dozen rows): four independent
//! accumulators where a single running sum would be latency-bound, no allocation.

/// Dot product with four partial sums (independent chains the compiler can
/// vectorise; a single running sum is latency-bound).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    (acc[0] + acc[2]) + (acc[1] + acc[3]) + tail
}

#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `y += alpha · A x` for the column-major `rows`-row `a` with `x.len()` columns,
/// four columns per sweep (a quarter of the loads and stores of `y`).
#[inline]
pub(crate) fn gemv_acc(alpha: f64, a: &[f64], rows: usize, x: &[f64], y: &mut [f64]) {
    if rows == 0 {
        return;
    }
    let y = &mut y[..rows];
    let mut cols = a.chunks_exact(4 * rows);
    let mut xs = x.chunks_exact(4);
    for (blk, x4) in (&mut cols).zip(&mut xs) {
        let (c0, rest) = blk.split_at(rows);
        let (c1, rest) = rest.split_at(rows);
        let (c2, c3) = rest.split_at(rows);
        let (x0, x1, x2, x3) = (alpha * x4[0], alpha * x4[1], alpha * x4[2], alpha * x4[3]);
        for ((((yi, a0), a1), a2), a3) in y.iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
            *yi += (a0 * x0 + a1 * x1) + (a2 * x2 + a3 * x3);
        }
    }
    for (col, &xc) in cols.remainder().chunks_exact(rows).zip(xs.remainder()) {
        axpy(alpha * xc, col, y);
    }
}

/// Plane rotation with `c·a + s·b = h ≥ 0`, `−s·a + c·b = 0`.
#[inline]
pub(crate) fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    // √(a² + b²) directly (libm's hypot is slow); hypot only when the squares
    // could over- or underflow
    let ss = a * a + b * b;
    let h = if ss > 1e-290 && ss < 1e290 {
        ss.sqrt()
    } else {
        a.hypot(b)
    };
    if h == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / h, b / h, h)
    }
}

/// Columns `k`, `k + 1` of the column-major `n`-row matrix `m` ← rotated:
/// `m_k ← c m_k + s m_{k+1}`, `m_{k+1} ← −s m_k + c m_{k+1}`.
#[inline]
pub(crate) fn rotate_cols(m: &mut [f64], n: usize, k: usize, c: f64, s: f64) {
    let (a, b) = m[k * n..(k + 2) * n].split_at_mut(n);
    for (ai, bi) in a.iter_mut().zip(b.iter_mut()) {
        let (x, y) = (*ai, *bi);
        *ai = c * x + s * y;
        *bi = c * y - s * x;
    }
}

/// Back substitution `v ← R⁻¹v` with R the leading q × q upper triangle of the
/// column-major n-row `r`.
#[inline]
pub(crate) fn back_subst(r: &[f64], n: usize, q: usize, v: &mut [f64]) {
    for k in (0..q).rev() {
        let col = &r[k * n..k * n + k + 1];
        v[k] /= col[k];
        let vk = v[k];
        axpy(-vk, &col[..k], &mut v[..k]);
    }
}

/// Forward substitution `v ← R⁻ᵀv`.
#[inline]
pub(crate) fn forward_subst_t(r: &[f64], n: usize, q: usize, v: &mut [f64]) {
    for k in 0..q {
        let col = &r[k * n..k * n + k + 1];
        v[k] = (v[k] - dot(&col[..k], &v[..k])) / col[k];
    }
}

/// `out += P x` for a symmetric `P` stored as its upper triangle in CSC (`colptr`, `rowval`,
/// `vals`): the one product of the horizon QP's Hessian pattern.
#[inline]
pub(crate) fn sym_upper_mul_acc(
    colptr: &[usize],
    rowval: &[usize],
    vals: &[f64],
    x: &[f64],
    out: &mut [f64],
) {
    for c in 0..colptr.len() - 1 {
        for k in colptr[c]..colptr[c + 1] {
            let r = rowval[k];
            out[r] += vals[k] * x[c];
            if r != c {
                out[c] += vals[k] * x[r];
            }
        }
    }
}
