"""PNG plots and the docstring examples of rempc.engine."""

import doctest
import importlib

import numpy as np
import pytest

MODULES = [
    "rempc.engine._genset",
    "rempc.engine._reduce",
    "rempc.engine._afr",
    "rempc.engine._constraints",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0


def test_step_response_png(tmp_path, genset, reduced):
    from rempc.engine import plots

    path = tmp_path / "step.png"
    d = plots.step_response(genset, path, reduced, du=(0.02, 0.0, 0.0), t_end=2.0)
    assert path.stat().st_size > 10_000
    # the reduced nonlinear model follows the full one closely, the linear one roughly
    err_red = np.abs(d["full"] - d["reduced"]).max(axis=0)
    move = np.abs(d["full"][-1] - d["full"][0])
    assert err_red[0] < 0.05 * move[0] and err_red[1] < 0.1 * move[1]


def test_steady_state_maps_png(tmp_path, genset):
    from rempc.engine import plots

    path = tmp_path / "maps.png"
    d = plots.steady_state_maps(genset, path, powers_kw=[20.0, 57.0], speeds_rpm=[1500.0, 2500.0])
    assert path.stat().st_size > 10_000
    assert np.all(np.isfinite(d["bsfc"])) and d["bsfc"].shape == (2, 2)
    assert d["optimal_speed_rpm"][1] > d["optimal_speed_rpm"][0]
