"""End-to-end tests of `vexatlab study kirsch1994` on reduced trial sets."""

import json
import re
import shutil

import pandas as pd
import pytest
from click.testing import CliRunner

from reports.figures_kirsch import FIG_FILES
from tests._support import spy_legends
from vexatlab.cli import main
from vexatlab.experiments import kirsch1994 as k94
from vexatlab.experiments.kirsch1994_study import TRIAL_COLUMNS, run_study
from vexatlab.refdata import bundled_root, reference_data_record
from vexatlab.study import StudyInterrupted

SMALL = dict(models=["vexat", "hill"], tendons=["elastic"], forces_N=[5.5], progress=False, jobs=1)


def test_run_matrix_has_368_trials():
    specs = k94.trial_specs()
    assert len(specs) == 368
    assert sum(s["fit"] == "fig3" for s in specs) == 8
    assert len({(s["model"], s["tendon"]) for s in specs}) == 4


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """The quick study, run without --reference-data; and the legend texts of its figures."""
    out = tmp_path_factory.mktemp("quick")
    with pytest.MonkeyPatch.context() as mp:
        legends = spy_legends(mp)
        result = CliRunner().invoke(
            main,
            ["study", "kirsch1994", "--quick", "--out", str(out), "--jobs", "2", "--no-progress"],
        )
    assert result.exit_code == 0, result.output
    return out, legends


@pytest.fixture(scope="module")
def quick_dir(quick_run):
    return quick_run[0]


def test_quick_outputs_exist_and_parse(quick_dir):
    trials = pd.read_csv(quick_dir / "trials.csv")
    assert list(trials.columns) == TRIAL_COLUMNS
    # 2 forces x 9 waveforms x 2 models, plus 2 Fig-3 trials per model (elastic tendon only)
    assert len(trials) == 2 * 9 * 2 + 2 * 2
    assert (trials["status"] == "ok").all(), trials.loc[trials.status != "ok", "error"].tolist()
    summary = pd.read_csv(quick_dir / "summary.csv")
    assert {"vexat", "hill", "kirsch"} <= set(summary["model"])
    manifest = json.loads((quick_dir / "manifest.json").read_text())
    assert manifest["variant"] == "reference" and manifest["counts"]["total"] == len(trials)
    for name in ("waveforms.csv", "report.html", "table4_elastic_tendon.csv"):
        assert (quick_dir / name).exists(), name


def test_quick_study_overlays_the_bundled_kirsch_data(quick_run):
    quick_dir, legends = quick_run
    manifest = json.loads((quick_dir / "manifest.json").read_text())
    assert manifest["reference_data"] == reference_data_record()
    assert manifest["reference_data"]["source"] == "bundled"
    assert manifest["options"]["reference_data"] == "bundled"
    assert "Kirsch Fig. 3" in legends[FIG_FILES["fig6"]]
    assert "Kirsch Fig. 12 soleus" in legends[FIG_FILES["fig7"]]
    for name in (FIG_FILES["fig6"], FIG_FILES["fig7"]):
        assert (quick_dir / name).stat().st_size > 10_000, name


