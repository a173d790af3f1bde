//! Scale-relative exactness and representability: every row is judged in its own scale, so
//! rescaling single rows by any positive factor (ratios of 1e12 and far beyond) changes no
//! answer; an operation whose result overflows is an error, never an unbounded or NaN set;
//! no input reaches an index panic of the LP.

mod sets_util;

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rempc_core::lp::{maximize, LpOutcome};
use rempc_core::sets::{Polytope, Zonotope};
use rempc_core::Error;
use sets_util::{random_rows, Rng};

/// The reproducer: one row scaled by 1e6, its opposite by 1e-6 (ratio 1e12).
#[test]
fn box_with_rows_of_mixed_scale() {
    let p = Polytope::new(
        dmatrix![1e6, 0.0; -1e-6, 0.0; 0.0, 1.0; 0.0, -1.0],
        dvector![1e6, 1e-6, 1.0, 1.0],
    )
    .unwrap();
    assert_eq!(p.n_facets(), 4);
    assert_eq!(p.support(&dmatrix![-1.0, 0.0]).unwrap()[0], 1.0);
    assert!(p.is_bounded().unwrap());
    assert_eq!(p.contains(&dmatrix![-5.0, 0.0], None).unwrap(), vec![false]);
    assert_eq!(p.minimal_indices().unwrap(), vec![0, 1, 2, 3]);
    let (c, r) = p.chebyshev_center().unwrap();
    assert!((r - 1.0).abs() < 1e-15 && c.norm() < 1e-15);
}

/// Rows scaled by factors `10^k`, `k` uniform in `[-e, e]`: every answer equals the one of
/// the unscaled (unit-row) polytope, for `e` up to 150 (ratios of 1e300).
#[test]
fn rescaled_rows_change_no_answer() {
    let mut rng = Rng(0x5ca1e);
    for e in [6.0, 9.0, 12.0, 50.0, 150.0] {
        for seed in 0..12 {
            let (n, m) = (2 + seed as usize % 3, 12 + seed as usize % 7);
            let (h, o) = random_rows(n, m, 1000 + seed);
            let base = Polytope::new(h.clone(), o.clone()).unwrap();
            let s: Vec<f64> = (0..m).map(|_| 10f64.powf(rng.range(-e, e))).collect();
            let hs = DMatrix::from_fn(m, n, |i, j| h[(i, j)] * s[i]);
            let os = DVector::from_fn(m, |i, _| o[i] * s[i]);
            let p = Polytope::new(hs.clone(), os.clone()).unwrap();
            assert_eq!(p.n_facets(), m, "e = {e}, seed {seed}: a row was dropped");
            let dirs = DMatrix::from_fn(16, n, |_, _| rng.normal());
            let (a, b) = (base.support(&dirs).unwrap(), p.support(&dirs).unwrap());
            for k in 0..16 {
                assert!(
                    (a[k] - b[k]).abs() <= 1e-12 * a[k].abs().max(1.0),
                    "e = {e}, seed {seed}: support {} vs {}",
                    a[k],
                    b[k]
                );
            }
            let (_, ra) = base.chebyshev_center().unwrap();
            let (_, rb) = p.chebyshev_center().unwrap();
            assert!(
                (ra - rb).abs() <= 1e-12 * ra,
                "e = {e}: radius {ra} vs {rb}"
            );
            assert_eq!(
                base.minimal_indices().unwrap(),
                p.minimal_indices().unwrap(),
                "e = {e}, seed {seed}"
            );
            let pts = DMatrix::from_fn(32, n, |_, _| 1.5 * rng.normal());
            assert_eq!(
                base.contains(&pts, None).unwrap(),
                p.contains(&pts, None).unwrap()
            );
            // the LP entry point normalises in the same way
            let c = DVector::from_fn(n, |_, _| rng.normal());
            match (
                maximize(&h, &o, &c).unwrap(),
                maximize(&hs, &os, &c).unwrap(),
            ) {
                (LpOutcome::Optimal { value: va, .. }, LpOutcome::Optimal { value: vb, .. }) => {
                    assert!((va - vb).abs() <= 1e-12 * va.abs().max(1.0))
                }
                (x, y) => panic!("outcomes differ: {x:?} vs {y:?}"),
            }
        }
    }
}

/// Rows of 1e-300 and 1e300: the norm is computed without underflow/overflow of squares.
#[test]
fn extreme_row_magnitudes_are_rows() {
    for s in [1e-300, 1e-200, 1e200, 1e300] {
        let p = Polytope::new(
            dmatrix![s, 0.0; -1.0, 0.0; 0.0, s; 0.0, -1.0],
            dvector![s, 1.0, s, 1.0],
        )
        .unwrap();
        assert_eq!(p.n_facets(), 4, "scale {s}");
        assert_eq!(p.support(&dmatrix![1.0, 1.0]).unwrap()[0], 2.0, "scale {s}");
    }
}

