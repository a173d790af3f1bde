"""Run the numpydoc Examples of every rempc module (native module included) and of the
scripts in examples/ as doctests, and the ``>>>`` examples of the README and docs/*.md.

New modules are picked up automatically: every module under the rempc package is walked, and
every script in examples/ is loaded (not run: its ``main`` is behind ``__name__``).
"""

from __future__ import annotations

import doctest
import importlib
import importlib.util
import pkgutil
from pathlib import Path

import numpy as np
import pytest

import rempc


def _module_names():
    names = ["rempc"]
    for info in pkgutil.walk_packages(rempc.__path__, prefix="rempc."):
        if info.name.endswith("__main__"):
            continue
        names.append(info.name)
    return sorted(set(names))


_FINDER = doctest.DocTestFinder(exclude_empty=True)


def _tests():
    out = []
    for name in _module_names():
        try:
            mod = importlib.import_module(name)
        except ImportError as exc:  # optional dependencies of a module
            out.append(pytest.param(name, None, marks=pytest.mark.skip(reason=str(exc)), id=name))
            continue
        for t in _FINDER.find(mod, name):
            if t.examples:
                out.append(pytest.param(name, t, id=t.name))
    # the checkout these tests belong to, not where rempc is installed (a wheel in
    # site-packages has no README beside it, which silently collected nothing)
    root = _REPO
    for script in sorted((root / "examples").glob("*.py")):
        name = f"examples.{script.stem}"
        spec = importlib.util.spec_from_file_location(name, script)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        for t in _FINDER.find(mod, name):
            if t.examples:
                out.append(pytest.param(name, t, id=t.name))
    parser = doctest.DocTestParser()
    for md in [root / "README.md", *sorted((root / "docs").glob("*.md"))]:
        text = md.read_text(encoding="utf-8")
        t = parser.get_doctest(text, {}, md.name, str(md), 0)
        if t.examples:
            out.append(pytest.param(md.name, t, id=md.name))
    return out


_REPO = Path(__file__).resolve().parents[1]


def test_the_readme_examples_are_collected():
    """The README has doctests and they are collected wherever rempc is installed."""
    assert (_REPO / "README.md").is_file()
    assert "README.md" in [p.id for p in _tests()]


@pytest.mark.parametrize(("module", "test"), _tests())
def test_docstring_examples(module, test):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    old = np.get_printoptions()
    try:
        np.set_printoptions(legacy=False)
        result = runner.run(test, out=lambda s: print(s, end=""))
    finally:
        np.set_printoptions(**old)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed"
