"""Issue 24, "Your own muscle": a study on a user's muscle file never gives a silent wrong
answer.

* the protocol's forces follow the muscle (the cat soleus protocol's fractions of f_o^M), and
  are the identity for the cat soleus itself;
* a trial that misses its target force by more than 5 % is failed, with the miss;
* a NaN fit (no band, or NaN K or B) is a failed trial;
* ``--quick`` never drops a ``--forces-n`` or ``--tendons`` the user gave (study, compare,
  experiment);
* a ``--params`` file's edited values are used by the trials of its other tendon, and the
  values another model cannot use are named in a warning;
* a comparison with the cat soleus data on another muscle is labelled (tables, report);
* lengths in millimetres given as metres are refused, naming the field and the likely unit.
"""

from __future__ import annotations

import dataclasses
import json
import math

import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.experiments import kirsch1994 as k94
from vexatlab.params import Architecture, MuscleParameters
from vexatlab.presets import CAT_SOLEUS_ARCHITECTURE, cat_soleus

CAT = CAT_SOLEUS_ARCHITECTURE


def _muscle_new(path, force_N="300", fiber_m="0.05", tendon_m="0.2", *extra):
    args = [
        "muscle",
        "new",
        "--max-isometric-force-N",
        force_N,
        "--optimal-fiber-length-m",
        fiber_m,
        "--pennation-deg",
        "10",
        "--max-contraction-velocity",
        "10",
        "--tendon-slack-length-m",
        tendon_m,
        "--out",
        str(path),
        *extra,
    ]
    return CliRunner().invoke(main, args)


@pytest.fixture(scope="module")
def muscle_300(tmp_path_factory):
    """The issue's 300 N muscle (``muscle new``, elastic-tendon VEXAT file)."""
    path = tmp_path_factory.mktemp("m300") / "my.toml"
    result = _muscle_new(path)
    assert result.exit_code == 0, result.output
    return path


def _cat_file(path, **edits):
    """The cat soleus elastic-tendon VEXAT preset as a file, with ``edits`` applied."""
    cat_soleus("elastic", "fig12", "vexat").replace(**edits).to_toml(path)
    return str(path)


# ---- 1. the protocol's forces follow the muscle --------------------------------------------


def test_protocol_forces_are_the_cat_fractions_of_the_muscles_max_force(muscle_300):
    specs = k94.trial_specs(
        models=["vexat"],
        tendons=["rigid"],
        params_file=str(muscle_300),
        amplitudes_mm=[1.6],
        bandwidths_hz=[90.0],
        scale_forces=True,
    )
    targets = [s["target_force_N"] for s in specs]
    assert targets == pytest.approx(
        [f * 300.0 / CAT.max_isometric_force_N for f in k94.FORCES_N], rel=1e-12
    )
    # 2.5 .. 11.5 N of a 21.5 N cat soleus: 11.6 % .. 53.5 % of f_o^M
    assert targets[0] / 300.0 == pytest.approx(0.1163, abs=1e-4)
    assert targets[-1] / 300.0 == pytest.approx(0.5349, abs=1e-4)


def test_force_scaling_is_the_identity_for_the_cat_soleus(tmp_path):
    """The presets, and a file of the cat soleus's own numbers, keep 2.5:1:11.5 N exactly."""
    preset = k94.trial_specs(models=["vexat", "hill"], scale_forces=True)
    plain = k94.trial_specs(models=["vexat", "hill"])
    assert preset == plain
    cat_file = tmp_path / "cat.toml"
    result = _muscle_new(
        cat_file,
        repr(CAT.max_isometric_force_N),
        repr(CAT.optimal_fiber_length_m),
        repr(CAT.tendon_slack_length_m),
    )
    assert result.exit_code == 0, result.output
    assert k94.force_scale(str(cat_file)) == 1.0
    specs = k94.trial_specs(
        models=["vexat"], tendons=["elastic"], params_file=str(cat_file), scale_forces=True
    )
    assert sorted({s["target_force_N"] for s in specs}) == list(k94.FORCES_N)


