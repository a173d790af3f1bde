"""Every example runs in its quick mode from rempc's declared dependencies alone (what the
README's install gives a bare venv), writes into the folder it is given and says what it wrote."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


def _has_quick_mode(script: Path) -> bool:
    proc = subprocess.run(
        [sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120
    )
    return proc.returncode == 0 and "--quick" in proc.stdout and "--out" in proc.stdout


def test_the_examples_are_found():
    assert {p.name for p in EXAMPLES} >= {"genset_demo.py", "tune_ct_tmpc.py"}


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_in_quick_mode(script, tmp_path, declared_only):
    assert _has_quick_mode(script), f"{script.name} has no --quick/--out"
    out = tmp_path / "out"
    proc = declared_only.run("script", str(script), "--quick", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    written = sorted(p for p in out.rglob("*") if p.is_file())
    assert written, "the example wrote nothing into --out"
    for path in written:
        assert str(path) in proc.stdout, f"{path} was written but not reported"
