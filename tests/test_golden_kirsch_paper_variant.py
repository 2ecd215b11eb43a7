"""Golden numbers of the paper-text variant of the Kirsch 1994 study (issue 24).

``vexatlab study kirsch1994 --variant paper --models vexat,hill --tendons elastic,rigid
--forces-n 5.5 --out D`` (:data:`tests._golden.PAPER_VARIANT_ARGS`, 44 trials) must reproduce
the committed ``summary.csv`` and ``trials.csv`` (``tests/golden/kirsch_paper_variant_*.csv``,
written by ``python tests/golden/make_goldens.py paper-variant``) to rtol 1e-6, strings
exactly, wall times and spec hashes excluded. Before these, the paper variant ran in the tests
only on the spring-damper: its band rule set to the reference's moved K by up to 3.3 % and the
whole suite passed.
"""

from __future__ import annotations

import json

import pytest

from tests import _golden as g

RTOL = 1e-6

#: the paper-text variant's settings as the paper describes them (spec kirsch1994 §6)
PAPER_SETTINGS = {
    "waveform_variant": "paper",
    "time_grid": "uniform",
    "derivative": "correct",
    "band_rule": "paper",
    "objective": "least-squares",
    "vexat_initialiser": "equilibrium",
}


@pytest.fixture(scope="module")
def paper_variant_dir(tmp_path_factory):
    return g.run_paper_variant_study(tmp_path_factory.mktemp("kirsch_paper_variant"), jobs=2)


def test_paper_variant_settings_are_recorded(paper_variant_dir):
    manifest = json.loads((paper_variant_dir / "manifest.json").read_text())
    assert manifest["variant"] == "paper"
    assert manifest["variant_settings"] == PAPER_SETTINGS


def test_paper_variant_summary_matches_golden(paper_variant_dir):
    """``summary.csv`` (VEXAT and Hill, both tendons, and Kirsch's cells) equals the golden."""
    fresh = g.read_study_csv(paper_variant_dir / "summary.csv")
    golden = g.read_study_csv(g.PAPER_VARIANT_SUMMARY_CSV)
    assert len(golden) == 54  # 2 tendons x (2 models + Kirsch) x 9 cells
    problems = g.frame_differences(fresh, golden, g.SUMMARY_KEYS, RTOL)
    assert not problems, "\n".join(problems[:40])


def test_paper_variant_trials_match_golden(paper_variant_dir):
    """Every trial row (K, B, VAF, band, activation, realised force, initial residual, status)
    equals the golden one (rtol 1e-6)."""
    fresh = g.read_study_csv(paper_variant_dir / "trials.csv")
    golden = g.read_study_csv(g.PAPER_VARIANT_TRIALS_CSV)
    assert len(golden) == 44 and (golden["status"] == "ok").all()
    assert set(golden["model"]) == {"vexat", "hill"} and set(golden["tendon"]) == {
        "elastic", "rigid"}  # fmt: skip
    problems = g.frame_differences(fresh, golden, g.TRIAL_KEYS, RTOL, exclude=g.TRIALS_EXCLUDED)
    assert not problems, "\n".join(problems[:40])