/// `image` with entries of 1e300: a finite, bounded result, or an overflow error; never a
/// silently unbounded set, NaN rows, or a panic in `is_bounded`.
#[test]
fn image_with_huge_entries() {
    let b2 = Polytope::from_box(&dvector![-1.0, -1.0], &dvector![1.0, 1.0]).unwrap();
    let q = b2.image(&dmatrix![1e300, 2e300; 3e300, -1e300]).unwrap();
    assert_eq!(q.n_facets(), 4);
    assert!(q
        .normals()
        .iter()
        .chain(q.offsets().iter())
        .all(|v| v.is_finite()));
    assert!(q.is_bounded().unwrap());
    // the image of (1, 1) is (3e300, 2e300): inside; 2x that: outside
    assert_eq!(
        q.contains(&dmatrix![3e300, 2e300; 6e300, 4e300], None)
            .unwrap(),
        vec![true, false]
    );
    let b3 = Polytope::from_box(
        &DVector::from_element(3, -1.0),
        &DVector::from_element(3, 1.0),
    )
    .unwrap();
    let m3 = dmatrix![1e300, 2e300, 0.5e300; 3e300, -1e300, 1e300; -2e300, 1e300, 3e300];
    match b3.image(&m3) {
        Ok(q) => {
            assert!(q
                .normals()
                .iter()
                .chain(q.offsets().iter())
                .all(|v| v.is_finite()));
            assert!(q.is_bounded().unwrap());
        }
        Err(e) => assert!(matches!(e, Error::Overflow { .. }), "{e:?}"),
    }
    // offsets that cannot be represented: an overflow error
    let big = Polytope::from_box(&dvector![-1e300, -1e300], &dvector![1e300, 1e300]).unwrap();
    assert!(matches!(
        big.image(&dmatrix![1e300, 0.0; 0.0, 1e300]),
        Err(Error::Overflow { .. })
    ));
}

#[test]
fn overflow_is_an_error_everywhere() {
    let big = Polytope::from_box(&dvector![-1e308, -1e308], &dvector![1e308, 1e308]).unwrap();
    let is_overflow = |r: Result<(), Error>| matches!(r, Err(Error::Overflow { .. }));
    assert!(is_overflow(
        big.translate(&dvector![1e308, 0.0]).map(|_| ())
    ));
    assert!(is_overflow(
        big.preimage(&dmatrix![1e-10, 0.0; 0.0, 1.0], &dvector![0.0, 0.0])
            .map(|_| ())
    ));
    assert!(is_overflow(
        big.preimage(&DMatrix::identity(2, 2), &dvector![-1e308, 0.0])
            .map(|_| ())
    ));
    assert!(is_overflow(big.support(&dmatrix![1e10, 1e10]).map(|_| ())));
    assert!(is_overflow(
        big.support_with_maximizer(&dvector![1e10, 0.0]).map(|_| ())
    ));
    let zb = Zonotope::from_box(&dvector![-1e308, -1e308], &dvector![1e308, 1e308]).unwrap();
    assert!(zb.generators().iter().all(|v| v.is_finite()));
    let shift = Zonotope::new(dvector![-1e308, 0.0], DMatrix::zeros(2, 1)).unwrap();
    assert!(is_overflow(big.pontryagin_difference(&shift).map(|_| ())));
    assert!(is_overflow(
        zb.map(&dmatrix![10.0, 10.0; 0.0, 1.0]).map(|_| ())
    ));
    let far = Zonotope::new(dvector![1e308, 0.0], DMatrix::zeros(2, 0)).unwrap();
    assert!(is_overflow(far.minkowski_sum(&far).map(|_| ())));
    assert!(is_overflow(zb.support(&dmatrix![1.0, 1.0]).map(|_| ())));
    let z2 = Zonotope::new(dvector![1e308], dmatrix![1e308]).unwrap();
    assert!(is_overflow(z2.bounding_box().map(|_| ())));
    let r = maximize(
        &dmatrix![1e-300; -1.0],
        &dvector![1e300, 0.0],
        &dvector![1.0],
    );
    assert!(matches!(r, Err(Error::Overflow { .. })), "{r:?}");
}

/// Many near-parallel and dependent rows in a small dimension never index past the working
/// set's storage (the panic was `index out of bounds: the len is 9 but the index is 9`).
#[test]
fn lp_working_set_never_exceeds_the_dimension() {
    let mut rng = Rng(99);
    for _ in 0..200 {
        let n = 1 + rng.index(3);
        let m = 2 * n + rng.index(12);
        let base = rng.unit(n);
        let h = DMatrix::from_fn(m, n, |_, j| base[j] + 1e-13 * rng.normal());
        let o = DVector::from_fn(m, |_, _| 1.0 + 1e-14 * rng.normal());
        let mut hh = DMatrix::zeros(m + 2 * n, n);
        hh.rows_mut(0, m).copy_from(&h);
        let mut oo = DVector::from_element(m + 2 * n, 1.0);
        oo.rows_mut(0, m).copy_from(&o);
        for j in 0..n {
            hh[(m + j, j)] = 1.0;
            hh[(m + n + j, j)] = -1.0;
        }
        let p = Polytope::new(hh, oo).unwrap();
        assert!(p.is_bounded().unwrap());
        p.minimal_indices().unwrap();
        let dirs = DMatrix::from_fn(8, n, |_, _| rng.normal());
        p.support(&dirs).unwrap();
    }
}
