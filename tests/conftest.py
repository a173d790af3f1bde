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


def pytest_report_header(config):
    hidden = os.environ.get("REMPC_WITHOUT_EXTRAS") == "1"
    return f"rempc optional extras (pycddlib, pypoman): {'hidden' if hidden else 'as installed'}"