def test_broken_reference_data_is_a_one_line_error_before_any_work(tmp_path):
    broken = tmp_path / "ref"
    shutil.copytree(bundled_root(), broken)
    bad = broken / "kirsch1994" / "fig_KirschBoskovRymer1994_Fig12_K.csv"
    lines = bad.read_text().splitlines()
    lines[3] = lines[3].split(",")[0] + ",12..5"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    args = ["study", "kirsch1994", "--quick", "--out", str(out), "--reference-data", str(broken)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1 and f"{bad}:4: y value '12..5' is not a number" in errors[0]
    assert "Traceback" not in result.output
    assert not out.exists()  # validated before any trial runs
    (broken / "kirsch1994" / "fig_KirschBoskovRymer1994_Fig3_gain.csv").unlink()
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2 and "Fig3_gain.csv: reference-data file not found" in result.output
    result = CliRunner().invoke(main, [*args[:-1], str(tmp_path / "nope")])
    assert result.exit_code == 2 and "reference-data folder not found" in result.output


def test_report_references_only_existing_files(quick_dir):
    html = (quick_dir / "report.html").read_text()
    refs = re.findall(r'(?:src|href)="([^"#:]+)"', html)
    for ref in refs:
        assert (quick_dir / ref).exists(), ref


def test_rerun_uses_the_cache(quick_dir):
    result = CliRunner().invoke(
        main, ["study", "kirsch1994", "--quick", "--out", str(quick_dir), "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    assert "0 computed" in result.output


@pytest.fixture(scope="module")
def small_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("small")
    run_study(out, **SMALL)
    return out


def test_resume_after_interrupt_equals_uninterrupted_and_is_deterministic(tmp_path, small_dir):
    with pytest.raises(StudyInterrupted):
        run_study(tmp_path / "a", stop_after=5, **SMALL)
    run_study(tmp_path / "a", **SMALL)
    a = (tmp_path / "a" / "summary.csv").read_bytes()
    assert a == (small_dir / "summary.csv").read_bytes()


def test_user_muscle_file_runs_the_study_and_matches_the_preset(tmp_path, small_dir):
    muscle = tmp_path / "cat.toml"
    result = CliRunner().invoke(
        main,
        ["muscle", "new", "--max-isometric-force-N", "21.498134256437858",
         "--optimal-fiber-length-m", "0.042857142857142858", "--pennation-deg", "7",
         "--max-contraction-velocity", "4.65", "--tendon-slack-length-m",
         "0.030451127819548875", "--out", str(muscle)],
    )
    assert result.exit_code == 0, result.output
    run_study(tmp_path / "mine", params_file=str(muscle), **SMALL)
    ours = pd.read_csv(tmp_path / "mine" / "trials.csv")
    ref = pd.read_csv(small_dir / "trials.csv")
    ref = ref[ref.fit == "fig12"].reset_index(drop=True)  # a user muscle has no Fig-3 fit
    assert (ours.status == "ok").all()
    # the cat soleus's own five numbers give the preset's model (Hill is derived from them)
    cols = ["stiffness_N_per_m", "damping_Ns_per_m", "vaf", "nominal_force_N"]
    pd.testing.assert_frame_equal(ours[cols], ref[cols], rtol=1e-6)


def test_impossible_force_fails_alone(tmp_path):
    manifest = run_study(
        tmp_path, models=["vexat"], tendons=["elastic"], forces_N=[5.5, 500.0],
        progress=False, jobs=1,
    )
    trials = pd.read_csv(tmp_path / "trials.csv")
    bad = trials[trials.target_force_N == 500.0]
    good = trials[trials.target_force_N == 5.5]
    assert (bad.status == "failed").all() and bad.error.str.len().min() > 0
    assert (good.status == "ok").all()
    assert manifest["counts"]["failed"] == len(bad)


def test_bad_cli_input_is_a_one_line_error(tmp_path):
    runner = CliRunner()
    for args in (["--forces-n", "3:-1:1"], ["--models", "vexat,foo"], ["--tendons", ""]):
        result = runner.invoke(main, ["study", "kirsch1994", "--out", str(tmp_path), *args])
        assert result.exit_code == 2, (args, result.output)
        assert "Traceback" not in result.output


def test_edited_params_file_is_recomputed_and_same_inputs_are_reused(tmp_path):
    muscle = tmp_path / "hill.toml"
    result = CliRunner().invoke(
        main,
        ["muscle", "new", "--max-isometric-force-N", "21.498134256437858",
         "--optimal-fiber-length-m", "0.042857142857142858", "--pennation-deg", "7",
         "--max-contraction-velocity", "4.65", "--tendon-slack-length-m",
         "0.030451127819548875", "--model", "hill", "--out", str(muscle)],
    )
    assert result.exit_code == 0, result.output
    opts = dict(models=["hill"], tendons=["elastic"], forces_N=[5.5], progress=False, jobs=1,
                params_file=str(muscle))
    out = tmp_path / "study"
    assert run_study(out, **opts)["counts"]["computed"] == 9
    before = pd.read_csv(out / "trials.csv")
    # same inputs: every trial from the cache
    counts = run_study(out, **opts)["counts"]
    assert (counts["cached"], counts["computed"]) == (9, 0)
    # the same path with other content: every trial recomputed, on the new parameters
    text = muscle.read_text()
    assert "max_isometric_force_N = 21.498134256437858" in text
    muscle.write_text(text.replace("max_isometric_force_N = 21.498134256437858",
                                   "max_isometric_force_N = 30.0"))
    counts = run_study(out, **opts)["counts"]
    assert (counts["cached"], counts["computed"], counts["ok"]) == (0, 9, 9)
    after = pd.read_csv(out / "trials.csv")
    assert set(after.trial_id).isdisjoint(before.trial_id)
    # the same 5.5 N from a stronger muscle needs less activation
    assert (after.activation < 0.9 * before.activation).all()
    counts = run_study(out, **opts)["counts"]
    assert (counts["cached"], counts["computed"]) == (9, 0)


def test_specs_name_the_params_content_and_the_protocol(tmp_path, monkeypatch):
    from vexatlab.study import trial_id

    f = tmp_path / "p.toml"
    f.write_text("a = 1\n")
    spec = k94.trial_specs(models=["hill"], tendons=["elastic"], forces_N=[5.5],
                           amplitudes_mm=[0.4], bandwidths_hz=[15.0], params_file=str(f))[0]
    assert spec["params_sha256"] == k94.file_sha256(str(f))
    f.write_text("a = 2\n")
    edited = k94.trial_specs(models=["hill"], tendons=["elastic"], forces_N=[5.5],
                             amplitudes_mm=[0.4], bandwidths_hz=[15.0], params_file=str(f))[0]
    assert trial_id(edited) != trial_id(spec)
    # a trial never runs on a file whose content is not the one its spec names
    with pytest.raises(ValueError, match="changed after the trial specifications"):
        k94.parameters("hill", "elastic", "fig12", str(f), spec["params_sha256"])
    # a protocol constant changes every trial's id
    plain = k94.trial_specs(forces_N=[5.5], include_fig3=False)
    monkeypatch.setattr(k94, "COHERENCE_THRESHOLD", 0.5)
    other = k94.trial_specs(forces_N=[5.5], include_fig3=False)
    assert all(trial_id(a) != trial_id(b) for a, b in zip(plain, other, strict=True))
    assert {s["protocol_sha256"] for s in k94.trial_specs(forces_N=[5.5], variant="paper")} != {
        s["protocol_sha256"] for s in plain
    }
