//! Every malformed input is an `Err`, never a panic: wrong shapes, NaN/inf,
//! lo > hi, empty batches and zero dimensions, for every public entry point.

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use rempc_core::lp::maximize;
use rempc_core::nilpotent::{deadbeat, optimal, total_tightening, NilpotentFeedback, SetRef};
use rempc_core::sets::{Polytope, Zonotope};
use rempc_core::settings::Tolerances;
use rempc_core::tightening::tighten;
use rempc_core::Error;

fn is_dim<T: std::fmt::Debug>(r: rempc_core::Result<T>) -> bool {
    matches!(r, Err(Error::DimensionMismatch { .. }))
}
fn is_nonfinite<T: std::fmt::Debug>(r: rempc_core::Result<T>) -> bool {
    matches!(r, Err(Error::NonFinite { .. }))
}
fn is_invalid<T: std::fmt::Debug>(r: rempc_core::Result<T>) -> bool {
    matches!(r, Err(Error::InvalidArgument { .. }))
}

fn unit_box(n: usize) -> Polytope {
    Polytope::from_box(
        &DVector::from_element(n, -1.0),
        &DVector::from_element(n, 1.0),
    )
    .unwrap()
}

#[test]
fn polytope_construction() {
    assert!(is_dim(Polytope::new(
        DMatrix::zeros(2, 0),
        DVector::zeros(2)
    )));
    assert!(is_dim(Polytope::new(
        DMatrix::zeros(2, 2),
        DVector::zeros(3)
    )));
    assert!(is_nonfinite(Polytope::new(
        dmatrix![1.0, f64::NAN],
        dvector![1.0]
    )));
    assert!(is_nonfinite(Polytope::new(
        dmatrix![1.0, 0.0],
        dvector![f64::INFINITY]
    )));
    assert!(is_nonfinite(Polytope::new(
        dmatrix![f64::NEG_INFINITY, 0.0],
        dvector![1.0]
    )));
    let bad = Tolerances {
        feasibility: -1.0,
        ..Tolerances::default()
    };
    assert!(is_invalid(Polytope::with_tolerances(
        dmatrix![1.0],
        dvector![1.0],
        bad
    )));
    let bad = Tolerances {
        redundancy: f64::NAN,
        ..Tolerances::default()
    };
    assert!(is_invalid(Polytope::with_tolerances(
        dmatrix![1.0],
        dvector![1.0],
        bad
    )));
    // zero rows only: fine (whole space) — not an error
    assert_eq!(
        Polytope::new(DMatrix::zeros(3, 2), DVector::zeros(3))
            .unwrap()
            .n_facets(),
        0
    );
    // no rows at all is R^n
    assert_eq!(
        Polytope::new(DMatrix::zeros(0, 2), DVector::zeros(0))
            .unwrap()
            .n_facets(),
        0
    );
    assert!(is_dim(Polytope::universe(0)));
}

#[test]
fn boxes() {
    assert!(is_invalid(Polytope::from_box(
        &dvector![1.0, 0.0],
        &dvector![0.0, 1.0]
    )));
    assert!(is_invalid(Zonotope::from_box(
        &dvector![1.0],
        &dvector![0.0]
    )));
    assert!(is_dim(Polytope::from_box(
        &dvector![0.0],
        &dvector![1.0, 2.0]
    )));
    assert!(is_dim(Polytope::from_box(
        &DVector::zeros(0),
        &DVector::zeros(0)
    )));
    assert!(is_nonfinite(Polytope::from_box(
        &dvector![f64::NAN],
        &dvector![1.0]
    )));
    assert!(is_nonfinite(Zonotope::from_box(
        &dvector![0.0],
        &dvector![f64::INFINITY]
    )));
}

