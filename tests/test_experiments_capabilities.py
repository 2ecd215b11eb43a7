"""Experiments ask models for capabilities, not names (issue 25 item 1).

Every registered model declares what it can give (``Model.capabilities``, names of
:data:`vexatlab.models.contract.CAPABILITIES`); every experiment states what it ``REQUIRES``.
A model that has it runs the experiment; one that lacks it is listed "not applicable: MODEL has
no QUANTITY" in the experiment's ``metrics.csv``, notes and manifest, never dropped silently.

The end-to-end tests run each experiment's ``--quick`` variant on every built-in model
(``vexat,hill,ehtm,degroote2016,spring-damper``): exit 0, every model in ``metrics.csv``.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.experiments import common
from vexatlab.experiments import force_length as fl
from vexatlab.experiments import herzog_leonard_2002 as hl
from vexatlab.experiments import leonard_2010 as ljh
from vexatlab.models import registry
from vexatlab.models.contract import (
    CAPABILITIES,
    CAPABILITY_QUANTITY,
    CORE_CAPABILITIES,
    NotApplicable,
    not_applicable_reason,
)

ALL = "vexat,hill,ehtm,degroote2016,spring-damper"
MUSCLES = ("vexat", "hill", "ehtm", "degroote2016")


def test_every_model_declares_known_capabilities():
    assert set(CAPABILITIES) == set(CAPABILITY_QUANTITY)
    for m in registry.MODELS:
        assert CORE_CAPABILITIES <= m.capabilities <= set(CAPABILITIES), m.name
    for name in MUSCLES:
        assert {"activation", "muscle_architecture", "fiber_length"} <= registry.get(
            name).capabilities  # fmt: skip
    assert "activation" not in registry.get("spring-damper").capabilities
    assert "titin_actin" in registry.get("vexat").capabilities
    assert "titin_actin" not in registry.get("hill").capabilities


def test_not_applicable_reasons_name_the_model_and_the_quantity():
    sd, ehtm = registry.get("spring-damper"), registry.get("ehtm")
    assert not_applicable_reason(ehtm, hl.REQUIRES, "rigid") == "ehtm has no rigid tendon"
    assert not_applicable_reason(ehtm, hl.REQUIRES, "elastic") is None
    reason = not_applicable_reason(sd, hl.REQUIRES, "rigid")
    assert reason.startswith("spring-damper has no activation") and "muscle architecture" in reason
    with pytest.raises(NotApplicable, match="spring-damper has no muscle architecture"):
        sd.optimal_fiber_length_m(sd.default_parameters("rigid"))
    with pytest.raises(ValueError, match="unknown capability"):
        not_applicable_reason(sd, {"no-such-capability"})


@pytest.mark.parametrize("model", MUSCLES)
@pytest.mark.parametrize("x", [0.9, 1.0, 1.1])
def test_isometric_path_puts_the_fibre_at_its_target(model, x):
    """The geometry methods of the contract (fibre along the tendon, tendon at the force, the
    isometric force) give the path at which the model's own equilibrium has the fibre at x ℓo."""
    from vexatlab.simulate import simulate

    spec = registry.get(model)
    p = common.cat_soleus(model, "elastic")
    lp = common.isometric_path_length_m(p, x, True)
    r = simulate(model, p, [0.0, 0.01], [lp, lp], [0.0, 0.0], excitation=1.0, tendon="elastic")
    arrays = spec.standard_outputs(r.to_dataframe())
    lo = spec.optimal_fiber_length_m(p)
    # the path uses the uncalibrated f^L (spec experiments.md (c)): the calibrated VEXAT's CE
    # lands 1.5e-6-4.4e-4 lo off; the other models' to rounding
    tol = 1e-3 if model == "vexat" else 1e-9
    assert float(arrays["fiber_length_m"][0]) / lo == pytest.approx(x, abs=tol)


def test_a_new_model_on_the_muscle_schema_gets_a_cat_soleus_preset():
    """presets.cat_soleus took model in {"vexat", "hill"} only: a new model on the
    MuscleParameters schema failed there (issue 25)."""
    from vexatlab.presets import cat_soleus

    p = cat_soleus("elastic", model="my-muscle", cat_set="default-feline-soleus")
    assert p.model == "my-muscle" and not p.use_calibrated_curves
    assert cat_soleus("rigid", model="hill") == cat_soleus(
        "rigid", model="hill", cat_set="default-feline-soleus"
    )


def test_force_length_keeps_every_model():
    """configs_for dropped a model it had no entry for (ehtm, degroote2016) without a word."""
    assert [c for c, _, _ in fl.configs_for(["vexat", "hill"])] == [
        "vexat", "vexat-uncalibrated", "hill"]  # fmt: skip
    assert [c for c, _, _ in fl.configs_for(["ehtm", "degroote2016"])] == ["ehtm", "degroote2016"]
    models = {s["model"] for s in fl.trial_specs(models=list(MUSCLES), quick=True)}
    assert models == set(MUSCLES)


