"""`vexatlab compare` and the ranking against the cat soleus (issue 13)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from reports import paper_values as pv
from reports.comparison import RANKING_COLUMNS, comparison_rows, headline, rank_models
from reports.summary import kirsch_rows
from vexatlab.cli import main


def _summary(models: dict[str, tuple[float, float]]) -> pd.DataFrame:
    """A summary whose model cells are Kirsch's times (k_factor, b_factor)."""
    rows = kirsch_rows()
    for model, (k_factor, b_factor) in models.items():
        for r in kirsch_rows():
            rows.append(r | {"model": model,
                             "norm_stiffness_per_mm": k_factor * r["norm_stiffness_per_mm"],
                             "norm_damping_s_per_mm": b_factor * r["norm_damping_s_per_mm"],
                             "vaf_percent": 90.0})  # fmt: skip
    return pd.DataFrame(rows)


def test_ranking_by_hand():
    ranking = rank_models(_summary({"exact": (1.0, 1.0), "off": (1.1, 0.8), "far": (2.0, 1.0)}))
    assert list(ranking.columns) == list(RANKING_COLUMNS)
    n_cells = sum(
        np.isfinite(pv.kirsch_value("A", a, b)) and np.isfinite(pv.kirsch_value("B", a, b))
        for a in pv.AMPLITUDES_MM for b in pv.BANDWIDTHS_HZ
    )  # fmt: skip
    for _tendon, group in ranking.groupby("tendon"):
        assert list(group["model"]) == ["exact", "off", "far"]
        assert list(group["rank"]) == [1, 2, 3]
        exact, off, far = (group.iloc[i] for i in range(3))
        assert exact["score_percent"] == pytest.approx(0.0, abs=1e-12)
        assert off["mean_abs_rel_error_stiffness_percent"] == pytest.approx(10.0)
        assert off["mean_abs_rel_error_damping_percent"] == pytest.approx(20.0)
        assert off["score_percent"] == pytest.approx(15.0)
        assert far["score_percent"] == pytest.approx(50.0)
        assert int(off["n_cells"]) == n_cells
        assert off["mean_vaf_percent"] == pytest.approx(90.0)
    lines = headline(ranking, label=str.upper)
    assert len(lines) == 2 and lines[0].startswith("Elastic tendon: EXACT is closest")
    assert "next OFF (K/F 10 %, β/F 20 %)" in lines[0]


def test_reference_models_are_listed_apart_and_not_ranked():
    """Issue 24: the spring-damper (a constant-K reference) ranked 2nd on the rigid tendon,
    above De Groote and Hill. A reference model is scored, listed after the muscle models with
    no rank, and never named the closest; every row says what the score is."""
    from reports.comparison import SCORE_DEFINITION

    summary = _summary({"reference": (1.0, 1.0), "off": (1.1, 0.8), "far": (2.0, 1.0)})
    ranking = rank_models(summary, reference_models=["reference"])
    assert list(ranking.columns) == list(RANKING_COLUMNS)
    for _tendon, group in ranking.groupby("tendon"):
        assert list(group["model"]) == ["off", "far", "reference"]
        assert list(group["model_kind"]) == ["muscle", "muscle", "reference"]
        assert list(group["rank"].iloc[:2]) == [1, 2] and pd.isna(group["rank"].iloc[2])
        assert group["score_percent"].tolist() == pytest.approx([15.0, 50.0, 0.0], abs=1e-9)
    assert (ranking["score_definition"] == SCORE_DEFINITION).all()
    assert "K/F" in SCORE_DEFINITION and "beta/F" in SCORE_DEFINITION
    lines = headline(ranking, label=str.upper)
    assert lines[0].startswith("Elastic tendon: OFF is closest") and "next FAR" in lines[0]
    assert not any("REFERENCE is closest" in line or "next REFERENCE" in line for line in lines)
    assert "Rigid tendon: reference model REFERENCE (a known answer, not ranked)" in lines[-1]
    # without reference models every model is ranked, as before
    assert list(rank_models(summary)["rank"].iloc[:3]) == [1, 2, 3]


def test_the_registry_marks_the_spring_damper_as_the_reference_model():
    from vexatlab.models import registry

    assert [n for n in registry.names() if registry.get(n).is_reference] == ["spring-damper"]


def test_a_model_without_comparable_cells_ranks_last_with_nan():
    summary = _summary({"good": (1.2, 1.2), "broken": (1.0, 1.0)})
    summary.loc[summary["model"] == "broken", "norm_stiffness_per_mm"] = np.nan
    ranking = rank_models(summary)
    last = ranking[ranking["tendon"] == "elastic"].iloc[-1]
    assert last["model"] == "broken" and np.isnan(last["score_percent"])
    assert int(last["n_cells"]) == 0