#[test]
fn polytope_methods() {
    let p = unit_box(2);
    assert!(is_dim(p.support(&DMatrix::zeros(1, 3))));
    assert!(is_nonfinite(p.support(&dmatrix![f64::NAN, 0.0])));
    // empty batch is fine and returns an empty result
    assert_eq!(p.support(&DMatrix::zeros(0, 2)).unwrap().len(), 0);
    assert_eq!(p.contains(&DMatrix::zeros(0, 2), None).unwrap().len(), 0);
    assert!(is_dim(p.support_with_maximizer(&dvector![1.0])));
    assert!(is_nonfinite(
        p.support_with_maximizer(&dvector![1.0, f64::INFINITY])
    ));
    assert!(is_dim(p.contains(&DMatrix::zeros(2, 3), None)));
    assert!(is_nonfinite(p.contains(&dmatrix![f64::NAN, 0.0], None)));
    assert!(is_invalid(p.contains(&dmatrix![0.0, 0.0], Some(-1.0))));
    assert!(is_invalid(p.contains(&dmatrix![0.0, 0.0], Some(f64::NAN))));
    assert!(is_dim(p.pontryagin_difference(&unit_box(3))));
    assert!(is_dim(p.intersect(&unit_box(3))));
    assert!(is_dim(
        p.preimage(&DMatrix::zeros(3, 2), &DVector::zeros(2))
    ));
    assert!(is_dim(
        p.preimage(&DMatrix::zeros(2, 0), &DVector::zeros(2))
    ));
    assert!(is_dim(
        p.preimage(&DMatrix::identity(2, 2), &DVector::zeros(3))
    ));
    assert!(is_nonfinite(p.preimage(
        &dmatrix![f64::NAN, 0.0; 0.0, 1.0],
        &DVector::zeros(2)
    )));
    assert!(is_dim(p.image(&DMatrix::identity(2, 3))));
    // a singular map is no longer an error: its image is flat (here the point {0})
    let z = p.image(&DMatrix::zeros(2, 2)).unwrap();
    assert_eq!(
        z.bounding_box().unwrap(),
        (DVector::zeros(2), DVector::zeros(2))
    );
    assert!(is_nonfinite(
        p.image(&dmatrix![f64::INFINITY, 0.0; 0.0, 1.0])
    ));
    assert!(is_dim(p.translate(&DVector::zeros(1))));
    assert!(is_nonfinite(p.translate(&dvector![f64::NAN, 0.0])));
    assert!(is_dim(p.contains_set(&unit_box(1))));
    let z3 = Zonotope::from_box(&DVector::zeros(3), &DVector::zeros(3)).unwrap();
    assert!(is_dim(p.contains_set(&z3)));
    assert!(is_dim(p.pontryagin_difference(&z3)));
}

#[test]
fn zonotope_methods() {
    assert!(is_dim(Zonotope::new(
        DVector::zeros(0),
        DMatrix::zeros(0, 0)
    )));
    assert!(is_dim(Zonotope::new(
        DVector::zeros(2),
        DMatrix::zeros(3, 1)
    )));
    assert!(is_nonfinite(Zonotope::new(
        dvector![f64::NAN],
        DMatrix::zeros(1, 1)
    )));
    assert!(is_nonfinite(Zonotope::new(
        dvector![0.0],
        dmatrix![f64::INFINITY]
    )));
    let z = Zonotope::from_box(&dvector![-1.0, -1.0], &dvector![1.0, 1.0]).unwrap();
    assert!(is_dim(z.support(&DMatrix::zeros(1, 3))));
    assert!(is_nonfinite(z.support(&dmatrix![f64::NAN, 0.0])));
    assert_eq!(z.support(&DMatrix::zeros(0, 2)).unwrap().len(), 0);
    assert!(is_dim(z.map(&DMatrix::zeros(2, 3))));
    assert!(is_dim(z.map(&DMatrix::zeros(0, 2))));
    assert!(is_nonfinite(z.map(&dmatrix![f64::NAN, 0.0])));
    let z3 = Zonotope::from_box(&DVector::zeros(3), &DVector::zeros(3)).unwrap();
    assert!(is_dim(z.minkowski_sum(&z3)));
    let z5 = Zonotope::new(DVector::zeros(5), DMatrix::identity(5, 5)).unwrap();
    assert!(is_invalid(z5.to_polytope()));
}

#[test]
fn lp_entry() {
    assert!(is_dim(maximize(
        &DMatrix::zeros(2, 2),
        &DVector::zeros(1),
        &DVector::zeros(2)
    )));
    assert!(is_dim(maximize(
        &DMatrix::zeros(2, 2),
        &DVector::zeros(2),
        &DVector::zeros(3)
    )));
    assert!(is_nonfinite(maximize(
        &dmatrix![1.0],
        &dvector![1.0],
        &dvector![f64::NAN]
    )));
}