def test_forces_given_by_the_user_are_run_as_given(muscle_300):
    specs = k94.trial_specs(
        models=["hill"],
        tendons=["rigid"],
        forces_N=[35.0],
        params_file=str(muscle_300),
        amplitudes_mm=[1.6],
        bandwidths_hz=[90.0],
    )
    assert [s["target_force_N"] for s in specs] == [35.0]


def test_study_on_a_300_N_muscle_states_its_forces_and_labels_the_cat_comparison(
    muscle_300, tmp_path
):
    """Before: 3.5 and 8.5 N on a 300 N muscle (1-3 % of f_o^M), no label. After: 48.8 and
    118.6 N, listed in the manifest; the tables laid beside the cat soleus data and the report
    say that the muscle is not the cat soleus."""
    out = tmp_path / "study"
    result = CliRunner().invoke(
        main,
        [
            "study",
            "kirsch1994",
            "--params",
            str(muscle_300),
            "--models",
            "hill",
            "--quick",
            "--out",
            str(out),
            "--jobs",
            "1",
            "--no-progress",
        ],
    )
    assert result.exit_code == 0, result.output
    trials = pd.read_csv(out / "trials.csv")
    scale = 300.0 / CAT.max_isometric_force_N
    assert sorted(trials.target_force_N.unique()) == pytest.approx([3.5 * scale, 8.5 * scale])
    manifest = json.loads((out / "manifest.json").read_text())
    forces = manifest["protocol"]["forces"]["hill"]
    assert forces["forces_N"] == pytest.approx([3.5 * scale, 8.5 * scale])
    assert forces["max_isometric_force_N"] == 300.0
    assert forces["fraction_of_max_isometric_force"] == pytest.approx(
        [3.5 / CAT.max_isometric_force_N, 8.5 / CAT.max_isometric_force_N]
    )
    note = manifest["muscle_note"]
    assert "Not the cat soleus" in note and "300 N" in note
    assert "Not the cat soleus" in result.output  # the warning on stderr (mixed in here)
    for table in ("ranking.csv", "paper_comparison.csv", "table4_elastic_tendon.csv"):
        df = pd.read_csv(out / table)
        assert (df["reference_note"] == note).all(), table
    assert "Not the cat soleus" in (out / "report.html").read_text()


# ---- 1b. a trial that misses its target force by more than 5 % fails ------------------------


def test_force_miss_rule():
    assert k94.force_miss(10.0 * (1 + 0.049), 10.0) is None
    assert k94.force_miss(10.0 * (1 - 0.049), 10.0) is None
    message = k94.force_miss(5.0, 10.0)
    assert message is not None and "50.0 %" in message and "5 %" in message
    assert k94.force_miss(math.nan, 10.0) is not None


def test_a_trial_that_misses_its_force_is_failed_with_exit_3(muscle_300, tmp_path):
    """Before: VEXAT on the 300 N muscle at 3.5 N realises 1.45-1.7 N (misses by 52-59 %),
    "9 ok", exit 0. After: each such trial failed with the miss, exit 3."""
    out = tmp_path / "miss"
    result = CliRunner().invoke(
        main,
        [
            "study",
            "kirsch1994",
            "--params",
            str(muscle_300),
            "--models",
            "vexat",
            "--tendons",
            "rigid",
            "--forces-n",
            "3.5",
            "--out",
            str(out),
            "--jobs",
            "1",
            "--no-progress",
        ],
    )
    assert result.exit_code == 3, result.output
    trials = pd.read_csv(out / "trials.csv")
    miss = (trials.nominal_force_N - trials.target_force_N).abs() / trials.target_force_N
    assert (miss > 0.05).all()  # measured, not assumed: the model cannot hold 3.5 N here
    assert (trials.status == "failed").all()
    assert trials.error.str.contains("misses the target 3.5 N").all()


# ---- 5. a NaN fit is a failed trial ----------------------------------------------------------


