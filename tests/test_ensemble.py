"""Seed ensembles of the Kirsch study (issue 14): every cell's spread over waveform seeds."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from reports.ensemble import ensemble_summary, paper_in_ensemble
from reports.summary import summarise
from reports.tables import paper_comparison
from vexatlab.cli import main


@pytest.fixture(scope="module")
def ensemble_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("ens") / "study"
    res = CliRunner().invoke(main, [
        "study", "kirsch1994", "--models", "spring-damper", "--tendons", "rigid",
        "--forces-n", "3,6", "--seeds", "0:2", "--jobs", "1", "--no-progress",
        "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    return out


def test_ensemble_statistics_by_hand(ensemble_dir):
    trials = pd.read_csv(ensemble_dir / "trials.csv")
    assert sorted(trials["seed"].unique()) == [0, 1, 2]
    assert len(trials) == 3 * 2 * 9  # seeds × forces × (amplitude, bandwidth)
    ens = pd.read_csv(ensemble_dir / "ensemble_summary.csv")
    cell = ens[(ens["amplitude_mm"] == 1.6) & (ens["bandwidth_hz"] == 90)
               & (ens["quantity"] == "norm_damping_s_per_mm")].iloc[0]  # fmt: skip
    # the oracle: per seed, the mean over the forces of B/1000/F; then across the seeds
    sel = trials[(trials["amplitude_mm"] == 1.6) & (trials["bandwidth_hz"] == 90)]
    per_seed = (sel["damping_Ns_per_m"] / 1000.0 / sel["nominal_force_N"]).groupby(
        sel["seed"]).mean().to_numpy()  # fmt: skip
    assert cell["n_seeds"] == 3
    assert cell["mean"] == pytest.approx(per_seed.mean(), rel=1e-9)
    assert cell["sd"] == pytest.approx(per_seed.std(ddof=1), rel=1e-6)
    assert cell["q025"] == pytest.approx(np.quantile(per_seed, 0.025), rel=1e-9)
    assert cell["min"] <= cell["q025"] <= cell["mean"] <= cell["q975"] <= cell["max"]
    # the pooled table is the ensemble mean of the per-seed cells (equal forces per seed)
    summary = pd.read_csv(ensemble_dir / "summary.csv")
    row = summary[(summary["model"] == "spring-damper") & (summary["amplitude_mm"] == 1.6)
                  & (summary["bandwidth_hz"] == 90)].iloc[0]  # fmt: skip
    assert row["norm_damping_s_per_mm"] == pytest.approx(per_seed.mean(), rel=1e-9)


def test_paper_position_in_the_ensemble():
    rows = []
    for seed, k in enumerate([0.9, 1.0, 1.1, 1.2]):
        rows.append({"trial_id": f"t{seed}", "seed": seed, "model": "vexat", "tendon": "elastic",
                     "fit": "fig12", "amplitude_mm": 0.4, "bandwidth_hz": 15.0,
                     "target_force_N": 5.0, "nominal_force_N": 5.0, "activation": 0.1,
                     "stiffness_N_per_m": 5000.0 * k, "damping_Ns_per_m": 50.0, "vaf": 0.9,
                     "band_lo_hz": 4.0, "band_hi_hz": 15.0, "status": "ok", "error": "",
                     "wall_s": 0.1})  # fmt: skip
    trials = pd.DataFrame(rows)
    comparison = paper_comparison(summarise(trials.drop(columns="seed")))
    out = paper_in_ensemble(comparison, trials)
    cell = out[(out["block"] == "A") & (out["model"] == "vexat") & (out["tendon"] == "elastic")
               & (out["amplitude_mm"] == 0.4) & (out["bandwidth_hz"] == 15)].iloc[0]  # fmt: skip
    values = np.array([0.9, 1.0, 1.1, 1.2])  # K/F in 1/mm: 5000 k / 1000 / 5
    paper = cell["paper_value"]
    assert cell["paper_quantile"] == pytest.approx(np.mean(values < paper))
    lo, hi = np.quantile(values, [0.025, 0.975])
    assert cell["within_ensemble_95"] == bool(lo <= paper <= hi)
    assert ensemble_summary(trials)["n_seeds"].max() == 4


def _seed_trials(norm_damping_s_per_mm) -> pd.DataFrame:
    """Elastic VEXAT trials of the 0.4 mm / 90 Hz cell, one per seed, with the given β/F
    (F = 5 N, so B = β/F × 1000 × 5)."""
    rows = []
    for seed, beta in enumerate(norm_damping_s_per_mm):
        rows.append({"trial_id": f"t{seed}", "seed": seed, "model": "vexat", "tendon": "elastic",
                     "fit": "fig12", "amplitude_mm": 0.4, "bandwidth_hz": 90.0,
                     "target_force_N": 5.0, "nominal_force_N": 5.0, "activation": 0.1,
                     "stiffness_N_per_m": 1400.0, "damping_Ns_per_m": 5000.0 * beta,
                     "vaf": 0.9, "band_lo_hz": 4.0, "band_hi_hz": 90.0, "status": "ok",
                     "error": "", "wall_s": 0.1})  # fmt: skip
    return pd.DataFrame(rows)


def _cell(out: pd.DataFrame, block: str) -> pd.Series:
    return out[(out["block"] == block) & (out["model"] == "vexat") & (out["tendon"] == "elastic")
               & (out["amplitude_mm"] == 0.4) & (out["bandwidth_hz"] == 90)].iloc[0]  # fmt: skip


@pytest.mark.parametrize("text, half", [("0.0039", 5e-5), ("64", 0.5), ("0.00", 0.005),
                                        ("1.02", 0.005), ("0.0125", 5e-5)])  # fmt: skip
def test_printed_half_unit_follows_the_printed_digits(text, half):
    from reports.ensemble import printed_half_unit

    assert printed_half_unit(text) == pytest.approx(half, rel=1e-12)


@pytest.mark.parametrize("text", ["", "4-15", "78-99%", "nan"])
def test_a_cell_without_a_number_is_not_comparable(text):
    from reports.ensemble import NOT_COMPARABLE, paper_verdict, printed_half_unit

    assert np.isnan(printed_half_unit(text))
    assert paper_verdict(text, 1.0, 2.0)[0] == NOT_COMPARABLE


def test_paper_verdict_widens_by_the_printing_precision():
    from reports.ensemble import INSIDE, OUTSIDE, paper_verdict

    # issue 24: printed 0.0039 by the paper and by us, 20-seed range 0.003918-0.003934
    verdict, half, lo, hi = paper_verdict("0.0039", 0.003918, 0.003934)
    assert verdict == INSIDE and half == pytest.approx(5e-5)
    assert (lo, hi) == pytest.approx((0.003868, 0.003984), rel=1e-12)
    assert paper_verdict("0.0039", 0.003951, 0.00400)[0] == OUTSIDE  # 0.0039 + h < 0.003951
    assert paper_verdict("0.0039", 0.00380, 0.003849)[0] == OUTSIDE
    # the widening follows the digits printed, not the value: "0.39" has h = 0.005
    assert paper_verdict("0.39", 0.3918, 0.3934)[0] == INSIDE
    assert paper_verdict("0.390", 0.3918, 0.3934)[0] == OUTSIDE
    # the boundary is exact: 64 printed stands for [63.5, 64.5]
    assert paper_verdict("64", 64.5, 70.0)[0] == INSIDE
    assert paper_verdict("64", 64.50000000001, 70.0)[0] == OUTSIDE


def test_paper_in_ensemble_a_printed_match_is_inside_and_bands_are_not_counted():
    """The synthetic table of issue 24: the paper's β/F 0.0039 (elastic VEXAT, 0.4 mm, 90 Hz)
    against 20 seeds between 0.003918 and 0.003934 is inside; the band cells (block D) and the
    cells no seed ran are neither inside nor outside."""
    from reports.ensemble import INSIDE, NOT_COMPARABLE, agreement_by_block, cells_outside

    trials = _seed_trials(np.linspace(0.003918, 0.003934, 20))
    comparison = paper_comparison(summarise(trials.drop(columns="seed")))
    out = paper_in_ensemble(comparison, trials)
    cell = _cell(out, "B")
    assert cell["paper_text"] == "0.0039" and cell["ensemble_n_seeds"] == 20
    assert 0.003918 <= cell["ensemble_q025"] < cell["ensemble_q975"] <= 0.003934
    assert cell["ensemble_verdict"] == INSIDE and cell["within_ensemble_95"] == True  # noqa: E712
    band = _cell(out, "D")
    assert band["ensemble_verdict"] == NOT_COMPARABLE and pd.isna(band["within_ensemble_95"])
    # only the A, B and C cells of the one cell that ran can be compared
    assert (out["ensemble_verdict"] != NOT_COMPARABLE).sum() == 3
    assert out["within_ensemble_95"].notna().sum() == 3
    by_block = agreement_by_block(out)
    total = by_block.iloc[-1]
    assert total["table"] == "all" and total["n_cells"] == len(out) == 144
    assert total["n_comparable"] == 3 and total["n_not_comparable"] == 141
    assert total["n_inside"] + total["n_outside"] == 3
    assert (by_block[by_block["block"] == "D"]["n_comparable"] == 0).all()
    b_row = by_block[(by_block["table"] == 4) & (by_block["block"] == "B")
                     & (by_block["model"] == "vexat")].iloc[0]  # fmt: skip
    assert (b_row["n_cells"], b_row["n_comparable"], b_row["n_inside"]) == (9, 1, 1)
    named = cells_outside(out)
    assert len(named) == total["n_outside"]
    assert not ((named["block"] == "B") & (named["model"] == "vexat")).any()


@pytest.mark.parametrize("args, message", [
    (["--seeds", "0:2", "--seed", "3"], "not both"),
    (["--seeds", "2:1"], "start:stop"), (["--seeds", "0,0"], "distinct"),
    (["--seeds", "0:5000"], "allowed at most"),
])  # fmt: skip
def test_seeds_option_errors(tmp_path, args, message):
    res = CliRunner().invoke(main, ["study", "kirsch1994", *args, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and message in res.output, res.output


# ---- Tables 4/5 print mean ± SD, Figs 7/8 draw the spread (a synthetic 4-seed ensemble) ------

SEED_SCALE = (0.96, 1.0, 1.02, 1.06)  # K of seed s: the synthetic K times SEED_SCALE[s]


def _ensemble_study(root):
    """The synthetic study (tests._synthetic_study) as 4 waveform seeds whose stiffness is
    scaled by SEED_SCALE; returns the folder."""
    import json

    from tests._synthetic_study import make_study

    study = make_study(root)
    one = pd.read_csv(study / "trials.csv", dtype={"trial_id": str, "error": str})
    runs = []
    for seed, scale in enumerate(SEED_SCALE):
        t = one.copy()
        t["stiffness_N_per_m"] *= scale
        t["trial_id"] = t["trial_id"] + f"s{seed}"
        t.insert(1, "seed", seed)
        runs.append(t)
    pd.concat(runs, ignore_index=True).to_csv(study / "trials.csv", index=False)
    for seed in range(1, len(SEED_SCALE)):  # the traces of Figs 6/16 (one per trial id)
        for tid in one["trial_id"]:
            src = study / "traces" / f"{tid}.npz"
            if src.exists():
                (study / "traces" / f"{tid}s{seed}.npz").write_bytes(src.read_bytes())
    for tid in one["trial_id"]:
        src = study / "traces" / f"{tid}.npz"
        if src.exists():
            src.rename(study / "traces" / f"{tid}s0.npz")
    manifest = json.loads((study / "manifest.json").read_text())
    manifest["options"]["seeds"] = list(range(len(SEED_SCALE)))
    (study / "manifest.json").write_text(json.dumps(manifest))
    return study


@pytest.fixture(scope="module")
def synthetic_ensemble(tmp_path_factory):
    import reports

    study = _ensemble_study(tmp_path_factory.mktemp("synth_ens"))
    reports.build_report(study)
    return study


def test_tables_print_mean_and_sd_over_the_seeds(synthetic_ensemble):
    trials = pd.read_csv(synthetic_ensemble / "trials.csv")
    table = pd.read_csv(synthetic_ensemble / "table4_elastic_tendon.csv")
    assert "sd" in table.columns
    cell = table[(table["block"] == "A") & (table["column"] == "vexat")
                 & (table["amplitude_mm"] == 0.8)
                 & (table["bandwidth_hz"] == 35)].iloc[0]  # fmt: skip
    # the oracle: per seed, the mean over the ok forces of K/1000/F; mean and SD over seeds
    sel = trials[(trials["model"] == "vexat") & (trials["tendon"] == "elastic")
                 & (trials["fit"] == "fig12") & (trials["status"] == "ok")
                 & (trials["amplitude_mm"] == 0.8) & (trials["bandwidth_hz"] == 35)]  # fmt: skip
    per_seed = (sel["stiffness_N_per_m"] / 1000.0 / sel["nominal_force_N"]).groupby(
        sel["seed"]).mean().to_numpy()  # fmt: skip
    assert len(per_seed) == 4 and per_seed.std(ddof=1) > 0.01
    assert cell["value"] == pytest.approx(per_seed.mean(), rel=1e-9)
    assert cell["sd"] == pytest.approx(per_seed.std(ddof=1), rel=1e-9)
    assert cell["text"] == f"{per_seed.mean():1.2f} \u00b1 {per_seed.std(ddof=1):1.2f}"
    # the Kirsch column and block D print as in one-seed tables
    kirsch = table[(table["column"] == "kirsch") & (table["block"] == "A")]
    assert not kirsch["text"].str.contains("\u00b1").any()
    assert not table[table["block"] == "D"]["text"].str.contains("\u00b1").any()
    html = (synthetic_ensemble / "report.html").read_text()
    assert f"{per_seed.mean():1.2f} \u00b1 {per_seed.std(ddof=1):1.2f}" in html
    assert "SD over the seeds" in html and "4 waveform seeds" in html
    tex = (synthetic_ensemble / "table4_elastic_tendon.tex").read_text()
    assert r"$\pm$" in tex and "\u00b1" not in tex
    # the paper comparison still compares the means (its texts are the mean alone)
    comparison = pd.read_csv(synthetic_ensemble / "paper_comparison.csv")
    assert not comparison["ours_text"].astype(str).str.contains("\u00b1").any()


def test_the_ensemble_agreement_is_written_per_block_with_the_cells_outside(synthetic_ensemble):
    from reports.ensemble import BY_BLOCK_FILE, OUTSIDE_FILE

    placed = pd.read_csv(synthetic_ensemble / "paper_comparison.csv")
    by_block = pd.read_csv(synthetic_ensemble / BY_BLOCK_FILE)
    outside = pd.read_csv(synthetic_ensemble / OUTSIDE_FILE)
    verdict = placed["ensemble_verdict"]
    assert set(verdict) <= {"inside", "outside", "not comparable"}
    # band cells are never counted; within_ensemble_95 is empty for them
    assert (verdict[placed["block"] == "D"] == "not comparable").all()
    assert placed.loc[placed["block"] == "D", "within_ensemble_95"].isna().all()
    assert (placed["within_ensemble_95"].dropna() == (verdict[verdict != "not comparable"]
                                                      == "inside")).all()  # fmt: skip
    total = by_block.iloc[-1]
    assert total["table"] == "all"
    assert total["n_inside"] == (verdict == "inside").sum()
    assert total["n_comparable"] == (verdict != "not comparable").sum() > 0
    assert by_block.iloc[:-1]["n_cells"].sum() == len(placed)
    assert len(outside) == total["n_outside"] == (verdict == "outside").sum()
    html = (synthetic_ensemble / "report.html").read_text()
    assert (f"{total['n_inside']} of {total['n_comparable']} comparable cells inside" in html
            and 'id="ensemble-agreement"' in html and BY_BLOCK_FILE in html)  # fmt: skip


def test_one_seed_tables_have_no_spread(tmp_path):
    import reports
    from tests._synthetic_study import make_study

    study = make_study(tmp_path)
    reports.build_report(study)
    table = pd.read_csv(study / "table4_elastic_tendon.csv")
    assert "sd" not in table.columns
    assert not table["text"].astype(str).str.contains("\u00b1").any()
    assert "\u00b1" not in (study / "report.html").read_text()


def test_figs_7_and_8_draw_the_seed_spread(synthetic_ensemble, tmp_path, monkeypatch):
    from reports import figures_kirsch as fk
    from reports.ensemble import ensemble_summary
    from reports.summary import read_trials
    from tests._support import spy_legends

    seen = spy_legends(monkeypatch)
    trials = read_trials(synthetic_ensemble / "trials.csv")
    spread = ensemble_summary(trials)
    fk.write_kirsch_figures(synthetic_ensemble, summarise(trials), trials, None,
                            out_dir=tmp_path, spread=spread)  # fmt: skip
    assert "VEXAT 2.5-97.5 % over 4 seeds" in seen[fk.FIG_FILES["fig7"]]
    assert "Hill mean over seeds" in seen[fk.FIG_FILES["fig7"]]
    assert "whiskers: 2.5-97.5 % over 4 seeds (Kirsch: min-max)" in seen[fk.FIG_FILES["fig8"]]
    # one seed: the figures' legends are those of today
    one = trials[trials["seed"] == 0].drop(columns="seed")
    fk.write_kirsch_figures(synthetic_ensemble, summarise(one), one, None, out_dir=tmp_path)
    assert not any("seeds" in t for t in seen[fk.FIG_FILES["fig7"]])
    assert not any("seeds" in t for t in seen[fk.FIG_FILES["fig8"]])


def test_force_spread_by_hand():
    from reports.figures_kirsch import force_spread

    rows = pd.DataFrame({"target_force_N": [5.0] * 4 + [2.0] * 4,
                         "nominal_force_N": [5.1] * 4 + [2.1] * 4,
                         "k": [1.0, 2.0, 3.0, 4.0, 10.0, 20.0, np.nan, 40.0]})  # fmt: skip
    st = force_spread(rows, "k", scale=0.5)
    assert list(st["force_N"]) == [2.1, 5.1]  # sorted by force
    assert list(st["n_seeds"]) == [3, 4]  # the NaN seed is left out
    assert st["mean"].tolist() == pytest.approx([35.0 / 3, 1.25])
    lo, hi = np.quantile([0.5, 1.0, 1.5, 2.0], [0.025, 0.975])
    assert (st["q025"].iloc[1], st["q975"].iloc[1]) == pytest.approx((lo, hi))


def test_fig8_whiskers_are_the_seed_quantiles():
    from reports.figures_kirsch import _seed_range

    spread = pd.DataFrame({"tendon": "elastic", "model": "vexat", "quantity": "vaf_percent",
                           "bandwidth_hz": 35.0, "amplitude_mm": [0.4, 1.6],
                           "q025": [80.0, 70.0], "q975": [90.0, 85.0]})  # fmt: skip
    low, high = _seed_range(spread, "vexat", "elastic", "vaf_percent", 35.0)
    np.testing.assert_array_equal(low, [80.0, np.nan, 70.0])
    np.testing.assert_array_equal(high, [90.0, np.nan, 85.0])
