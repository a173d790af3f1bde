//! Property tests with explicit tolerances.

mod sets_util;

use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use rempc_core::nilpotent::{deadbeat, SetRef};
use rempc_core::sets::{Polytope, Zonotope};
use rempc_core::tightening::tighten;
use sets_util::{random_polytope, samples, vertices_2d, Rng};

const CONTAIN_TOL: f64 = 1e-9;

fn zonotope(rng: &mut Rng, n: usize, p: usize, scale: f64) -> Zonotope {
    let c = DVector::from_fn(n, |_, _| scale * rng.normal());
    let g = DMatrix::from_fn(n, p, |_, _| scale * rng.normal());
    Zonotope::new(c, g).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// (P ⊖ Q) ⊕ Q ⊆ P, by sampling points of P ⊖ Q and of Q (vertices of the cube included).
    #[test]
    fn pontryagin_then_minkowski_stays_inside(seed in any::<u64>(), n in 2usize..4, extra in 4usize..20) {
        let p = random_polytope(n, 2 * n + extra, seed);
        let mut rng = Rng(seed ^ 0xabc);
        let q = zonotope(&mut rng, n, n + 1, 0.05);
        let d = p.pontryagin_difference(&q).unwrap();
        prop_assume!(!d.is_empty().unwrap());
        let (lo, hi) = d.bounding_box().unwrap();
        let cand = samples(&mut rng, lo.as_slice(), hi.as_slice(), 300);
        let inside = d.contains(&cand, Some(0.0)).unwrap();
        let pg = q.generators().ncols();
        for (r, ok) in inside.iter().enumerate() {
            if !ok { continue; }
            for _ in 0..4 {
                let xi = DVector::from_fn(pg, |_, _| if rng.uniform() < 0.5 { -1.0 } else { 1.0 });
                let z = cand.row(r).transpose() + q.center() + q.generators() * xi;
                prop_assert!(p.contains(&DMatrix::from_row_slice(1, n, z.as_slice()), Some(CONTAIN_TOL)).unwrap()[0]);
            }
        }
    }

    /// h_{Z1 ⊕ Z2} = h_{Z1} + h_{Z2} to 1e-12 relative.
    #[test]
    fn support_of_minkowski_sum_is_sum(seed in any::<u64>(), n in 1usize..7, p1 in 0usize..6, p2 in 0usize..6) {
        let mut rng = Rng(seed);
        let z1 = zonotope(&mut rng, n, p1, 1.0);
        let z2 = zonotope(&mut rng, n, p2, 3.0);
        let dirs = DMatrix::from_fn(8, n, |_, _| rng.normal());
        let s = z1.minkowski_sum(&z2).unwrap().support(&dirs).unwrap();
        let s1 = z1.support(&dirs).unwrap();
        let s2 = z2.support(&dirs).unwrap();
        for k in 0..8 {
            let scale = s1[k].abs() + s2[k].abs() + 1e-300;
            prop_assert!((s[k] - s1[k] - s2[k]).abs() <= 1e-12 * scale);
        }
    }

    /// Tightened sets are nested: Y_0 ⊇ Y_1 ⊇ … ⊇ Y_N ⊇ Y^s (offset-wise, exactly).
    #[test]
    fn tightened_sets_are_nested(seed in any::<u64>(), nx in 1usize..4, nu in 1usize..3, horizon in 0usize..10) {
        let mut rng = Rng(seed);
        let a = DMatrix::from_fn(nx, nx, |_, _| 0.5 * rng.normal());
        let b = DMatrix::from_fn(nx, nu, |_, _| rng.normal());
        let fb = match deadbeat(&a, &b) { Ok(f) => f, Err(_) => return Ok(()) };
        let ly = nx + nu;
        let mut c = DMatrix::zeros(ly, nx);
        let mut d = DMatrix::zeros(ly, nu);
        for j in 0..nx { c[(j, j)] = 1.0; }
        for j in 0..nu { d[(nx + j, j)] = 1.0; }
        let y = random_polytope(ly, 2 * ly + 6, seed ^ 1).translate(&DVector::zeros(ly)).unwrap();
        let y = Polytope::new(y.normals().clone(), y.offsets() * 100.0).unwrap();
        let w = Zonotope::from_box(&DVector::from_element(nx, -1e-3), &DVector::from_element(nx, 1e-3)).unwrap();
        match tighten(&y, SetRef::Zonotope(&w), &c, &d, &fb, horizon, 1e-4) {
            Ok(t) => {
                for j in 0..horizon {
                    for i in 0..y.n_facets() {
                        prop_assert!(t.offsets[(j + 1, i)] <= t.offsets[(j, i)]);
                    }
                }
                for i in 0..y.n_facets() {
                    prop_assert!(t.steady[i] <= t.offsets[(horizon, i)]);
                }
                prop_assert!(!t.stage(&y, horizon + 1).unwrap().is_empty().unwrap());
            }
            Err(rempc_core::Error::EmptySet { stage: Some(s), facet: Some(_), .. }) => {
                prop_assert!(s >= 1 && s <= horizon + 1);
            }
            Err(e) => prop_assert!(false, "unexpected error {e:?}"),
        }
    }

    /// Support of a 2-D polytope equals the maximum over its (brute-force) vertices.
    #[test]
    fn support_matches_vertices_2d(seed in any::<u64>(), extra in 0usize..15) {
        let p = random_polytope(2, 4 + extra, seed);
        let verts = vertices_2d(&p);
        let mut rng = Rng(seed ^ 7);
        let dirs = DMatrix::from_fn(6, 2, |_, _| rng.normal());
        let s = p.support(&dirs).unwrap();
        for k in 0..6 {
            let exact = verts.iter().map(|v| dirs[(k, 0)] * v[0] + dirs[(k, 1)] * v[1]).fold(f64::NEG_INFINITY, f64::max);
            prop_assert!((s[k] - exact).abs() <= 1e-12 * exact.abs().max(1.0), "{} vs {}", s[k], exact);
        }
    }

    /// minimal() keeps the set (sampled containment both ways) and does not depend on row order.
    #[test]
    fn minimal_keeps_set_and_is_order_independent(seed in any::<u64>(), n in 2usize..5, extra in 2usize..30) {
        let m = 2 * n + extra;
        let p = random_polytope(n, m, seed);
        let q = p.minimal().unwrap();
        let mut rng = Rng(seed ^ 3);
        let pts = samples(&mut rng, &vec![-1.2; n], &vec![1.2; n], 400);
        prop_assert_eq!(p.contains(&pts, Some(1e-12)).unwrap(), q.contains(&pts, Some(1e-12)).unwrap());
        let keep = p.minimal_indices().unwrap();
        let mut perm: Vec<usize> = (0..m).collect();
        for i in (1..m).rev() { perm.swap(i, rng.index(i + 1)); }
        let h = DMatrix::from_fn(m, n, |r, j| p.normals()[(perm[r], j)]);
        let b = DVector::from_fn(m, |r, _| p.offsets()[perm[r]]);
        let mut mapped: Vec<usize> = Polytope::new(h, b).unwrap().minimal_indices().unwrap().iter().map(|&r| perm[r]).collect();
        mapped.sort();
        prop_assert_eq!(mapped, keep);
    }
}
