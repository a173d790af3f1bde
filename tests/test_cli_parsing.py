"""The ``rempc`` command line: parsing, the exclusive --quick/--full, bad values and exit
codes (the experiment itself is replaced by a recorder; tests/experiments run it)."""

from __future__ import annotations

import subprocess
import sys
from types import SimpleNamespace

import pytest

from rempc import cli


@pytest.fixture
def recorded(monkeypatch):
    """Replace reproduce/claims by recorders; returns the list of reproduce calls."""
    import rempc.experiments.paper as paper
    import rempc.experiments.report as report

    calls: list[tuple[tuple, dict]] = []

    def fake_reproduce(out, **kw):
        calls.append(((out,), kw))
        return SimpleNamespace(results={"fake": True})

    monkeypatch.setattr(paper, "reproduce", fake_reproduce)
    monkeypatch.setattr(
        report,
        "claims",
        lambda r: [{"claim": "c1", "paper": "28 %", "ours": "27 %", "verdict": "agrees"}],
    )
    return calls


def test_defaults(recorded, capsys):
    assert cli.main(["reproduce"]) == 0
    ((args, kw),) = recorded
    assert args == ("reproduce-out",)
    assert kw == {"quick": True, "seed": 0, "workers": None, "scheduler": None, "progress": True}
    out = capsys.readouterr().out
    assert "wrote reproduce-out/" in out and "- c1: paper 28 %; ours 27 % -> agrees" in out


def test_every_option_reaches_reproduce(recorded, tmp_path):
    assert (
        cli.main(
            [
                "reproduce",
                "--full",
                "--out",
                str(tmp_path),
                "--seed",
                "7",
                "--workers",
                "3",
                "--scheduler",
                "tcp://127.0.0.1:8786",
                "--no-progress",
            ]
        )
        == 0
    )
    ((args, kw),) = recorded
    assert args == (str(tmp_path),)
    assert kw == {
        "quick": False,
        "seed": 7,
        "workers": 3,
        "scheduler": "tcp://127.0.0.1:8786",
        "progress": False,
    }


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["frobnicate"],
        ["reproduce", "--quick", "--full"],
        ["reproduce", "--seed", "abc"],
        ["reproduce", "--workers", "1.5"],
        ["reproduce", "--out"],
        ["reproduce", "--bogus"],
    ],
)
def test_bad_command_lines_exit_2_without_running(recorded, argv, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2
    assert not recorded
    err = capsys.readouterr().err
    assert err.startswith("rempc") and "error" in err and err.count("\n") == 1  # one line


def test_help_exits_0():
    proc = subprocess.run(
        [sys.executable, "-m", "rempc.cli", "reproduce", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0
    assert "--quick" in proc.stdout and "--scheduler" in proc.stdout


def test_a_failing_run_is_a_nonzero_exit(monkeypatch):
    import rempc.experiments.paper as paper

    def boom(out, **kw):
        raise RuntimeError("experiment failed")

    monkeypatch.setattr(paper, "reproduce", boom)
    with pytest.raises(RuntimeError, match="experiment failed"):
        cli.main(["reproduce"])
