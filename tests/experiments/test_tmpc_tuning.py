"""The genset's recorded CT-TMPC tunings and ``examples/tune_ct_tmpc.py``: the records carry
their convergence and history, and the script never touches the packaged weights."""

from __future__ import annotations

import hashlib
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from rempc.experiments.tmpc_tuning import PACKAGED_FILES, recorded_tuning
from rempc.tuning import TuningResult

ROOT = Path(__file__).resolve().parents[2]


def test_packaged_records_converged_and_carry_their_history():
    for plant in PACKAGED_FILES:
        rec = recorded_tuning(plant)
        Q, R = rec.weights()
        assert Q.shape == (6, 6) and R.shape == (3, 3)
        assert rec.converged is True and rec.tolerance["ftol"] > 0, rec.message
        assert len(rec.history["cost"]) == rec.n_evaluations
        assert min(rec.history["cost"]) == rec.cost <= rec.initial_cost
        assert rec.settings["reference"]["duration_s"] == 150.0
        assert rec.settings["seed"] == rec.settings["reference"]["seed"]   # paper.py skips it
    assert recorded_tuning("linear").plant == "linear model"
    assert recorded_tuning("nonlinear").plant == "nonlinear genset"


@pytest.mark.parametrize("plant", sorted(PACKAGED_FILES))
def test_packaged_weights_reproduce_their_recorded_cost(plant):
    """The record still describes this plant, model, W and controller: its weights give its
    cost again (a changed plant or controller needs a new tuning)."""
    from rempc.controllers import CtTmpc
    from rempc.experiments.paper import PaperSettings, genset_setup, with_disturbance_box
    from rempc.experiments.reference import random_power_reference
    from rempc.experiments.tmpc_tuning import GensetPlant
    from rempc.tuning import closed_loop_cost

    rec = recorded_tuning(plant)
    st = rec.settings
    s = PaperSettings()
    assert (st["op_kw"], st["psi"], st["N"], tuple(st["qv"]), st["rv"]) == \
        (s.op_kw, s.psi, s.N, s.qv, s.rv)
    setup = genset_setup(s.op_kw, s.psi)
    model = with_disturbance_box(setup.model, st["w_lo"], st["w_hi"])
    qv = np.zeros(model.n)
    qv[:3] = s.qv
    Q, R = rec.weights()
    ctrl = CtTmpc(model, setup.cost, N=s.N, QV=np.diag(qv), RV=s.rv * np.eye(model.m), Q=Q, R=R)
    ref = random_power_reference(st["reference"]["duration_s"], seed=st["reference"]["seed"],
                                 start_kw=st["reference"]["start_kw"])
    if plant == "linear":
        total, _ = closed_loop_cost(ctrl, ref)
    else:
        total = GensetPlant(setup.genset, setup.reduced, s.psi, seed=st["noise_seed"])(ctrl, ref)
    # 1e-4: the QPs are solved to their tolerances, and a warm start that changes (the target's,
    # say) moves the total in its sixth digit; a changed plant or W moves it by percent.
    assert np.isclose(total, rec.cost, rtol=1e-4)


# ---------------------------------------------------------------- the script
def _script():
    spec = importlib.util.spec_from_file_location("tune_ct_tmpc",
                                                  ROOT / "examples" / "tune_ct_tmpc.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def _fingerprints():
    return {p.name: (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
            if p.exists() else None for p in PACKAGED_FILES.values()}


def test_script_writes_only_where_it_is_told(tmp_path, capsys):
    script = _script()
    before = _fingerprints()
    short = ["--quick", "--duration", "1", "--max-evaluations", "8"]
    with pytest.raises(SystemExit) as exc:          # no --out: refused, nothing written
        script.main(short)
    assert exc.value.code == 2
    for p in PACKAGED_FILES.values():               # --out on a packaged file: refused
        with pytest.raises(SystemExit):
            script.main([*short, "--out", str(p)])
        with pytest.raises(SystemExit):
            script.main([*short, "--out", str(p.parent)])
    assert script.main([*short, "--out", str(tmp_path / "w.json")]) == 0
    assert script.main([*short, "--plant", "nonlinear", "--max-evaluations", "3",
                        "--out", str(tmp_path)]) == 0
    assert _fingerprints() == before
    out = capsys.readouterr().out
    assert "iter" in out and "wrote" in out
    lin = TuningResult.load(tmp_path / "w.json")
    plant = TuningResult.load(tmp_path / "ct_tmpc_weights_plant.json")
    assert lin.plant == "linear model" and plant.plant == "nonlinear genset"
    for rec in (lin, plant):
        assert isinstance(rec.converged, bool) and len(rec.history["cost"]) == rec.n_evaluations
        assert rec.settings["reference"] == {"kind": "random_power_reference", "seed": 42,
                                             "duration_s": 1.0, "start_kw": 20.0}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ct_tmpc_weights_plant.json",
                                                          "w.json"]