@pytest.mark.parametrize("how", ["no-band", "nan-fit"])
def test_a_trial_without_a_finite_fit_is_failed(tmp_path, monkeypatch, how):
    """Before: status "no-band" (counted ok), exit 0, the trial empty. After: failed, exit 3,
    the reason in the error."""
    import sysid

    real = sysid.analyse

    def broken(*args, **kwargs):
        analysis = real(*args, **kwargs)
        if how == "no-band":
            return dataclasses.replace(
                analysis, ok=False, fit=None, reason="no bin with coherence^2 >= 0.67"
            )
        nan_fit = dataclasses.replace(analysis.fit, stiffness_N_per_m=math.nan)
        return dataclasses.replace(analysis, fit=nan_fit)

    monkeypatch.setattr(sysid, "analyse", broken)
    out = tmp_path / how
    result = CliRunner().invoke(
        main,
        [
            "study",
            "kirsch1994",
            "--models",
            "spring-damper",
            "--tendons",
            "rigid",
            "--forces-n",
            "5.5",
            "--out",
            str(out),
            "--jobs",
            "1",
            "--no-progress",
        ],
    )
    assert result.exit_code == 3, result.output
    assert "0 ok, 9 failed" in result.output
    trials = pd.read_csv(out / "trials.csv")
    assert (trials.status == "failed").all()
    expected = "no fit: no bin" if how == "no-band" else "the fit returned K = nan"
    assert trials.error.str.contains(expected).all(), trials.error.tolist()


# ---- 2, 3. --quick never drops an option the user gave -----------------------------------------


