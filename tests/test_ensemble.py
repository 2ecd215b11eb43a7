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


@pytest.mark.parametrize("args, message", [
    (["--seeds", "0:2", "--seed", "3"], "not both"),
    (["--seeds", "2:1"], "start:stop"), (["--seeds", "0,0"], "distinct"),
    (["--seeds", "0:5000"], "allowed at most"),
])  # fmt: skip
def test_seeds_option_errors(tmp_path, args, message):
    res = CliRunner().invoke(main, ["study", "kirsch1994", *args, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and message in res.output, res.output
