"""Every public entry point validates its arguments in one way (rempc._validate) and raises
a typed error naming the argument: wrong Python types are ArgumentTypeError (an
InvalidArgumentError and a TypeError), wrong shapes, dtypes and non-finite values
DimensionError, out-of-range values InvalidArgumentError."""

from __future__ import annotations

import numpy as np
import pytest

import rempc
from rempc.controllers import CtTempc


@pytest.fixture
def controller(helpers):
    model, cost = helpers.random_instance(3)
    return CtTempc(model, cost, N=5)


@pytest.mark.parametrize("bad", [
    1j * np.ones(3), np.ones(3, complex), "abc", [[1.0, 2.0], [3.0]], [1.0, None, 2.0],
    np.array([1.0, np.nan, 0.0]), [object()], None,
])
def test_step_state_is_checked(controller, bad):
    n = controller.model.n
    x = bad if not isinstance(bad, np.ndarray) or bad.shape != (3,) else np.resize(bad, n)
    with pytest.raises(rempc.DimensionError, match="x"):
        controller.step(x, [0.1])


@pytest.mark.parametrize("bad", [[0.1j], "a", [[0.1], [0.2, 0.3]], [np.inf], [0.1, 0.2]])
def test_step_parameters_are_checked(controller, bad):
    with pytest.raises(rempc.DimensionError, match="p"):
        controller.step(np.zeros(controller.model.n), bad)


def test_complex_state_is_no_warning_and_no_solve(controller):
    x = np.zeros(controller.model.n, complex)
    with pytest.raises(rempc.DimensionError, match="complex"):
        controller.step(x, [0.1])


@pytest.mark.parametrize(("kw", "exc"), [
    ({"N": None}, rempc.ArgumentTypeError), ({"N": 2.5}, rempc.ArgumentTypeError),
    ({"N": "10"}, rempc.ArgumentTypeError), ({"N": True}, rempc.ArgumentTypeError),
    ({"N": 1}, rempc.InvalidArgumentError), ({"N": 10**9}, rempc.InvalidArgumentError),
    ({"max_iter": -1}, rempc.InvalidArgumentError), ({"max_iter": 1.5}, rempc.ArgumentTypeError),
    ({"tol": "a"}, rempc.ArgumentTypeError), ({"tol": -1.0}, rempc.InvalidArgumentError),
    ({"tol": np.nan}, rempc.InvalidArgumentError), ({"eps": 1j}, rempc.ArgumentTypeError),
    ({"soft_penalty": 0.0}, rempc.InvalidArgumentError),
    ({"time_limit_s": "1"}, rempc.ArgumentTypeError),
    ({"backend": 3}, rempc.ArgumentTypeError), ({"qp_method": "x"}, rempc.InvalidArgumentError),
    ({"N_np": 0.5}, rempc.ArgumentTypeError),
])
def test_controller_arguments_are_typed_errors_naming_the_argument(helpers, kw, exc):
    model, cost = helpers.random_instance(3)
    name = next(iter(kw))
    with pytest.raises(exc, match=name):
        CtTempc(model, cost, **{"N": 5, **kw})


def test_argument_type_error_is_both_typed_and_a_type_error():
    assert issubclass(rempc.ArgumentTypeError, rempc.InvalidArgumentError)
    assert issubclass(rempc.ArgumentTypeError, TypeError)
    assert issubclass(rempc.ArgumentTypeError, rempc.RempcError)


@pytest.mark.parametrize(("call", "name"), [
    (lambda: rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0], 0.0)], None), "n_params"),
    (lambda: rempc.ResidualCost([rempc.QuadraticResidual.affine([1.0], 0.0)], 1.5), "n_params"),
    (lambda: rempc.ResidualCost(None, 1), "residuals"),
    (lambda: rempc.ResidualCost("ab", 1), "residuals"),
    (lambda: rempc.QuadraticResidual.affine([1.0], "b"), "b"),
    (lambda: rempc.QuadraticResidual.affine([1.0], 0.0, param=1.5), "param"),
    (lambda: rempc.QuadraticResidual.affine([1.0], 0.0, weight=None), "weight"),
    (lambda: rempc.QuadraticResidual([[1.0, 2.0], [3.0]], [1.0, 2.0], 0.0), "Q"),
    (lambda: rempc.QuadraticResidual(np.eye(2), [1.0, 2.0], 1j), "c"),
    (lambda: rempc.Polytope.box([0.0], [1.0]).contains([0.5], tol="a"), "tol"),
    (lambda: rempc.Polytope.box([0.0], [1.0]).contains([0.5], tol=1j), "tol"),
])
def test_cost_and_set_scalars_are_typed(call, name):
    with pytest.raises(rempc.RempcError, match=name):
        call()


def test_tighten_scalars_are_typed():
    A, B = np.array([[0.5]]), np.array([[1.0]])
    F = rempc.nilpotent_feedback(A, B)
    Y = rempc.Polytope.box([-1.0, -1.0], [1.0, 1.0])
    C, D = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    W = rempc.Zonotope.box([-0.1], [0.1])
    for N, exc in [(None, rempc.ArgumentTypeError), (1.5, rempc.ArgumentTypeError),
                   (-1, rempc.InvalidArgumentError), (10**9, rempc.InvalidArgumentError),
                   (10**30, rempc.InvalidArgumentError)]:
        with pytest.raises(exc, match="N"):
            rempc.tighten(Y, W, C, D, F, N=N)
    with pytest.raises(rempc.ArgumentTypeError, match="eps"):
        rempc.tighten(Y, W, C, D, F, N=3, eps="a")
    with pytest.raises(rempc.ArgumentTypeError, match="Y"):
        rempc.tighten([[1.0]], W, C, D, F, N=3)


def test_huge_horizon_of_a_controller_is_refused_not_aborted(helpers):
    """CtTempc(model, cost, N=10**9) used to die with SIGABRT; now a typed error."""
    model, cost = helpers.random_instance(3)
    with pytest.raises(rempc.InvalidArgumentError, match="N"):
        CtTempc(model, cost, N=10**9)
