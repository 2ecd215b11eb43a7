"""Issue 24: a Kirsch trial whose spring-damper fit has a poorly determined K is counted ok
without a word. The study now records each trial's share of K (and B) in the fitted
impedance (``trial_diagnostics.csv``, the manifest's ``poorly_determined``) and prints one
warning line; ``trials.csv`` and the trial counts are unchanged.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from tests._golden import read_study_csv
from vexatlab.cli import main
from vexatlab.experiments import kirsch1994_study as ks

#: four trials of ``study kirsch1994 --params m.toml --models hill --tendons rigid --quick``
#: on issue 24's 1200 N muscle at 474.46 N (K, B, band as measured): the first three are
#: damping-dominated (K's share at the lowest band bin 0.028, 0.012, 0.045), the last is an
#: elastic-tendon-like fit (share 0.96), and a failed trial
ROWS = [
    ("hill", "rigid", "ok", 2238.571695, 3900.860769, 3.251953, 15.0),
    ("hill", "rigid", "ok", 871.482656, 3574.921224, 3.251953, 15.0),
    ("hill", "rigid", "ok", -2673.098261, 2923.080615, 3.251953, 15.0),
    ("vexat", "elastic", "ok", 1198.900974, 20.55008176, 3.251953, 15.6),
    ("vexat", "elastic", "failed", np.nan, np.nan, np.nan, np.nan),
]


def _trials() -> pd.DataFrame:
    cols = ["model", "tendon", "status", "stiffness_N_per_m", "damping_Ns_per_m",
            "band_lo_hz", "band_hi_hz"]  # fmt: skip
    df = pd.DataFrame(ROWS, columns=cols)
    df.insert(0, "trial_id", [f"t{i}" for i in range(len(df))])
    return df


def test_shares_are_k_and_b_fractions_of_the_fitted_impedance():
    """|K| / |K + j w_lo B| and |w_hi B| / |K + j w_hi B|, by hand on one trial."""
    k, b = ks.impedance_shares(2238.571695, 3900.860769, 3.251953, 15.0)
    assert k == pytest.approx(2238.571695 / abs(2238.571695 + 2j * np.pi * 3.251953 * 3900.860769))
    assert k == pytest.approx(0.0281, abs=1e-4)
    wb = 2 * np.pi * 15.0 * 3900.860769
    assert b == pytest.approx(wb / abs(2238.571695 + 1j * wb))


def test_damping_dominated_trials_are_flagged_and_counted():
    """The three damping-dominated rigid Hill trials are flagged (K only), the VEXAT one not,
    the failed one neither; the counts are per model/tendon."""
    diag = ks.trial_diagnostics(_trials())
    assert diag["stiffness_poorly_determined"].tolist() == [True, True, True, False, False]
    assert not diag["damping_poorly_determined"].any()
    assert np.isnan(diag["stiffness_share"].iloc[4])
    record = ks.determinacy_counts(diag)
    assert record["threshold_share"] == ks.POORLY_DETERMINED_SHARE == 0.2
    assert record["groups"] == {
        "hill/rigid": {"ok_trials": 3, "stiffness": 3, "damping": 0},
        "vexat/elastic": {"ok_trials": 1, "stiffness": 0, "damping": 0},
    }
    line = ks.determinacy_warning(record)
    assert line.startswith("warning: ") and "\n" not in line
    assert "hill/rigid: K in 3 of 3 trials" in line and "vexat" not in line and "20 %" in line


def test_no_warning_when_every_fit_is_determined():
    diag = ks.trial_diagnostics(_trials().iloc[3:])
    assert ks.determinacy_warning(ks.determinacy_counts(diag)) is None


def test_quick_study_has_no_poorly_determined_trial(kirsch_quick_dir):
    """The default --quick study (elastic tendon) flags nothing and writes the diagnostics;
    its trials.csv keeps its schema (the golden tests compare its values)."""
    manifest = json.loads((kirsch_quick_dir / "manifest.json").read_text())
    groups = manifest["poorly_determined"]["groups"]
    assert set(groups) == {"hill/elastic", "vexat/elastic"}
    assert all(g["stiffness"] == 0 and g["damping"] == 0 for g in groups.values())
    assert ks.TRIAL_DIAGNOSTICS_CSV in manifest["files"]
    diag = read_study_csv(kirsch_quick_dir / ks.TRIAL_DIAGNOSTICS_CSV)
    trials = read_study_csv(kirsch_quick_dir / "trials.csv")
    assert list(trials.columns) == ks.TRIAL_COLUMNS
    assert diag["trial_id"].tolist() == trials["trial_id"].tolist() and len(diag) == 40


def test_rigid_hill_on_a_1200_N_muscle_warns(tmp_path):
    """Issue 24's run at one force: the rigid-tendon Hill fits are damping-dominated; the study
    prints one warning line naming them, still counts them ok and exits 0."""
    muscle = tmp_path / "m.toml"
    runner = CliRunner()
    made = runner.invoke(main, ["muscle", "new", "--max-isometric-force-N", "1200",
                                "--optimal-fiber-length-m", "0.08", "--pennation-deg", "10",
                                "--max-contraction-velocity", "10", "--tendon-slack-length-m",
                                "0.25", "--out", str(muscle)])  # fmt: skip
    assert made.exit_code == 0, made.output
    out = tmp_path / "study"
    res = runner.invoke(main, ["study", "kirsch1994", "--params", str(muscle), "--models", "hill",
                               "--tendons", "rigid", "--quick", "--forces-n", "474.459778",
                               "--out", str(out), "--jobs", "1", "--no-progress"])  # fmt: skip
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stderr.splitlines() if "poorly determined" in ln]
    assert len(lines) == 1, res.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    g = manifest["poorly_determined"]["groups"]["hill/rigid"]
    assert manifest["counts"]["ok"] == g["ok_trials"] == 9
    # measured: all 9 (K's shares 0.012-0.162; fitted K -2673 to 15580 N/m)
    assert g["stiffness"] == 9 and g["damping"] == 0
    assert "hill/rigid: K in 9 of 9 trials;" in lines[0]
    diag = read_study_csv(out / ks.TRIAL_DIAGNOSTICS_CSV)
    assert diag["stiffness_share"].max() == pytest.approx(0.1616, abs=1e-3)
    assert diag["stiffness_poorly_determined"].all()


def test_compare_prints_the_poorly_determined_warning_too(tmp_path):
    """``compare`` runs the same study: its damping-dominated fits get the same one line."""
    muscle = tmp_path / "m.toml"
    runner = CliRunner()
    made = runner.invoke(main, ["muscle", "new", "--max-isometric-force-N", "1200",
                                "--optimal-fiber-length-m", "0.08", "--pennation-deg", "10",
                                "--max-contraction-velocity", "10", "--tendon-slack-length-m",
                                "0.25", "--out", str(muscle)])  # fmt: skip
    assert made.exit_code == 0, made.output
    res = runner.invoke(main, ["compare", "--models", "hill", "--tendons", "rigid", "--params",
                               f"hill={muscle}", "--quick", "--forces-n", "474.459778",
                               "--out", str(tmp_path / "cmp"), "--jobs", "1",
                               "--no-progress"])  # fmt: skip
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stderr.splitlines() if "poorly determined" in ln]
    assert len(lines) == 1, res.stderr
    assert "hill/rigid: K in 9 of 9 trials;" in lines[0]