def test_leonard_variants_and_the_fibril_sets():
    assert [v for v, _, _ in ljh.variants_for(["vexat", "hill", "degroote2016"])] == [
        "vexat-linear", "vexat-wlc", "hill", "degroote2016"]  # fmt: skip
    assert ljh.not_applicable("ehtm", "rigid") == "ehtm has no rigid tendon"
    p = ljh.parameters("degroote2016")
    spec = registry.get("degroote2016")
    fibril = ljh.parameters("hill")
    assert spec.optimal_fiber_length_m(p) == fibril.architecture.optimal_fiber_length_m
    assert spec.max_isometric_force_N(p) == fibril.architecture.max_isometric_force_N


def test_rigid_tendon_trials_run_the_rigid_variant():
    """A parameter set without a ``tendon`` field (De Groote's) ran its rigid-tendon trials
    with the elastic tendon: the experiments pass the tendon of the trial."""
    specs = [s for s in hl.trial_specs(models=["degroote2016"], quick=True)
             if s["kind"] == "static"]  # fmt: skip
    rows = {s["tendon"]: hl.run_trial(s) for s in specs}
    assert set(rows) == {"elastic", "rigid"}
    assert "state_normalized_tendon_force" in rows["elastic"].arrays
    assert "state_normalized_tendon_force" not in rows["rigid"].arrays


def _run(tmp_path, name: str, *extra: str) -> tuple[pd.DataFrame, dict]:
    out = tmp_path / name
    res = CliRunner().invoke(main, ["experiment", name, "--out", str(out), "--models", ALL,
                                    "--quick", "--jobs", "2", "--no-progress", *extra])  # fmt: skip
    assert res.exit_code == 0, res.output
    manifest = json.loads((out / "manifest.json").read_text())
    return pd.read_csv(out / "metrics.csv", keep_default_na=False), manifest | {
        "_output": res.output, "_section": (out / "section.html").read_text()}  # fmt: skip


def _check_every_model_present(metrics: pd.DataFrame, manifest: dict, runs: set[str]):
    """Models in ``runs`` have ok rows; every other one has a not-applicable row with its
    reason in metrics.csv, the notes, the report section and the manifest."""
    for model in ALL.split(","):
        rows = metrics[metrics["model"] == model]
        assert len(rows), f"{model} missing from metrics.csv"
        if model in runs:
            assert (rows["status"] == "ok").any(), model
        else:
            na = rows[rows["status"] == "not applicable"]
            assert len(na), f"{model}: no not-applicable row"
            assert all(e.startswith(f"not applicable: {model} has no ") for e in na["error"])
            assert any(n["model"] == model for n in manifest["not_applicable"])
            assert any(note.startswith(model) and "not applicable" in note
                       for note in manifest["notes"])  # fmt: skip
            assert f"not applicable: {model} has no" in manifest["_section"]
    assert not (metrics["status"] == "failed").any()


def test_herzog_leonard_2002_every_model(tmp_path):
    metrics, manifest = _run(tmp_path, "herzog-leonard-2002")
    _check_every_model_present(metrics, manifest, set(MUSCLES))
    na = metrics[metrics["status"] == "not applicable"]
    assert set(zip(na["model"], na["tendon"], strict=True)) == {
        ("ehtm", "rigid"), ("spring-damper", "elastic"), ("spring-damper", "rigid")}  # fmt: skip
    ok = metrics[(metrics["status"] == "ok") & (metrics["kind"] == "active")]
    assert np.isfinite(ok["rmse_ramp_N"].astype(float)).all()
    # the De Groote rigid and elastic tendons differ (they were the same trial before)
    dg = ok[ok["model"] == "degroote2016"].set_index("tendon")["force_ramp_end_N"].astype(float)
    assert abs(dg["elastic"] - dg["rigid"]) > 0.1


def test_leonard_2010_every_model(tmp_path):
    metrics, manifest = _run(tmp_path, "leonard-2010")
    _check_every_model_present(metrics, manifest, {"vexat", "hill", "degroote2016"})
    dg = metrics[(metrics["model"] == "degroote2016") & (metrics["kind"] == "active")].iloc[0]
    assert dg["not_applicable"].startswith(
        "slip-off, contour length: not applicable: degroote2016 has no titin-actin bond"
    )
    assert dg["slip_off_length_norm"] == ""  # NaN: no titin
    assert float(dg["hill_active_end_length_norm"]) > 1.0
    vx = metrics[(metrics["variant"] == "vexat-linear") & (metrics["kind"] == "active")].iloc[0]
    assert vx["not_applicable"] == "" and float(vx["slip_off_length_norm"]) > 3.0


def test_force_length_every_model(tmp_path):
    metrics, manifest = _run(tmp_path, "force-length")
    _check_every_model_present(metrics, manifest, set(MUSCLES))
    assert {"vexat", "vexat-uncalibrated", "hill", "ehtm", "degroote2016"} <= set(metrics["config"])
    act = metrics[(metrics["status"] == "ok") & (metrics["kind"] == "active")]
    for model in ("ehtm", "degroote2016"):
        rows = act[act["model"] == model]
        assert set(rows["tendon"]) == ({"elastic"} if model == "ehtm" else {"elastic", "rigid"})
        assert np.isfinite(rows["max_abs_deviation_norm"].astype(float)).all(), model
        assert np.isfinite(rows["active_force_norm"].astype(float)).all(), model


