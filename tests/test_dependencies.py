"""The installed package's declared dependencies alone suffice for `rempc reproduce`.

A fresh ``python3 -m venv`` plus ``pip install .`` has nothing but rempc's declared
dependencies and theirs. Building such a venv inside the suite costs minutes, so the check runs
the real command in a child process whose imports are limited to the standard library, rempc and
the distributions reachable from rempc's installed metadata (``Requires-Dist``, markers honoured,
rempc's own extras excluded, extras that a dependency requests of another followed). Whatever
happens to be installed besides (the test extras, a global matplotlib) cannot make it pass.
"""

from __future__ import annotations

import json
import subprocess
import sys
from importlib import metadata
from pathlib import Path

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


def run_child(tmp_path: Path, dists: set[str], mode: str) -> subprocess.CompletedProcess:
    allowed = tmp_path / "allowed.json"
    allowed.write_text(json.dumps(allowed_modules(dists)))
    return subprocess.run([sys.executable, str(CHILD), str(allowed), str(tmp_path / "out"), mode],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)


def test_the_reproduce_command_runs_on_the_declared_dependencies_alone(tmp_path):
    dists = reachable_distributions()
    assert {"rempc", "numpy"} <= dists
    assert "pytest" not in dists and "hypothesis" not in dists  # the test extra is not followed
    proc = run_child(tmp_path, dists, "reproduce")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / "out"
    for name in ("fig1.png", "fig2.png", "fig3.png", "fig4.png", "results.json", "REPORT.md"):
        assert (out / name).is_file(), name
    assert "wrote" in proc.stdout


def test_the_check_fails_when_a_needed_dependency_is_not_declared(tmp_path):
    # the same hook without matplotlib among rempc's requirements (as before it was declared)
    dists = reachable_distributions(drop=frozenset({"matplotlib"}))
    assert "matplotlib" not in dists
    proc = run_child(tmp_path, dists, "figures")
    assert proc.returncode != 0
    assert "No module named 'matplotlib' among rempc's declared dependencies" in proc.stderr