@pytest.fixture(scope="module")
def quick_rigid(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick_rigid")
    result = CliRunner().invoke(
        main,
        [
            "study",
            "kirsch1994",
            "--quick",
            "--forces-n",
            "6.5",
            "--tendons",
            "rigid",
            "--models",
            "hill",
            "--out",
            str(out),
            "--jobs",
            "1",
            "--no-progress",
        ],
    )
    assert result.exit_code == 0, result.output
    return pd.read_csv(out / "trials.csv")


def test_quick_honours_forces_n(quick_rigid):
    """Before: --quick --forces-n 6.5 ran 3.5 and 8.5 N. After: 6.5 N (the Fig-3 trials keep
    their 5 N)."""
    fig12 = quick_rigid[quick_rigid.fit == "fig12"]
    assert sorted(fig12.target_force_N.unique()) == [6.5]


def test_quick_honours_tendons(quick_rigid):
    """Before: --quick --tendons rigid ran the elastic tendon only. After: rigid only."""
    assert set(quick_rigid.tendon) == {"rigid"}


def test_compare_quick_honours_forces_n(tmp_path):
    out = tmp_path / "cmp"
    result = CliRunner().invoke(
        main,
        [
            "compare",
            "--models",
            "spring-damper",
            "--tendons",
            "rigid",
            "--quick",
            "--forces-n",
            "6.5",
            "--out",
            str(out),
            "--jobs",
            "1",
            "--no-progress",
        ],
    )
    assert result.exit_code == 0, result.output
    assert sorted(pd.read_csv(out / "trials.csv").target_force_N.unique()) == [6.5]


def test_compare_ramps_refuse_kirsch_options_and_honour_quick(tmp_path, monkeypatch):
    from vexatlab.experiments import common

    seen = {}

    def fake(experiment, out_dir, **kwargs):
        seen.update(kwargs)
        raise SystemExit(0)

    monkeypatch.setattr(common, "run_experiment", fake)
    base = [
        "compare",
        "--protocol",
        "herzog-leonard-2002",
        "--models",
        "hill",
        "--out",
        str(tmp_path / "hl"),
    ]
    result = CliRunner().invoke(main, [*base, "--forces-n", "5"])
    assert result.exit_code == 2 and "--forces-n" in result.output
    CliRunner().invoke(main, [*base, "--quick"])
    from vexatlab.experiments import herzog_leonard_2002 as hl

    specs = hl.trial_specs(models=["hill"], tendons=["rigid"], **seen["options"])
    assert {s["speed_mm_per_s"] for s in specs} == {9}  # the quick set, not 3, 9, 27


def test_experiment_ramp_impedance_quick_honours_tendons(tmp_path, monkeypatch):
    from vexatlab.experiments import common

    seen = {}

    def fake(experiment, out_dir, **kwargs):
        seen.update(kwargs)
        raise SystemExit(0)

    monkeypatch.setattr(common, "run_experiment", fake)
    base = [
        "experiment",
        "ramp-impedance",
        "--quick",
        "--models",
        "hill",
        "--out",
        str(tmp_path / "ri"),
    ]
    CliRunner().invoke(main, [*base, "--tendons", "rigid"])
    from vexatlab.experiments import ramp_impedance as ri

    specs = ri.trial_specs(models=seen["models"], tendons=seen["tendons"], **seen["options"])
    assert {s["tendon"] for s in specs} == {"rigid"}
    CliRunner().invoke(main, base)  # --tendons not given: the quick set's elastic tendon
    specs = ri.trial_specs(models=seen["models"], tendons=seen["tendons"], **seen["options"])
    assert {s["tendon"] for s in specs} == {"elastic"}


# ---- 4. one file, one muscle ----------------------------------------------------------------


def test_an_edited_value_reaches_the_other_tendon(tmp_path):
    """Before: doubling k~x in an elastic-tendon file left the rigid-tendon set (and trials) the
    preset's. After: the rigid-tendon set carries the file's value; an unedited file still gives
    the cat soleus's own rigid-tendon preset."""
    k_et = cat_soleus("elastic", "fig12", "vexat").sarcomere.crossbridge_stiffness_norm
    plain = _cat_file(tmp_path / "plain.toml")
    edited = _cat_file(tmp_path / "edited.toml", crossbridge_stiffness_norm=2 * k_et)
    rigid_plain = k94.parameters("vexat", "rigid", "fig12", plain)
    assert rigid_plain.sarcomere == cat_soleus("rigid", "fig12", "vexat").sarcomere
    assert rigid_plain.curve_settings == cat_soleus("rigid", "fig12", "vexat").curve_settings
    rigid_edited = k94.parameters("vexat", "rigid", "fig12", edited)
    assert rigid_edited.sarcomere.crossbridge_stiffness_norm == 2 * k_et
    assert rigid_edited.sarcomere == dataclasses.replace(
        rigid_plain.sarcomere, crossbridge_stiffness_norm=2 * k_et
    )
    # and the rigid-tendon trial's stiffness moves with it
    spec = k94.trial_specs(
        models=["vexat"],
        tendons=["rigid"],
        forces_N=[5.5],
        amplitudes_mm=[0.4],
        bandwidths_hz=[90.0],
        params_file=plain,
    )[0]
    k_plain = k94.run_trial_with(spec, rigid_plain).row["stiffness_N_per_m"]
    k_edited = k94.run_trial_with(spec, rigid_edited).row["stiffness_N_per_m"]
    assert k_edited > 1.2 * k_plain


def test_a_sweep_base_file_of_the_other_tendon_keeps_its_edits(tmp_path):
    from vexatlab.experiments import sweep as sw

    k_et = cat_soleus("elastic", "fig12", "vexat").sarcomere.crossbridge_stiffness_norm
    _cat_file(tmp_path / "edited.toml", crossbridge_stiffness_norm=2 * k_et)
    spec_file = tmp_path / "sweep.toml"
    spec_file.write_text(
        'model = "vexat"\ntendon = "rigid"\nbase = "edited.toml"\n[parameters]\n'
        '"sarcomere.crossbridge_damping_norm" = {values = [0.3]}\n'
    )
    spec = sw.load_spec(spec_file)
    base = k94.parameters(spec.model, spec.tendon, "fig12", spec.base_file)
    assert sw.get_value(base, "sarcomere.crossbridge_stiffness_norm") == 2 * k_et
    assert any("crossbridge_stiffness_norm" in line for line in spec.notes)


def test_values_another_model_cannot_use_are_named(tmp_path, monkeypatch):
    k_et = cat_soleus("elastic", "fig12", "vexat").sarcomere.crossbridge_stiffness_norm
    edited = _cat_file(
        tmp_path / "edited.toml", crossbridge_stiffness_norm=2 * k_et, fv_at_half_vmax=0.2
    )
    lines = k94.params_file_use(edited, ["vexat", "hill"], ["elastic", "rigid"])
    rigid_vexat = [ln for ln in lines if "vexat rigid-tendon" in ln]
    assert rigid_vexat and "crossbridge_stiffness_norm" in rigid_vexat[0]
    warnings = [ln for ln in lines if ln.startswith("warning: hill")]
    assert len(warnings) == 2 and all("crossbridge_stiffness_norm" in w for w in warnings)
    assert all("NOT used" in w for w in warnings)
    # the f^V edit is a shared curve setting: Hill uses it
    hill = k94.parameters("hill", "elastic", "fig12", edited)
    assert hill.curve_settings.fv_at_half_vmax == 0.2
    # and the study command prints them before any trial
    from vexatlab.experiments import kirsch1994_study

    def no_trials(*args, **kwargs):
        raise SystemExit(0)

    monkeypatch.setattr(kirsch1994_study, "run_study", no_trials)
    result = CliRunner().invoke(
        main,
        [
            "study",
            "kirsch1994",
            "--params",
            edited,
            "--models",
            "vexat,hill",
            "--out",
            str(tmp_path / "s"),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "NOT used" in result.output


# ---- 6. lengths in millimetres --------------------------------------------------------------


def test_a_fibre_length_in_mm_is_refused():
    with pytest.raises(ValueError, match=r"optimal_fiber_length_m = 42\.9 m .* given in mm"):
        dataclasses.replace(CAT, optimal_fiber_length_m=42.9)
    with pytest.raises(ValueError, match=r"tendon_slack_length_m = 30\.45 m .* given in mm"):
        dataclasses.replace(CAT, tendon_slack_length_m=30.45)
    Architecture(300.0, 0.5, 0.0, 10.0, 1.5)  # a long muscle is still a muscle


def test_muscle_new_in_mm_is_an_exit_2(tmp_path):
    """Before: `muscle new --optimal-fiber-length-m 50` wrote a 50 m fibre, exit 0."""
    result = _muscle_new(tmp_path / "mm.toml", "300", "50")
    assert result.exit_code == 2
    assert "optimal_fiber_length_m = 50 m" in result.output and "mm" in result.output
    assert not (tmp_path / "mm.toml").exists()


def test_a_toml_file_in_mm_is_refused(tmp_path):
    good = tmp_path / "good.toml"
    cat_soleus("elastic").to_toml(good)
    bad = tmp_path / "bad.toml"
    bad.write_text(
        good.read_text().replace(
            f"tendon_slack_length_m = {CAT.tendon_slack_length_m!r}",
            "tendon_slack_length_m = 30.45",
        )
    )
    with pytest.raises(ValueError, match="tendon_slack_length_m = 30.45 m"):
        MuscleParameters.from_toml(bad)
    result = CliRunner().invoke(
        main, ["study", "kirsch1994", "--params", str(bad), "--out", str(tmp_path / "s")]
    )
    assert result.exit_code == 2 and "given in mm" in result.output


def test_a_perturbation_amplitude_in_micrometres_is_refused(tmp_path):
    from vexatlab.experiments import sweep as sw

    with pytest.raises(ValueError, match="perturbation_amplitude_m = 1600 mm"):
        k94.trial_specs(models=["hill"], amplitudes_mm=[1600.0])
    spec = tmp_path / "sweep.toml"
    spec.write_text(
        'model = "hill"\ntendon = "rigid"\n[protocol]\namplitude_mm = 1600\n'
        '[parameters]\n"architecture.max_isometric_force_N" = {values = [20.0]}\n'
    )
    with pytest.raises(sw.SweepError, match="amplitude_mm = 1600 mm"):
        sw.load_spec(spec)


def test_a_de_groote_file_in_mm_is_refused_by_the_study(tmp_path):
    """Every schema's lengths are checked where a --params file enters (here De Groote's)."""
    path = tmp_path / "dg.toml"
    result = CliRunner().invoke(main, ["models", "template", "degroote2016", "--out", str(path)])
    assert result.exit_code == 0, result.output
    text = path.read_text()
    assert "optimal_fiber_length_m = 0.04285714285714286" in text
    path.write_text(
        text.replace(
            "optimal_fiber_length_m = 0.04285714285714286", "optimal_fiber_length_m = 42.9"
        )
    )
    result = CliRunner().invoke(
        main,
        [
            "study",
            "kirsch1994",
            "--models",
            "degroote2016",
            "--params",
            str(path),
            "--out",
            str(tmp_path / "s"),
        ],
    )
    assert result.exit_code == 2
    assert "optimal_fiber_length_m = 42.9 m" in result.output and "mm" in result.output
