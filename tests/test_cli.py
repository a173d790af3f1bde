"""`rempc reproduce` refuses bad arguments up front: one line on stderr, exit code 2, no run."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import rempc.experiments.paper
from rempc.cli import main


def _console_script() -> list[str]:
    """The installed ``rempc`` script beside this interpreter (else ``python -m rempc.cli``)."""
    script = Path(sys.executable).with_name("rempc")
    if script.is_file() or shutil.which("rempc"):
        return [str(script) if script.is_file() else str(shutil.which("rempc"))]
    return [sys.executable, "-m", "rempc.cli"]


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if the reproduction would start."""

    def boom(*args, **kwargs):
        raise AssertionError("the reproduction started despite a bad argument")

    monkeypatch.setattr(rempc.experiments.paper, "reproduce", boom)


def _bad_cases(tmp_path: Path) -> list[tuple[list[str], str]]:
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return [
        (["--out", str(a_file)], f"--out {a_file}: exists and is not a directory"),
        (["--out", "/proc/x"], "--out /proc/x: cannot be created"),
        (["--out", str(a_file / "sub")], f"--out {a_file / 'sub'}: cannot be created"),
        (["--seed", "-1"], "--seed -1: expected an integer >= 0"),
        (["--workers", "0"], "--workers 0: expected an integer >= 1"),
        (["--scheduler", " "], "--scheduler ' ': expected an address"),
    ]


def test_bad_arguments_are_refused_before_any_run(tmp_path, capsys, no_run):
    for args, message in _bad_cases(tmp_path):
        out_default = tmp_path / "never"
        argv = ["reproduce", *args]
        if "--out" not in args:
            argv += ["--out", str(out_default)]
        assert main(argv) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("rempc reproduce: error: "), err
        assert message in err, (message, err)
        assert not out_default.exists()  # nothing was created for a refused command


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
def test_an_unwritable_out_is_refused(tmp_path, capsys, no_run):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["reproduce", "--out", str(ro)]) == 2
        assert f"--out {ro}: cannot be written" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def test_the_console_script_fails_cleanly(tmp_path):
    a_file = tmp_path / "results.txt"
    a_file.write_text("x")
    for args, message in [
        (["--out", str(a_file)], "exists and is not a directory"),
        (["--out", "/proc/x"], "/proc/x: cannot be created"),
        (["--workers", "many"], "argument --workers: invalid int value"),
    ]:
        proc = subprocess.run(
            [*_console_script(), "reproduce", *args],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=tmp_path,
        )
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stdout == ""
        lines = proc.stderr.splitlines()
        assert len(lines) == 1 and message in lines[0], proc.stderr
        assert "Traceback" not in proc.stderr


def test_a_good_out_is_created_and_left_for_the_run(tmp_path, monkeypatch):
    seen = {}

    class Done(Exception):
        pass

    def fake(out, **kwargs):
        seen["out"] = out
        raise Done

    monkeypatch.setattr(rempc.experiments.paper, "reproduce", fake)
    target = tmp_path / "new" / "folder"
    with pytest.raises(Done):
        main(["reproduce", "--out", str(target), "--workers", "1", "--seed", "3"])
    assert target.is_dir() and not any(target.iterdir())  # the write probe left nothing
    assert seen["out"] == str(target)
