"""examples/invariant_sets.py runs in quick mode and writes the figures it announces."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "invariant_sets.py"


def test_invariant_sets_example_quick(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(EXAMPLE), "--quick", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    wrote = [
        line.split("wrote ", 1)[1] for line in proc.stdout.splitlines() if line.startswith("wrote ")
    ]
    assert len(wrote) == 3
    for p in wrote:
        assert Path(p).is_file() and Path(p).stat().st_size > 1000
    assert "MPI converged" in proc.stdout
