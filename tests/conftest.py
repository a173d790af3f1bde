"""Suite-wide fixtures: running a command on rempc's declared dependencies alone.

A fresh ``python3 -m venv`` plus ``pip install .`` has nothing but rempc's declared
dependencies and theirs. Building such a venv inside the suite costs minutes, so
:func:`declared_only` runs a command in a child process (``declared_deps_child.py``) whose
imports are limited to the standard library, rempc and the distributions reachable from rempc's
installed metadata (``Requires-Dist``, markers honoured, rempc's own extras excluded, extras that
a dependency requests of another followed). Whatever happens to be installed besides (the test
extras, a global matplotlib) cannot make such a run pass.
"""

from __future__ import annotations

import json
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from types import SimpleNamespace

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

CHILD = Path(__file__).with_name("declared_deps_child.py")


def reachable_distributions(root: str = "rempc", drop: frozenset[str] = frozenset()) -> set[str]:
    """Canonical names of the distributions that installing ``root`` pulls in (itself included).

    ``drop``: requirements of ``root`` to pretend it does not declare.
    """
    seen: dict[str, set[str]] = {}
    todo: list[tuple[str, frozenset[str]]] = [(canonicalize_name(root), frozenset())]
    while todo:
        name, extras = todo.pop()
        if name in seen and extras <= seen[name]:
            continue
        seen.setdefault(name, set()).update(extras)
        for text in metadata.distribution(name).requires or []:
            req = Requirement(text)
            dep = canonicalize_name(req.name)
            if name == canonicalize_name(root) and dep in drop:
                continue
            if req.marker is not None and not any(
                    req.marker.evaluate({"extra": e}) for e in (extras or {""})):
                continue
            todo.append((dep, frozenset(req.extras)))
    return set(seen)


def allowed_modules(dists: set[str]) -> list[str]:
    """Top-level importable names provided by the given distributions, plus rempc."""
    tops = {"rempc"}
    for top, owners in metadata.packages_distributions().items():
        if any(canonicalize_name(d) in dists for d in owners):
            tops.add(top)
    return sorted(tops)


@pytest.fixture
def declared_only(tmp_path: Path) -> SimpleNamespace:
    """``.run(mode, *args, dists=None)``: the child in ``mode`` with the imports of ``dists``
    (default :func:`reachable_distributions`), cwd ``tmp_path``; ``.reachable``:
    :func:`reachable_distributions`."""

    def run(mode: str, *args: str, dists: set[str] | None = None,
            timeout: float = 600) -> subprocess.CompletedProcess:
        allowed = tmp_path / "allowed.json"
        allowed.write_text(json.dumps(allowed_modules(
            reachable_distributions() if dists is None else dists)))
        return subprocess.run([sys.executable, str(CHILD), str(allowed), mode, *args],
                              cwd=tmp_path, capture_output=True, text=True, timeout=timeout)

    return SimpleNamespace(run=run, reachable=reachable_distributions)
