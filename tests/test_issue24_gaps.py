"""Issue 24, the gaps left after the first pass: each a silent wrong answer on a user's file.

1. a De Groote or EHTM ``--params`` file in millimetres is refused by every command (here
   ``simulate``), not only by the study: ``registry.load_parameters`` checks every schema;
2. ``simulate --tendon elastic`` on a rigid-tendon De Groote file records what ran (the
   manifest's ``parameter_values`` state the elastic tendon; the file's is kept beside it);
3. a De Groote file in a study: its other tendon gets every value of the file and states the
   tendon it runs; a run that never uses the file as written says so; an EHTM file serves
   its own model only;
4. ``paper --quick`` runs every part's quick set (Herzog & Leonard: 9 mm/s trial 3 only);
5. a seed ensemble's tables are labelled when the muscle is not the cat soleus.
"""

from __future__ import annotations

import dataclasses
import json

import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.experiments import kirsch1994 as k94
from vexatlab.models import registry


def _template(tmp_path, model: str, **changes) -> str:
    """``vexatlab models template MODEL`` with some ``[parameters]`` values changed."""
    path = tmp_path / f"{model}.toml"
    result = CliRunner().invoke(main, ["models", "template", model, "--out", str(path)])
    assert result.exit_code == 0, result.output
    params = registry.load_parameters(path)
    params = dataclasses.replace(params, **changes)
    params.to_toml(path)
    return str(path)


# ---- 1. every schema's lengths, wherever a file enters ---------------------------------------


@pytest.mark.parametrize(
    ("model", "field", "value"),
    [
        ("degroote2016", "optimal_fiber_length_m", 42.9),
        ("degroote2016", "tendon_slack_length_m", 30.5),
        ("ehtm", "optimal_ce_length_m", 48.6),
        ("ehtm", "see_rest_length_m", 34.5),
    ],
)
def test_simulate_refuses_a_flat_schema_file_in_mm(tmp_path, model, field, value):
    path = tmp_path / "mm.toml"
    template = registry.load_parameters(_template(tmp_path, model))
    # the dataclass itself takes the value (its ranges are open above): only the file's
    # boundary can say it is a unit mistake
    data = template.to_dict()
    data["parameters"][field] = value
    import tomli_w

    path.write_bytes(tomli_w.dumps(data).encode())
    with pytest.raises(ValueError, match=rf"{field} = {value:g} m is above .* given in mm"):
        registry.load_parameters(path)
    result = CliRunner().invoke(main, ["simulate", "--params", str(path), "--out",
                                       str(tmp_path / "s")])  # fmt: skip
    assert result.exit_code == 2, result.output
    assert f"{field} = {value:g} m" in result.output and "mm" in result.output
    assert not (tmp_path / "s" / "trial.csv").exists()


# ---- 2. simulate records the tendon that ran -------------------------------------------------