def test_force_velocity_every_model(tmp_path):
    metrics, manifest = _run(tmp_path, "force-velocity")
    _check_every_model_present(metrics, manifest, set(MUSCLES))


def test_ramp_impedance_every_model(tmp_path):
    metrics, manifest = _run(tmp_path, "ramp-impedance")
    _check_every_model_present(metrics, manifest, set(MUSCLES))
    assert (tmp_path / "ramp-impedance" / "time_varying_ehtm_elastic.csv").is_file()


def test_compare_protocol_lists_models_it_cannot_run(tmp_path):
    out = tmp_path / "c"
    res = CliRunner().invoke(main, ["compare", "--protocol", "herzog-leonard-2002", "--models",
                                    "hill,spring-damper", "--tendons", "rigid", "--quick",
                                    "--jobs", "1", "--no-progress", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "Spring-damper (rigid tendon): not applicable: spring-damper has no activation" in (
        res.output)  # fmt: skip
    assert "Hill (rigid tendon): force RMSE" in res.output
    metrics = pd.read_csv(out / "metrics.csv", keep_default_na=False)
    assert set(metrics["model"]) == {"hill", "spring-damper"}


def test_compare_protocol_with_no_model_able_is_an_error(tmp_path):
    res = CliRunner().invoke(
        main,
        [
            "compare",
            "--protocol",
            "leonard-2010",
            "--models",
            "ehtm,spring-damper",
            "--out",
            str(tmp_path / "c"),
        ],
    )
    assert res.exit_code == 2
    assert "no chosen model can run leonard-2010" in res.output
    assert "ehtm has no rigid tendon" in res.output
    assert not (tmp_path / "c").exists()


def test_experiment_with_no_model_able_is_an_error(tmp_path):
    res = CliRunner().invoke(main, ["experiment", "leonard-2010", "--models", "ehtm",
                                    "--out", str(tmp_path / "e")])  # fmt: skip
    assert res.exit_code == 2 and "ehtm (rigid): not applicable: ehtm has no rigid tendon" in (
        res.output)  # fmt: skip
    assert not (tmp_path / "e").exists()


def test_every_experiment_states_known_requirements():
    import importlib

    from vexatlab.commands.experiment import EXPERIMENTS

    for module in EXPERIMENTS.values():
        requires = importlib.import_module(module).REQUIRES
        assert requires and requires <= set(CAPABILITIES), module


def test_compare_protocol_all_ranks_every_experiment_in_one_report(tmp_path):
    """Issue 25 item 6: every chosen model on every experiment it can run, one ranking per
    experiment and one overall table, in one report."""
    out = tmp_path / "all"
    res = CliRunner().invoke(main, ["compare", "--protocol", "all", "--models",
                                    "hill,spring-damper", "--tendons", "rigid", "--quick",
                                    "--jobs", "2", "--no-progress", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    rankings = pd.read_csv(out / "benchmark" / "rankings.csv", keep_default_na=False)
    assert set(rankings["experiment"]) == {
        "kirsch1994", "herzog-leonard-2002", "force-length", "force-velocity"}  # fmt: skip
    kirsch = rankings[rankings["experiment"] == "kirsch1994"]
    assert set(kirsch["entry"]) == {"hill", "spring-damper"}
    assert (kirsch["not_applicable"].astype(str) == "False").all()
    for part in ("herzog-leonard-2002", "force-length", "force-velocity"):
        sd = rankings[(rankings["experiment"] == part) & (rankings["entry"] == "spring-damper")]
        assert sd["detail"].iloc[0].startswith("not applicable: spring-damper has no activation")
        hill = rankings[(rankings["experiment"] == part) & (rankings["entry"] == "hill")]
        assert int(hill["rank"].iloc[0]) == 1 and float(hill["score"].iloc[0]) > 0
    overall = pd.read_csv(out / "benchmark" / "overall.csv", keep_default_na=False)
    hill = overall[overall["model"] == "hill"].iloc[0]
    assert hill["n_ranked"] == 4 and hill["herzog-leonard-2002"] == "1/1"
    sd = overall[overall["model"] == "spring-damper"].iloc[0]
    assert sd["n_ranked"] == 1 and sd["force-length"] == "not applicable"
    report = (out / "report.html").read_text()
    assert "Benchmark: every model on every experiment" in report
    for title in ("Herzog &amp; Leonard 2002", "Force-length", "Force-velocity", "Leonard"):
        assert title in report
    split = json.loads((out / "benchmark" / "benchmark.json").read_text())["parts_wall_s"]
    assert set(split) == {"kirsch1994", "herzog-leonard-2002", "force-length",
                          "force-velocity", "leonard-2010", "report"}  # fmt: skip
