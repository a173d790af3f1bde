"""Properties of the paper's random power reference."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rempc
from rempc.experiments.reference import random_power_reference, step_reference


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), duration=st.floats(5.0, 300.0))
def test_bounds_steps_and_holding(seed, duration):
    p = random_power_reference(duration, seed=seed)
    assert p.shape == (round(duration / 0.1),)
    assert np.all(p >= 20.0) and np.all(p <= 57.0)
    d = np.diff(p)
    assert np.all(np.abs(d) <= 20.0 + 1e-12)
    changes = np.flatnonzero(d != 0.0) + 1
    assert np.all(changes % 50 == 0), "levels change only every 5 s"


def test_same_seed_same_reference_and_different_seed_differs():
    a = random_power_reference(60.0, seed=7)
    b = random_power_reference(60.0, seed=7)
    c = random_power_reference(60.0, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_levels_cover_the_range():
    p = random_power_reference(5000.0, seed=3)
    levels = p[::50]
    assert levels.min() < 25.0 and levels.max() > 52.0
    assert np.abs(np.diff(levels)).max() > 15.0


def test_bad_arguments_are_named():
    with pytest.raises(rempc.InvalidArgumentError, match="duration_s"):
        random_power_reference(-1.0)
    with pytest.raises(rempc.InvalidArgumentError, match="start_kw"):
        random_power_reference(10.0, start_kw=80.0)
    with pytest.raises(ValueError, match="lo_kw"):
        random_power_reference(10.0, lo_kw=60.0, hi_kw=20.0)


def test_step_reference_is_the_fig2_request():
    p = step_reference(30.0)
    assert p.shape == (300,)
    assert np.all(p[:100] == 20.0) and np.all(p[100:] == 57.0)
