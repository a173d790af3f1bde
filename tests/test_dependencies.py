"""The installed package's declared dependencies alone suffice for `rempc reproduce`.

The mechanism (a child process that may import only what rempc declares) is the
``declared_only`` fixture of tests/conftest.py.
"""

from __future__ import annotations


def test_the_reproduce_command_runs_on_the_declared_dependencies_alone(tmp_path, declared_only):
    dists = declared_only.reachable()
    assert {"rempc", "numpy"} <= dists
    assert "pytest" not in dists and "hypothesis" not in dists  # the test extra is not followed
    proc = declared_only.run("reproduce", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / "out"
    for name in ("fig1.png", "fig2.png", "fig3.png", "fig4.png", "results.json", "REPORT.md"):
        assert (out / name).is_file(), name
    assert "wrote" in proc.stdout


def test_the_check_fails_when_a_needed_dependency_is_not_declared(declared_only):
    # the same hook without matplotlib among rempc's requirements (as before it was declared)
    dists = declared_only.reachable(drop=frozenset({"matplotlib"}))
    assert "matplotlib" not in dists
    proc = declared_only.run("figures", dists=dists)
    assert proc.returncode != 0
    assert "No module named 'matplotlib' among rempc's declared dependencies" in proc.stderr