def test_simulate_other_tendon_of_a_de_groote_file_records_what_ran(tmp_path):
    rigid = _template(tmp_path, "degroote2016", tendon="rigid", fiber_damping=0.05)
    out = tmp_path / "s"
    result = CliRunner().invoke(main, ["simulate", "--params", rigid, "--tendon", "elastic",
                                       "--t-end", "0.05", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "is a rigid-tendon set" in result.output and "runs the elastic tendon" in result.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["tendon"] == "elastic"
    ran = manifest["parameter_values"]["parameters"]
    assert ran["tendon"] == "elastic" and manifest["params_file_tendon"] == "rigid"
    assert ran["fiber_damping"] == 0.05  # the file's other values, as written
    # the file's own tendon: no note, the set as written
    result = CliRunner().invoke(main, ["simulate", "--params", rigid, "--t-end", "0.05",
                                       "--out", str(tmp_path / "r")])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "rigid-tendon set" not in result.output
    manifest = json.loads((tmp_path / "r" / "manifest.json").read_text())
    assert manifest["tendon"] == "rigid" and manifest["params_file_tendon"] is None
    assert manifest["parameter_values"]["parameters"]["tendon"] == "rigid"


# ---- 3. the study's rule on De Groote and EHTM files -----------------------------------------


def test_study_rule_on_a_de_groote_file(tmp_path):
    rigid = _template(tmp_path, "degroote2016", tendon="rigid", fiber_damping=0.05,
                      active_force_width_scale=1.2)  # fmt: skip
    user = registry.load_parameters(rigid)
    own = k94.parameters("degroote2016", "rigid", "fig12", rigid)
    assert own == user  # its own model and tendon: exactly as written
    other = k94.parameters("degroote2016", "elastic", "fig12", rigid)
    # the other tendon: every value of the file, and the set states the tendon that runs
    assert other.tendon == "elastic"
    assert dataclasses.replace(other, tendon="rigid") == user
    # another model: refused, naming the file and the model
    with pytest.raises(ValueError, match="model 'vexat'; it serves --models degroote2016"):
        k94.check_params_file(rigid, ["degroote2016", "vexat"])
    lines = k94.params_file_use(rigid, ["degroote2016"], ["elastic", "rigid"])
    assert lines == [
        f"note: degroote2016 elastic-tendon trials: {rigid} is a rigid-tendon set; they run "
        "the elastic tendon with every other value of the file"
    ]
    # --quick's elastic tendon on a rigid file: no trial runs the file as written, and it says
    lines = k94.params_file_use(rigid, ["degroote2016"], ["elastic"])
    assert lines[0].startswith("warning: ") and "no rigid-tendon trial runs" in lines[0]
    assert "--tendons rigid" in lines[0]


def test_study_rule_on_an_ehtm_file(tmp_path):
    path = _template(tmp_path, "ehtm", sde_damping_factor=0.4)
    user = registry.load_parameters(path)
    assert k94.parameters("ehtm", "elastic", "fig12", path) == user
    with pytest.raises(ValueError, match="model 'hill'; it serves --models ehtm"):
        k94.check_params_file(path, ["ehtm", "hill"])
    assert k94.params_file_use(path, ["ehtm"], ["elastic"]) == []  # nothing unused, no tendon


def test_a_rigid_muscle_file_not_run_as_written_is_named(tmp_path):
    path = tmp_path / "m.toml"
    result = CliRunner().invoke(main, [
        "muscle", "new", "--max-isometric-force-N", "1200", "--optimal-fiber-length-m", "0.08",
        "--pennation-deg", "12", "--max-contraction-velocity", "10",
        "--tendon-slack-length-m", "0.25", "--tendon", "rigid", "--out", str(path),
    ])  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = k94.params_file_use(str(path), ["vexat", "hill"], ["elastic"])
    assert any("vexat rigid-tendon set, and no rigid-tendon trial runs" in ln for ln in lines)
    lines = k94.params_file_use(str(path), ["vexat", "hill"], ["elastic", "rigid"])
    assert not any("no rigid-tendon trial runs" in ln for ln in lines)


# ---- 4. paper --quick: every part's quick set ------------------------------------------------


def test_paper_quick_runs_every_parts_quick_set(tmp_path, monkeypatch):
    import importlib

    from vexatlab.experiments import common, paper

    seen: dict[str, dict] = {}

    def fake_run_experiment(experiment, folder, *, models, tendons, options, **_):
        specs = experiment.trial_specs(models=models, tendons=tendons, **options)
        seen[experiment.NAME] = {"specs": specs, "options": options}
        return {"counts": {"total": len(specs), "failed": 0}}

    monkeypatch.setattr(common, "run_experiment", fake_run_experiment)
    for part, module in paper.EXPERIMENT_MODULES.items():
        experiment = importlib.import_module(module)
        tendons = ["rigid"] if part == "leonard-2010" else list(common.TENDONS)
        for quick in (True, False):
            paper.run_part(part, tmp_path, quick, 1, None, "")
            got = seen[experiment.NAME]["specs"]
            # the same set as `vexatlab experiment NAME [--quick]` builds
            want = experiment.trial_specs(models=list(common.MODELS), tendons=tendons,
                                          quick=quick)  # fmt: skip
            assert got == want, (part, quick)
    paper.run_part("herzog-leonard-2002", tmp_path, True, 1, None, "")
    specs = seen["herzog-leonard-2002"]["specs"]
    assert {s["speed_mm_per_s"] for s in specs} == {9} and {s["trial"] for s in specs} == {3}
    paper.run_part("herzog-leonard-2002", tmp_path, False, 1, None, "")
    specs = seen["herzog-leonard-2002"]["specs"]
    assert {s["speed_mm_per_s"] for s in specs} == {3, 9, 27}
    assert {s["trial"] for s in specs} == {1, 2, 3}


def test_paper_quick_runs_the_quick_study(tmp_path, monkeypatch):
    from vexatlab.experiments import kirsch1994_study, paper

    seen = {}

    def fake_run_study(out, **kwargs):
        seen.update(kwargs)
        return {"counts": {"total": 0, "failed": 0}}

    monkeypatch.setattr(kirsch1994_study, "run_study", fake_run_study)
    paper.run_part("kirsch1994", tmp_path, True, 1, None, "")
    assert seen["quick"] is True
    assert "forces_N" not in seen and "tendons" not in seen  # the quick set's own


# ---- 5. a seed ensemble's tables are labelled ------------------------------------------------


def test_seed_ensemble_tables_are_labelled(tmp_path):
    from reports import ensemble
    from reports.labels import NOTE_COLUMN, label_tables

    files = []
    for name in (ensemble.ENSEMBLE_FILE, ensemble.BY_BLOCK_FILE, ensemble.OUTSIDE_FILE,
                 "paper_comparison.csv"):  # fmt: skip
        path = tmp_path / name
        pd.DataFrame({"model": ["hill"], "mean": [1.0]}).to_csv(path, index=False)
        files.append(path)
    label_tables(files, "Not the cat soleus: ...")
    for path in files:
        table = pd.read_csv(path)
        assert list(table.columns)[-1] == NOTE_COLUMN, path.name
        assert table[NOTE_COLUMN].tolist() == ["Not the cat soleus: ..."]


# ---- 6. found in the acceptance run: a sweep over a De Groote length in mm ---------------------


@pytest.mark.parametrize(
    ("model", "name", "rng"),
    [
        ("degroote2016", "optimal_fiber_length_m", "{values = [0.0429, 42.9]}"),
        ("degroote2016", "tendon_slack_length_m", "{min = 0.02, max = 30.0, n = 2}"),
        ("ehtm", "optimal_ce_length_m", "{values = [48.6]}"),
        ("hill", "architecture.optimal_fiber_length_m", "{values = [42.9]}"),
    ],
)
def test_a_swept_length_in_mm_is_refused_before_any_trial(tmp_path, model, name, rng):
    from vexatlab.experiments import sweep as sw

    tendon = "elastic" if model == "ehtm" else "rigid"
    path = tmp_path / "sweep.toml"
    path.write_text(
        f'model = "{model}"\ntendon = "{tendon}"\n[protocol]\namplitude_mm = 1.6\n'
        f'[sensitivity]\nrelative_step = 0\n[parameters]\n"{name}" = {rng}\n'
    )
    with pytest.raises(sw.SweepError, match=rf"{name} = [0-9.]+ m is above .* given in mm"):
        sw.load_spec(path)
    ok = rng.replace("42.9", "0.05").replace("30.0", "0.03").replace("48.6", "0.05")
    path.write_text(path.read_text().replace(rng, ok))
    assert sw.load_spec(path).ranges[name]