#[test]
fn nilpotent_entries() {
    let a = dmatrix![1.0, 0.1; 0.0, 1.0];
    let b = dmatrix![0.0; 0.1];
    assert!(is_dim(deadbeat(&DMatrix::zeros(2, 3), &b)));
    assert!(is_dim(deadbeat(
        &DMatrix::zeros(0, 0),
        &DMatrix::zeros(0, 1)
    )));
    assert!(is_dim(deadbeat(&a, &DMatrix::zeros(3, 1))));
    assert!(is_dim(deadbeat(&a, &DMatrix::zeros(2, 0))));
    assert!(is_nonfinite(deadbeat(
        &dmatrix![f64::NAN, 0.0; 0.0, 1.0],
        &b
    )));
    assert!(is_nonfinite(deadbeat(&a, &dmatrix![0.0; f64::INFINITY])));
    assert!(is_invalid(deadbeat(&a, &DMatrix::zeros(2, 1))));
    let c = DMatrix::identity(2, 2);
    let d = DMatrix::zeros(2, 1);
    let y = unit_box(2);
    let w = Zonotope::from_box(&dvector![-0.01, -0.01], &dvector![0.01, 0.01]).unwrap();
    let wr = SetRef::Zonotope(&w);
    assert!(is_dim(optimal(
        &a,
        &b,
        &DMatrix::identity(3, 2),
        &d,
        &y,
        wr,
        2,
        None
    )));
    assert!(is_dim(optimal(
        &a,
        &b,
        &c,
        &DMatrix::zeros(2, 2),
        &y,
        wr,
        2,
        None
    )));
    assert!(is_dim(optimal(&a, &b, &c, &d, &unit_box(3), wr, 2, None)));
    let w3 = Zonotope::from_box(&DVector::zeros(3), &DVector::zeros(3)).unwrap();
    assert!(is_dim(optimal(
        &a,
        &b,
        &c,
        &d,
        &y,
        SetRef::Zonotope(&w3),
        2,
        None
    )));
    assert!(is_invalid(optimal(&a, &b, &c, &d, &y, wr, 0, None)));
    assert!(is_invalid(optimal(&a, &b, &c, &d, &y, wr, 1, None)));
    assert!(is_dim(optimal(
        &a,
        &b,
        &c,
        &d,
        &y,
        wr,
        2,
        Some(&dvector![1.0])
    )));
    assert!(is_invalid(optimal(
        &a,
        &b,
        &c,
        &d,
        &y,
        wr,
        2,
        Some(&dvector![1.0, -1.0, 1.0, 1.0])
    )));
    assert!(is_nonfinite(optimal(
        &a,
        &b,
        &c,
        &d,
        &y,
        wr,
        2,
        Some(&dvector![1.0, f64::NAN, 1.0, 1.0])
    )));
    assert!(is_nonfinite(optimal(
        &a,
        &b,
        &dmatrix![f64::NAN, 0.0; 0.0, 1.0],
        &d,
        &y,
        wr,
        2,
        None
    )));
    let empty = Polytope::new(dmatrix![1.0, 0.0; -1.0, 0.0], dvector![-1.0, -1.0]).unwrap();
    assert!(matches!(
        optimal(&a, &b, &c, &d, &empty, wr, 2, None),
        Err(Error::EmptySet { .. })
    ));
    let unbounded_w = Polytope::new(dmatrix![1.0, 0.0], dvector![1.0]).unwrap();
    assert!(is_invalid(optimal(
        &a,
        &b,
        &c,
        &d,
        &y,
        SetRef::Polytope(&unbounded_w),
        2,
        None
    )));
    let fb = deadbeat(&a, &b).unwrap();
    assert!(is_dim(total_tightening(
        &fb,
        &DMatrix::identity(3, 2),
        &d,
        &y,
        wr,
        None
    )));
    // feedback constructor
    assert!(is_dim(NilpotentFeedback::new(&a, &b, vec![], vec![])));
    assert!(is_dim(NilpotentFeedback::new(
        &a,
        &b,
        vec![DMatrix::identity(2, 2), DMatrix::zeros(3, 3)],
        vec![DMatrix::zeros(1, 2)]
    )));
    assert!(is_dim(NilpotentFeedback::new(
        &a,
        &b,
        vec![DMatrix::identity(2, 2), DMatrix::zeros(2, 2)],
        vec![DMatrix::zeros(2, 2)]
    )));
    assert!(is_nonfinite(NilpotentFeedback::new(
        &a,
        &b,
        vec![DMatrix::identity(2, 2), DMatrix::zeros(2, 2)],
        vec![dmatrix![f64::NAN, 0.0]]
    )));
    assert!(is_invalid(NilpotentFeedback::new(
        &a,
        &b,
        vec![DMatrix::zeros(2, 2), DMatrix::zeros(2, 2)],
        vec![DMatrix::zeros(1, 2)]
    )));
}

