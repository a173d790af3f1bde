"""Every controller documents its own constructor, and argument errors name the class called."""

from __future__ import annotations

import inspect
import pydoc

import pytest

from rempc.controllers import CtEmpc, CtEmpcD, CtTempc, CtTempcH, CtTmpc, HorizonController, Tempc

CONTROLLERS = [CtTempc, CtTempcH, Tempc, CtEmpc, CtEmpcD, CtTmpc]


def _documented_parameters(doc: str) -> set[str]:
    """Names in the numpydoc Parameters section (``a, b : type`` lines)."""
    section = doc.split("Parameters\n----------\n", 1)[1].split("\n\n", 1)[0]
    names: set[str] = set()
    for line in section.splitlines():
        if line and not line.startswith(" "):
            names.update(n.strip() for n in line.split(" : ", 1)[0].split(","))
    return names


@pytest.mark.parametrize("cls", CONTROLLERS, ids=lambda c: c.__name__)
def test_help_shows_the_constructor_and_its_parameters(cls):
    text = pydoc.render_doc(cls, renderer=pydoc.plaintext)
    assert "Initialize self" not in text
    sig = inspect.signature(cls)
    assert list(sig.parameters)[:5] == ["model", "cost", "N", "QV", "RV"]
    assert f"{cls.__name__}(model" in text  # the class's own signature line
    # the class's own summary first, then a Parameters section covering the whole signature
    assert cls.__doc__.startswith(inspect.cleandoc(cls.__dict__["__doc__"]).split("\n")[0])
    assert _documented_parameters(cls.__doc__) == set(sig.parameters)
    assert "Parameters\n |  ----------" in text


def test_each_class_documents_its_own_defaults():
    assert "Default ``1000 · I``" in CtTempcH.__doc__
    assert "Default ``1 · I``" in CtTempc.__doc__
    assert "Unused: this controller has no offset cost" in CtEmpc.__doc__
    assert "Unused: this controller has no offset cost" in CtEmpcD.__doc__
    assert "Tracking weights of the stage cost" in CtTmpc.__doc__
    assert "Unused: the tracking weights" in CtTempc.__doc__


@pytest.mark.parametrize("cls", [*CONTROLLERS, HorizonController], ids=lambda c: c.__name__)
def test_unknown_keyword_names_the_class_called(cls, helpers):
    model, cost = helpers.random_instance(0)
    with pytest.raises(
        TypeError,
        match=rf"^{cls.__name__}\.__init__\(\) got an unexpected "
        r"keyword argument 'horizon'",
    ):
        cls(model, cost, horizon=5)
    with pytest.raises(TypeError, match=rf"^{cls.__name__}\.__init__\(\) missing 1 required"):
        cls(model)


@pytest.mark.parametrize("cls", CONTROLLERS, ids=lambda c: c.__name__)
def test_the_copied_constructor_builds_the_same_controller(cls, helpers):
    model, cost = helpers.random_instance(1)
    ctrl = cls(model, cost, N=6, feedback="deadbeat")
    assert type(ctrl) is cls and ctrl.N == 6 and ctrl.feedback is not None
    assert ctrl.offsets.shape[0] == 7
