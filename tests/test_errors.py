"""The exception hierarchy: every leaf is a RempcError and the builtin a caller expects."""

import pytest

import rempc
from rempc import errors


@pytest.mark.parametrize(
    ("cls", "builtin"),
    [
        (rempc.DimensionError, ValueError),
        (rempc.InvalidArgumentError, ValueError),
        (rempc.DomainError, ValueError),
        (rempc.EmptySetError, ValueError),
        (rempc.UnboundedError, ValueError),
        (rempc.SolverError, RuntimeError),
        (rempc.InfeasibleError, RuntimeError),
    ],
)
def test_leaves_subclass_root_and_builtin(cls, builtin):
    assert issubclass(cls, rempc.RempcError)
    assert issubclass(cls, builtin)
    assert not issubclass(rempc.RempcError, builtin)


def test_empty_set_error_carries_stage_and_facet():
    e = rempc.EmptySetError("stage 3 empty", stage=3, facet=7, certificate=[1.0, 1.0])
    assert (e.stage, e.facet, e.certificate) == (3, 7, [1.0, 1.0])
    assert str(e) == "stage 3 empty"


def test_raise_dimension_message_names_argument():
    with pytest.raises(rempc.DimensionError, match=r"H: expected \(m, n\), got \(3,\)"):
        errors.raise_dimension("H", "(m, n)", "(3,)")
