"""Suite-wide setup: with ``REMPC_WITHOUT_EXTRAS=1`` the optional extras (pycddlib,
pypoman) cannot be imported, even where they are installed, so that the suite runs on the
path most users get (``backend="auto"`` falls back to qhull). scripts/test.sh runs the
suite once that way and the set tests once more with the extras."""

from __future__ import annotations

import importlib.abc
import os
import sys

_HIDDEN = ("cdd", "pypoman")


class _HideExtras(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in _HIDDEN:
            raise ModuleNotFoundError(f"No module named {name!r} (hidden by "
                                      f"REMPC_WITHOUT_EXTRAS)", name=name)
        return None


if os.environ.get("REMPC_WITHOUT_EXTRAS") == "1":
    for mod in [m for m in sys.modules if m.split(".")[0] in _HIDDEN]:
        del sys.modules[mod]
    sys.meta_path.insert(0, _HideExtras())


# Hypothesis runs derandomised (a fixed seed per test, no example database) so that CI and
# every re-run see the same cases; HYPOTHESIS_PROFILE=explore draws fresh ones locally.
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("ci", derandomize=True, database=None, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", derandomize=False, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_report_header(config):
    hidden = os.environ.get("REMPC_WITHOUT_EXTRAS") == "1"
    return f"rempc optional extras (pycddlib, pypoman): {'hidden' if hidden else 'as installed'}"


# ---------------------------------------------------------------- Pontryagin differences

import itertools  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.optimize import linprog  # noqa: E402


def zonotope_vertices(center, generators):
    """Every point ``c + G s``, ``s ∈ {±1}^p`` (a superset of the vertices)."""
    G = np.asarray(generators, float).reshape(len(center), -1)
    signs = np.array(list(itertools.product([-1.0, 1.0], repeat=G.shape[1])))
    return np.asarray(center, float) + signs @ G.T


def check_pontryagin(H, h_outer, h_inner, V, rng, n_random=16):
    """``{z : H z ≤ h_inner}`` is the Pontryagin difference ``{H y ≤ h_outer} ⊖ conv V``, by
    its definition and without its formula: points of the inner set (on rays from its HiGHS
    Chebyshev centre, up to the boundary) plus every point of ``V`` stay in the outer set, and
    points just beyond the inner boundary leave it for some point of ``V``. A too small and a
    too large inner set both fail."""
    H, h_outer, h_inner, V = (np.asarray(a, float) for a in (H, h_outer, h_inner, V))
    n = H.shape[1]
    norms = np.linalg.norm(H, axis=1)
    res = linprog(np.r_[np.zeros(n), -1.0], A_ub=np.hstack([H, norms[:, None]]), b_ub=h_inner,
                  bounds=[(None, None)] * n + [(0, None)], method="highs")
    assert res.status == 0 and res.x[-1] > 0, "inner set empty or flat"
    c = res.x[:n]
    scale = 1.0 + np.abs(h_outer).max() + np.abs(V @ H.T).max() + np.abs(H @ c).max()
    tol = 1e-9 * scale
    dirs = np.vstack([H / norms[:, None], rng.standard_normal((n_random, n))])
    for d in dirs:
        hd = H @ d
        t = np.min((h_inner - H @ c)[hd > 0] / hd[hd > 0])
        for s in (0.0, 0.5, 1.0):
            z = c + s * t * d
            assert ((z + V) @ H.T - h_outer).max() <= tol, "inner point + V leaves the outer set"
        z = c + (t + 1e-6 * scale / np.linalg.norm(d)) * d
        assert ((z + V) @ H.T - h_outer).max() > tol, "a point beyond the inner set also fits"


@pytest.fixture
def pontryagin():
    """``check_pontryagin(H, h_outer, h_inner, V, rng)`` and ``zonotope_vertices``."""
    from types import SimpleNamespace

    return SimpleNamespace(check=check_pontryagin, zonotope_vertices=zonotope_vertices)


# ---------------------------------------------------------------- declared dependencies
# Suite-wide fixtures: running a command on rempc's declared dependencies alone.
#
# A fresh ``python3 -m venv`` plus ``pip install .`` has nothing but rempc's declared
# dependencies and theirs. Building such a venv inside the suite costs minutes, so
# :func:`declared_only` runs a command in a child process (``declared_deps_child.py``) whose
# imports are limited to the standard library, rempc and the distributions reachable from rempc's
# installed metadata (``Requires-Dist``, markers honoured, rempc's own extras excluded, extras that
# a dependency requests of another followed). Whatever happens to be installed besides (the test
# extras, a global matplotlib) cannot make such a run pass.

import json  # noqa: E402
import subprocess  # noqa: E402
from importlib import metadata  # noqa: E402
from pathlib import Path  # noqa: E402
from types import SimpleNamespace  # noqa: E402

from packaging.requirements import Requirement  # noqa: E402
from packaging.utils import canonicalize_name  # noqa: E402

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


# ---------------------------------------------------------------- shared builders
# The builders live in tests/_fixtures (importable as `_fixtures`: pyproject's pytest
# `pythonpath`); the controller builders reach tests through these fixtures, the genset
# models by `from _fixtures.genset import ...`.

import _fixtures.controllers as _controllers  # noqa: E402


@pytest.fixture
def helpers():
    """The controller builders of ``_fixtures.controllers``, as a namespace."""
    return SimpleNamespace(random_instance=_controllers.random_instance,
                           theorem1_case=_controllers.theorem1_case,
                           draw_w=_controllers.draw_w,
                           native_available=_controllers.native_available)


@pytest.fixture
def native():
    """Skip unless the native MPC solver is built."""
    if not _controllers.native_available():
        pytest.skip("the native MpcSolver is not built in this checkout")