def test_comparison_rows_normalise_by_the_force():
    trials = pd.DataFrame({
        "trial_id": ["a"], "model": ["m"], "tendon": ["rigid"], "fit": ["fig12"],
        "amplitude_mm": [1.6], "bandwidth_hz": [90.0], "target_force_N": [5.0],
        "nominal_force_N": [4.0], "activation": [0.2], "stiffness_N_per_m": [2000.0],
        "damping_Ns_per_m": [8.0], "vaf": [0.5], "band_lo_hz": [4.0], "band_hi_hz": [80.0],
        "status": ["ok"], "error": [""], "wall_s": [0.1],
    })  # fmt: skip
    row = comparison_rows(trials).iloc[0]
    assert row["norm_stiffness_per_mm"] == pytest.approx(2000.0 / 1000.0 / 4.0)
    assert row["norm_damping_s_per_mm"] == pytest.approx(8.0 / 1000.0 / 4.0)
    assert row["vaf_percent"] == pytest.approx(50.0)


@pytest.fixture(scope="module")
def spring_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sd") / "spring.toml"
    path.write_text(
        'format_version = 1\nmodel = "spring-damper"\n[parameters]\nname = "k2500"\n'
        "stiffness_N_per_m = 2500.0\ndamping_Ns_per_m = 9.0\nforce_offset_N = 0.0\n"
        "rest_length_m = 0.07\n"
    )
    return path


def test_compare_runs_a_users_file_and_recovers_its_impedance(tmp_path, spring_file):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, [
        "compare", "--models", "spring-damper", "--params", f"spring-damper={spring_file}",
        "--quick", "--jobs", "1", "--no-progress", "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    for name in ("comparison.csv", "comparison_tables.csv", "comparison_tables.html",
                 "comparison_tables.tex", "ranking.csv", "report.html", "manifest.json"):
        assert (out / name).is_file(), name  # fmt: skip
    rows = pd.read_csv(out / "comparison.csv")
    assert len(rows) == 2 * 9 and set(rows["model"]) == {"spring-damper"}
    assert (rows["status"] == "ok").all()
    # the user's K and B come back (the known-answer check of the whole pipeline); the
    # reference protocol's shifted derivative puts B up to ~2 % high (issue 11 note)
    assert np.allclose(rows["stiffness_N_per_m"], 2500.0, rtol=0.01)
    assert np.allclose(rows["damping_Ns_per_m"], 9.0, rtol=0.03)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["options"]["params_files"] == {"spring-damper": str(spring_file.resolve())}
    html = (out / "report.html").read_text()
    assert html.index('id="answer"') < html.index('id="tables"') < html.index("<h3>Protocol</h3>")
    # the spring-damper is the reference model: reported, but not ranked as a muscle model
    assert manifest["reference_models"] == ["spring-damper"]
    ranking = pd.read_csv(out / "ranking.csv")
    assert list(ranking["model_kind"]) == ["reference"] and ranking["rank"].isna().all()
    assert "reference model Spring-damper (a known answer, not ranked)" in res.output
    assert "closest to the cat soleus" not in res.output and "Ranking: score = " in res.output
    assert "spring-damper (reference, not ranked)" in html
    # a study written before manifests named the reference models: `report` asks the registry
    del manifest["reference_models"]
    (out / "manifest.json").write_text(json.dumps(manifest))
    (out / "ranking.csv").unlink()
    res = CliRunner().invoke(main, ["report", str(out)])
    assert res.exit_code == 0, res.output
    assert list(pd.read_csv(out / "ranking.csv")["model_kind"]) == ["reference"]


@pytest.mark.parametrize(
    "params, message",
    [("vexat=x.toml", "not among --models"), ("spring-damper", "expected NAME=FILE"),
     ("spring-damper=/nonexistent.toml", "is not a file")],
)  # fmt: skip
def test_compare_params_are_checked_before_any_work(tmp_path, params, message):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", "--models", "spring-damper", "--params", params,
                                    "--out", str(out)])  # fmt: skip
    assert res.exit_code == 2 and message in res.output, res.output
    assert not out.exists()


def test_compare_params_file_of_another_model_is_an_error(tmp_path, spring_file):
    res = CliRunner().invoke(main, [
        "compare", "--models", "vexat,spring-damper", "--params", f"vexat={spring_file}",
        "--out", str(tmp_path / "cmp")])  # fmt: skip
    assert res.exit_code == 2 and "cannot parameterise model 'vexat'" in res.output


def test_ramp_protocol_refuses_when_no_model_can_run_it(tmp_path):
    """A model that cannot serve the protocol is listed "not applicable" (issue 25; see
    tests/test_experiments_capabilities.py); with no model able to, nothing runs."""
    res = CliRunner().invoke(main, ["compare", "--protocol", "herzog-leonard-2002", "--models",
                                    "spring-damper", "--out", str(tmp_path / "c")])
    assert res.exit_code == 2
    assert "no chosen model can run herzog-leonard-2002" in res.output
    assert "spring-damper (rigid): not applicable: spring-damper has no activation" in res.output
    assert not (tmp_path / "c").exists()
