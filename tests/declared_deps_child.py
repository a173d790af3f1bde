"""Child process of tests/test_dependencies.py (not a test module).

Usage: ``python declared_deps_child.py ALLOWED_JSON MODE [ARGS...]``.

Installs an import hook that lets only the standard library and the top-level modules listed in
``ALLOWED_JSON`` be imported, then, with ``MODE``:

* ``reproduce OUT_DIR``: runs the ``rempc`` console script's entry point, ``rempc.cli.main``, on
  ``reproduce --out OUT_DIR`` with every run shortened (the only change to the real path), then
  imports every module of :mod:`rempc.engine` and :mod:`rempc.experiments`;
* ``script PATH ARGS...``: runs the script at ``PATH`` as ``__main__`` with ``ARGS``;
* ``figures``: only draws with the figures' matplotlib (the cheap way to show that the hook
  catches a dependency missing from the declared ones).

Any import outside the allowed set fails with ``ModuleNotFoundError`` naming the module.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import json
import os
import pkgutil
import sys
import sysconfig

_PATHS = sysconfig.get_paths()
_STDLIB = tuple({os.path.realpath(_PATHS[k]) + os.sep for k in ("stdlib", "platstdlib")})
_SITE = tuple({os.path.realpath(_PATHS[k]) + os.sep for k in ("purelib", "platlib")})


def _in_stdlib(name: str) -> bool:
    """A private stdlib module (``_sysconfigdata_*``, ...) not in ``sys.stdlib_module_names``."""
    spec = importlib.machinery.PathFinder.find_spec(name)
    origin = os.path.realpath(spec.origin) if spec is not None and spec.origin else ""
    return origin.startswith(_STDLIB) and not origin.startswith(_SITE)


class DeclaredOnly(importlib.abc.MetaPathFinder):
    """Refuse every top-level module that is neither stdlib nor allowed."""

    def __init__(self, allowed: set[str]) -> None:
        self.allowed = allowed | set(sys.stdlib_module_names) | set(sys.builtin_module_names)

    def find_spec(self, fullname, path=None, target=None):  # type: ignore[no-untyped-def]
        top = fullname.partition(".")[0]
        if top in self.allowed or (top == fullname and _in_stdlib(top)):
            return None  # let the normal finders resolve it
        raise ModuleNotFoundError(
            f"No module named {top!r} among rempc's declared dependencies", name=top
        )


def main() -> int:
    allowed_json, mode, *args = sys.argv[1:]
    with open(allowed_json, encoding="utf-8") as fh:
        sys.meta_path.insert(0, DeclaredOnly(set(json.load(fh))))
    if mode == "figures":
        from rempc.experiments import figures

        figures._plt().figure()
        return 0
    if mode == "script":
        import runpy

        sys.argv = list(args)
        runpy.run_path(args[0], run_name="__main__")
        return 0
    (out,) = args
    import functools

    import rempc.experiments.paper as paper
    from rempc.cli import main as cli_main

    paper.PaperSettings = functools.partial(  # type: ignore[misc]
        paper.PaperSettings,
        ident_rounds=1,
        ident_runs=1,
        ident_duration_s=3.0,
        run_duration_s=3.0,
        fig2_duration_s=3.0,
    )
    code = cli_main(["reproduce", "--out", out, "--workers", "1"])
    import rempc

    for pkg in ("rempc.engine", "rempc.experiments"):
        mod = importlib.import_module(pkg)
        for info in pkgutil.walk_packages(mod.__path__, prefix=pkg + "."):
            importlib.import_module(info.name)
    importlib.import_module("rempc.cli")
    assert rempc.__name__ == "rempc"
    return code


if __name__ == "__main__":
    sys.exit(main())
