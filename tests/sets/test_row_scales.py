"""Scale-relative exactness: rows of any scale, side by side, agree with scipy's HiGHS on the
row-normalised data; overflow and an empty irredundant form are typed errors."""

from __future__ import annotations

import numpy as np
import pytest

import rempc


def test_the_issue_box_with_a_1e12_row_ratio():
    P = rempc.Polytope([[1e6, 0], [-1e-6, 0], [0, 1], [0, -1]], [1e6, 1e-6, 1, 1])
    assert P.support([-1.0, 0.0]) == 1.0
    assert P.is_bounded()
    assert not P.contains([-5.0, 0.0])
    assert P.minimal_indices() == [0, 1, 2, 3]


@pytest.mark.parametrize("exponent", [6, 9, 12, 50])
@pytest.mark.parametrize("seed", range(8))
def test_mixed_row_scales_agree_with_highs_on_normalised_rows(seed, exponent, random_polytope, ref):
    n, m = 2 + seed % 3, 10 + seed
    H, h = random_polytope(seed, n, m)
    rng = np.random.default_rng(seed)
    s = 10.0 ** rng.uniform(-exponent, exponent, size=m)
    P = rempc.Polytope(H * s[:, None], h * s)
    norms = np.linalg.norm(H, axis=1)
    Hn, hn = H / norms[:, None], h / norms  # the row-normalised data HiGHS sees
    A = rng.normal(size=(8, n))
    got = P.support(A)
    for k in range(8):
        assert got[k] == pytest.approx(ref.support(Hn, hn, A[k]), rel=1e-8, abs=1e-9)
    _c, r = P.chebyshev_center()
    assert r == pytest.approx(ref.chebyshev(Hn, hn)[1], rel=1e-8)
    assert P.minimal_indices() == ref.irredundant(Hn, hn)


def test_minimal_of_an_empty_polytope_raises_with_certificate():
    E = rempc.Polytope([[1.0, 0], [-1.0, 0], [0, 1.0], [0, -1.0]], [-1.0, -1.0, 5.0, 5.0])
    for call in (E.minimal, E.minimal_indices):
        with pytest.raises(rempc.EmptySetError) as info:
            call()
        y = np.asarray(info.value.certificate)
        assert np.all(y >= 0) and y @ E.h < 0
        np.testing.assert_allclose(y @ E.H, 0.0, atol=1e-12)


def test_image_with_huge_entries_is_bounded_or_an_overflow_error():
    box = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
    Q = box.image([[1e300, 2e300], [3e300, -1e300]])
    assert Q.H.shape == (4, 2) and np.all(np.isfinite(Q.h))
    assert Q.is_bounded()
    assert list(Q.contains([[3e300, 2e300], [6e300, 4e300]])) == [True, False]
    big = rempc.Polytope.box([-1e300, -1e300], [1e300, 1e300])
    with pytest.raises(rempc.NumericRangeError, match="overflow"):
        big.image([[1e300, 0.0], [0.0, 1e300]])
    with pytest.raises(OverflowError):  # the builtin it also is
        rempc.Polytope.box([-1e308, -1e308], [1e308, 1e308]).translate([1e308, 0.0])
