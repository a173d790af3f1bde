"""LinearModel: validation, offsets, slew augmentation, python-control import."""

from __future__ import annotations

import numpy as np
import pytest

import rempc
from rempc import DimensionError, InvalidArgumentError, LinearModel


def _parts():
    A = np.array([[1.0, 0.1], [0.0, 0.9]])
    B = np.array([[0.0, 0.1], [0.2, 0.0]])
    C = np.vstack([np.eye(2), np.zeros((2, 2))])
    D = np.vstack([np.zeros((2, 2)), np.eye(2)])
    Y = rempc.Polytope.box([-1.0, -2.0, -3.0, -4.0], [1.0, 2.0, 3.0, 4.0])
    return A, B, C, D, Y


@pytest.mark.parametrize(
    "which, bad, needle",
    [
        ("A", np.ones((2, 3)), "A: expected a square"),
        ("B", np.ones((3, 2)), "B: expected shape (2, ?)"),
        ("C", np.ones((4, 3)), "C: expected shape (?, 2)"),
        ("D", np.ones((4, 3)), "D: expected shape (4, 2)"),
        ("A", np.array([[1.0, np.nan], [0.0, 1.0]]), "A: expected finite"),
    ],
)
def test_shape_errors_name_the_argument(which, bad, needle):
    A, B, C, D, Y = _parts()
    args = dict(A=A, B=B, C=C, D=D)
    args[which] = bad
    with pytest.raises(
        DimensionError, match=needle.replace("(", r"\(").replace(")", r"\)").replace("?", r"\?")
    ):
        LinearModel(args["A"], args["B"], args["C"], args["D"], Y, dt=0.1)


def test_offsets_and_names_are_validated():
    A, B, C, D, Y = _parts()
    with pytest.raises(DimensionError, match="x_offset"):
        LinearModel(A, B, C, D, Y, dt=0.1, x_offset=[1.0])
    with pytest.raises(DimensionError, match="u_names"):
        LinearModel(A, B, C, D, Y, dt=0.1, u_names=["a"])
    with pytest.raises(InvalidArgumentError, match="dt"):
        LinearModel(A, B, C, D, Y, dt=0.0)
    with pytest.raises(DimensionError, match="Y"):
        LinearModel(A, B, C, D, rempc.Polytope.box([-1.0], [1.0]), dt=0.1)
    with pytest.raises(DimensionError, match="W"):
        LinearModel(A, B, C, D, Y, rempc.Zonotope.box([-1.0], [1.0]), dt=0.1)
    with pytest.raises(InvalidArgumentError, match="W"):
        LinearModel(A, B, C, D, Y, "box", dt=0.1)


def test_zero_disturbance_is_nominal():
    A, B, C, D, Y = _parts()
    assert LinearModel(A, B, C, D, Y, None, dt=0.1).is_nominal
    assert LinearModel(A, B, C, D, Y, rempc.Zonotope.box([0.0, 0.0], [0.0, 0.0]), dt=0.1).is_nominal
    assert not LinearModel(
        A, B, C, D, Y, rempc.Zonotope.box([-1e-3, 0.0], [1e-3, 0.0]), dt=0.1
    ).is_nominal


def test_absolute_units_through_offsets():
    A, B, C, D, Y = _parts()
    xo, uo = np.array([10.0, 20.0]), np.array([1.0, 2.0])
    yo = C @ xo + D @ uo
    mdl = LinearModel(A, B, C, D, Y, dt=0.1, x_offset=xo, u_offset=uo, y_offset=yo)
    x, u = np.array([10.5, 19.0]), np.array([1.5, 2.5])
    assert np.allclose(mdl.output(x, u), C @ x + D @ u)  # linear outputs: exact
    assert np.allclose(mdl.next_state(x, u), A @ (x - xo) + B @ (u - uo) + xo)
    # Y in model coordinates: y_abs in Y  <=>  y_dev in Y_model
    Ym = mdl.Y_model
    ydev = C @ (x - xo) + D @ (u - uo)
    assert np.all(np.asarray(Ym.H) @ ydev <= np.asarray(Ym.h) + 1e-12) == bool(
        np.all(np.asarray(Y.H) @ mdl.output(x, u) <= np.asarray(Y.h) + 1e-12)
    )


def test_augment_slew_structure():
    A, B, C, D, Y = _parts()
    W = rempc.Zonotope.box([-0.1, -0.2], [0.1, 0.2])
    mdl = LinearModel(A, B, C, D, Y, W, dt=0.1, u_names=["a", "b"], u_offset=[1.0, 2.0])
    aug = mdl.augment_slew(["b"], [0.5])
    assert (aug.n, aug.m, aug.l, aug.n_physical) == (4, 2, 5, 2)
    rng = np.random.default_rng(1)
    x, up, u = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    xt = np.concatenate([x, up])
    assert np.allclose(aug.A @ xt + aug.B @ u, np.concatenate([A @ x + B @ u, u]))
    y = aug.C @ xt + aug.D @ u
    assert np.allclose(y[:4], C @ x + D @ u) and np.isclose(y[4], u[1] - up[1])
    # the slew row is bounded by ±0.5 and nothing else changed
    lo, hi = (np.asarray(v) for v in aug.Y.bounding_box())
    assert np.allclose(lo, [-1, -2, -3, -4, -0.5]) and np.allclose(hi, [1, 2, 3, 4, 0.5])
    # W acts on the physical states only
    G = np.asarray(aug.W.generators)
    assert np.allclose(G[2:], 0.0) and np.allclose(np.abs(G[:2]).sum(axis=1), [0.1, 0.2])
    assert aug.x_names[2:] == ("a_prev", "b_prev") and aug.y_names[-1] == "d_b"
    assert np.allclose(aug.x_offset, [0, 0, 1, 2])
    with pytest.raises(InvalidArgumentError):
        aug.augment_slew([0], [1.0])
    with pytest.raises(InvalidArgumentError):
        mdl.augment_slew(["c"], [1.0])
    with pytest.raises(InvalidArgumentError):
        mdl.augment_slew([0], [-1.0])


def test_from_statespace_duck_typed():
    """Any object with A, B, C, D and dt (python-control's StateSpace, scipy's dlti-like
    records): runs without python-control, which no test extra installs."""
    from types import SimpleNamespace

    A, B, C, D, Y = _parts()
    mdl = LinearModel.from_statespace(SimpleNamespace(A=A, B=B, C=C, D=D, dt=0.1), Y)
    assert np.array_equal(mdl.A, A) and np.array_equal(mdl.D, D)
    assert mdl.dt == 0.1 and mdl.n == 2
    for dt in (0, None):
        with pytest.raises(InvalidArgumentError, match="discrete"):
            LinearModel.from_statespace(SimpleNamespace(A=A, B=B, C=C, D=D, dt=dt), Y)


def test_from_statespace():
    control = pytest.importorskip("control")
    A, B, C, D, Y = _parts()
    sys = control.ss(A, B, C, D, 0.1)
    mdl = LinearModel.from_statespace(sys, Y)
    assert np.allclose(mdl.A, A) and mdl.dt == 0.1 and mdl.n == 2
    with pytest.raises(InvalidArgumentError, match="discrete"):
        LinearModel.from_statespace(control.ss(A, B, C, D), Y)
