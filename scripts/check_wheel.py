"""Build the portable wheel with the README's command and check its platform tag.

Usage: ``python3 scripts/check_wheel.py`` (from anywhere; needs auditwheel, in the test extra).

The wheel must be tagged ``cp310-abi3-manylinux_*`` (one wheel for every CPython >= 3.10 on
any glibc Linux at least as new as the tag), and ``auditwheel show`` must report the same
platform tag. In CI (scripts/test.sh) this runs after the editable install, whose release build
the wheel build reuses from Cargo's target directory, so it costs seconds, not a second
compilation.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The README's command (``-w`` added to collect the wheel here).
BUILD = [
    sys.executable,
    "-m",
    "pip",
    "wheel",
    ".",
    "--no-deps",
    "-q",
    "--config-settings=build-args=--compatibility pypi",
]
WHEEL = re.compile(r"^rempc-(?P<version>[^-]+)-cp310-abi3-(?P<platform>[^-]+)\.whl$")


def main() -> int:
    if not sysconfig.get_platform().startswith("linux"):
        print("check_wheel: not on Linux; the manylinux check does not apply")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [*BUILD, "-w", tmp]
        print("check_wheel:", " ".join(shlex.quote(c) for c in cmd), flush=True)
        subprocess.run(cmd, cwd=ROOT, check=True)
        wheels = sorted(Path(tmp).glob("*.whl"))
        if len(wheels) != 1:
            print(f"check_wheel: expected one wheel, got {[w.name for w in wheels]}")
            return 1
        name = wheels[0].name
        m = WHEEL.match(name)
        if m is None or not m["platform"].startswith("manylinux_"):
            print(f"check_wheel: {name} is not a cp310-abi3-manylinux wheel")
            return 1
        show = subprocess.run(
            [sys.executable, "-m", "auditwheel", "show", str(wheels[0])],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        found = re.search(r'platform\s+tag:\s*"([^"]+)"', " ".join(show.split()))
        tags = set(m["platform"].split("."))
        if found is None or found.group(1) not in tags:
            print(f"check_wheel: auditwheel disagrees with {name}:\n{show}")
            return 1
        print(f"check_wheel: {name}; auditwheel show: consistent with {found.group(1)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