#[test]
fn tighten_entries() {
    let a = dmatrix![1.0, 0.1; 0.0, 1.0];
    let b = dmatrix![0.0; 0.1];
    let fb = deadbeat(&a, &b).unwrap();
    let c = DMatrix::identity(2, 2);
    let d = DMatrix::zeros(2, 1);
    let y = unit_box(2);
    let w = Zonotope::from_box(&dvector![-0.01, -0.01], &dvector![0.01, 0.01]).unwrap();
    let wr = SetRef::Zonotope(&w);
    assert!(is_dim(tighten(
        &y,
        wr,
        &DMatrix::identity(3, 2),
        &d,
        &fb,
        5,
        0.0
    )));
    assert!(is_dim(tighten(
        &y,
        wr,
        &c,
        &DMatrix::zeros(2, 2),
        &fb,
        5,
        0.0
    )));
    assert!(is_nonfinite(tighten(
        &y,
        wr,
        &dmatrix![f64::NAN, 0.0; 0.0, 1.0],
        &d,
        &fb,
        5,
        0.0
    )));
    assert!(is_nonfinite(tighten(
        &y,
        wr,
        &c,
        &dmatrix![f64::INFINITY; 0.0],
        &fb,
        5,
        0.0
    )));
    assert!(is_invalid(tighten(&y, wr, &c, &d, &fb, 5, f64::INFINITY)));
    let t = tighten(&y, wr, &c, &d, &fb, 5, 0.0).unwrap();
    assert!(is_dim(t.stage(&unit_box(3), 0)));
    assert!(is_invalid(t.stage(&y, 7)));
    // horizon 0 is allowed: only Y_0 and Y^s
    let t0 = tighten(&y, wr, &c, &d, &fb, 0, 0.0).unwrap();
    assert_eq!(t0.offsets.nrows(), 1);
    // an unbounded polytopic W empties the first stage with a clear error
    let half = Polytope::new(dmatrix![1.0, 0.0], dvector![1.0]).unwrap();
    assert!(matches!(
        tighten(&y, SetRef::Polytope(&half), &c, &d, &fb, 5, 0.0),
        Err(Error::EmptySet { stage: Some(1), .. })
    ));
}

/// A size argument whose workspace exceeds the stated limit is an error before anything is
/// allocated (N = 10⁹ used to abort the process: "memory allocation of 48000000048 bytes
/// failed").
#[test]
fn huge_horizons_are_refused_before_allocating() {
    let a = nalgebra::dmatrix![0.5];
    let b = nalgebra::dmatrix![1.0];
    let fb = deadbeat(&a, &b).unwrap();
    let y = unit_box(2);
    let w = Zonotope::from_box(&dvector![-0.1], &dvector![0.1]).unwrap();
    let (c, d) = (nalgebra::dmatrix![1.0; 0.0], nalgebra::dmatrix![0.0; 1.0]);
    for n in [1_000_000_000usize, usize::MAX / 2, usize::MAX] {
        let r = tighten(&y, SetRef::Zonotope(&w), &c, &d, &fb, n, 0.0);
        match r {
            Err(Error::TooLarge {
                what, value, limit, ..
            }) => {
                assert_eq!((what.as_str(), value), ("N", n));
                assert_eq!(limit, rempc_core::MAX_WORKSPACE_BYTES);
            }
            other => panic!("N = {n}: expected TooLarge, got {:?}", other.map(|_| ())),
        }
    }
    // a long but affordable horizon still works
    assert!(tighten(&y, SetRef::Zonotope(&w), &c, &d, &fb, 100_000, 0.0).is_ok());
}
