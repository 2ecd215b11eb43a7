"""Tests of ``reports.summarise`` on the synthetic study of :mod:`tests._synthetic_study`."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

import reports
from reports.summary import SUMMARY_COLUMNS
from tests._synthetic_study import make_study


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_study(tmp_path_factory.mktemp("synthetic"))


def test_summary_columns_and_groups(study: Path) -> None:
    trials = reports.read_trials(study / "trials.csv")
    summary = reports.summarise(trials)
    assert list(summary.columns) == SUMMARY_COLUMNS
    # 2 tendons x (vexat, hill, kirsch) x 9 waveforms
    assert len(summary) == 2 * 3 * 9
    kirsch = summary[summary["model"] == "kirsch"]
    assert set(kirsch["tendon"]) == {"elastic", "rigid"}
    row = kirsch[(kirsch["amplitude_mm"] == 0.4) & (kirsch["bandwidth_hz"] == 35.0)].iloc[0]
    assert row["norm_stiffness_per_mm"] == pytest.approx(0.85)
    assert row["norm_damping_s_per_mm"] == pytest.approx(0.0049)
    assert (row["min_vaf_percent"], row["max_vaf_percent"]) == (78.0, 99.0)
    blank = kirsch[(kirsch["amplitude_mm"] == 0.8) & (kirsch["bandwidth_hz"] == 90.0)]
    assert blank["norm_stiffness_per_mm"].isna().all()


def test_summary_means_over_ok_fig12_trials(study: Path) -> None:
    trials = reports.read_trials(study / "trials.csv")
    summary = reports.summarise(trials)
    sel = (summary["model"] == "vexat") & (summary["tendon"] == "elastic")
    row = summary[sel & (summary["amplitude_mm"] == 0.4) & (summary["bandwidth_hz"] == 15.0)]
    row = row.iloc[0]
    assert (row["n_trials"], row["n_failed"]) == (3, 1)
    t = trials[
        (trials["model"] == "vexat") & (trials["tendon"] == "elastic") & (trials["fit"] == "fig12")
        & (trials["amplitude_mm"] == 0.4) & (trials["bandwidth_hz"] == 15.0)
        & (trials["status"] == "ok")
    ]  # fmt: skip
    expected = (t["stiffness_N_per_m"] / 1000 / t["nominal_force_N"]).to_numpy()
    assert row["norm_stiffness_per_mm"] == pytest.approx(expected.mean())
    assert row["min_norm_stiffness_per_mm"] == pytest.approx(expected.min())
    assert row["max_norm_stiffness_per_mm"] == pytest.approx(expected.max())
    assert row["vaf_percent"] == pytest.approx(100 * t["vaf"].mean())
    # fig3 trials (5 N) never enter the summary: 3 forces per group
    assert set(summary.loc[summary["model"] != "kirsch", "n_trials"]) == {3}


def test_summary_csv_is_byte_identical(study: Path, tmp_path: Path) -> None:
    trials = reports.read_trials(study / "trials.csv")
    a = reports.write_summary(reports.summarise(trials), tmp_path / "a.csv").read_bytes()
    shuffled = trials.sample(frac=1.0, random_state=3)
    b = reports.write_summary(reports.summarise(shuffled), tmp_path / "b.csv").read_bytes()
    assert a == b
    assert b"0.0049" in a and b"\r\n" not in a


def test_read_trials_names_missing_columns(tmp_path: Path) -> None:
    pd.DataFrame({"trial_id": ["a"], "model": ["vexat"]}).to_csv(tmp_path / "t.csv", index=False)
    with pytest.raises(ValueError, match="tendon"):
        reports.read_trials(tmp_path / "t.csv")
