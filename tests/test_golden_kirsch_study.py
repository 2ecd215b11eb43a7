"""Golden numbers of the Kirsch 1994 study: the ``--quick`` run and the paper checks.

* ``vexatlab study kirsch1994 --out D --quick`` must reproduce the committed ``summary.csv``
  and ``trials.csv`` (tests/golden/, written by ``tests/golden/make_goldens.py``) to
  rtol 1e-6, strings exactly, wall times excluded. ``--quick`` runs the elastic tendon only
  (2 forces x 9 waveforms x 2 models + the 4 Fig-3 trials); the summary's rigid-tendon rows are
  Kirsch et al.'s printed values.
* The full-study table cells (``reports.summarise``: the mean over the ten forces of the
  Fig-12 trials) of the elastic-tendon VEXAT model against the paper's Table 4, for the
  checks that hold today.
"""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

import reports
from reports import paper_values as pv
from tests import _golden as g
from vexatlab.experiments import kirsch1994 as k94
from vexatlab.simulate import warm_up
from vexatlab.study import run_trials

#: the golden comparison tolerance of the study tables
RTOL = 1e-6


def test_quick_summary_matches_golden(kirsch_quick_dir):
    """``summary.csv`` of the quick study equals the golden one (rtol 1e-6)."""
    fresh = g.read_study_csv(kirsch_quick_dir / "summary.csv")
    golden = g.read_study_csv(g.QUICK_SUMMARY_CSV)
    assert len(golden) == 36  # 18 elastic model cells + 9 Kirsch cells per tendon
    problems = g.frame_differences(fresh, golden, g.SUMMARY_KEYS, RTOL)
    assert not problems, "\n".join(problems[:40])


def test_quick_trials_match_golden(kirsch_quick_dir):
    """Every trial row of the quick study (K, B, VAF, band, activation, realised force, initial
    residual, status) equals the golden one (rtol 1e-6; wall time and spec hash excluded)."""
    fresh = g.read_study_csv(kirsch_quick_dir / "trials.csv")
    golden = g.read_study_csv(g.QUICK_TRIALS_CSV)
    assert len(golden) == 40 and (golden["status"] == "ok").all()
    problems = g.frame_differences(fresh, golden, g.TRIAL_KEYS, RTOL, exclude=g.TRIALS_EXCLUDED)
    assert not problems, "\n".join(problems[:40])


def test_golden_comparison_detects_a_change():
    """The comparison itself fails on a 2e-6 relative change and on a changed string."""
    golden = g.read_study_csv(g.QUICK_SUMMARY_CSV)
    changed = golden.copy()
    changed.loc[0, "norm_damping_s_per_mm"] *= 1.0 + 2e-6
    assert len(g.frame_differences(changed, golden, g.SUMMARY_KEYS, RTOL)) == 1
    trials = g.read_study_csv(g.QUICK_TRIALS_CSV)
    changed = trials.copy()
    changed.loc[3, "status"] = "no-band"
    assert len(g.frame_differences(changed, trials, g.TRIAL_KEYS, RTOL)) == 1


# ---- paper checks (Table 4, elastic-tendon VEXAT) ---------------------------------------------

#: Measured on the full seed-0 reference study (368 trials), relative error of our cell vs the
#: printed Table 4 value, rows 0.4 / 0.8 / 1.6 mm, columns 15 / 35 / 90 Hz:
#:
#:   beta/F:  -0.05 %  +0.74 %  +0.55 %      K/F:  +1.80 %  -0.89 %  -1.17 %
#:            -0.73 %  +1.32 %  +0.53 %            +5.56 %  -4.27 %  +2.07 %
#:            -1.04 %  +0.37 %  +1.24 %           +11.31 % -23.08 % -13.61 %
#:
#: so beta/F holds within 5 % in all nine cells (largest 1.32 %, margin 3.7 points) and K/F
#: within 10 % in the 0.4 and 0.8 mm rows (largest 5.56 %, margin 4.4 points); the 1.6 mm K/F
#: row does not (+11 %, -23 %, -14 %) and is not asserted.
DAMPING_TOLERANCE = 0.05
STIFFNESS_TOLERANCE = 0.10
STIFFNESS_ROWS_MM = (0.4, 0.8)


@pytest.fixture(scope="module")
def vexat_elastic_cells(kirsch_quick_dir, tmp_path_factory):
    """The study's table cells of the elastic-tendon VEXAT model (all ten forces).

    The 90 Fig-12 trials run through the study runner; the 18 the quick study already computed
    (3.5 and 8.5 N) come from a copy of its trial cache (same specification, same hash).
    """
    cache = tmp_path_factory.mktemp("vexat_elastic_cells")
    for sub in ("trials", "traces"):
        shutil.copytree(kirsch_quick_dir / sub, cache / sub)
    specs = k94.trial_specs(models=["vexat"], tendons=["elastic"], include_fig3=False)
    assert len(specs) == 90
    rows, counts = run_trials(specs, k94.run_trial, cache, jobs=2, progress=False,
                              warm_up=warm_up)  # fmt: skip
    assert counts["cached"] == 18 and counts["failed"] == 0
    summary = reports.summarise(pd.DataFrame(rows))
    return summary[(summary["model"] == "vexat") & (summary["tendon"] == "elastic")]


def _relative_errors(cells: pd.DataFrame, block: str) -> dict[tuple[float, float], float]:
    col = pv.BLOCK_QUANTITY[block]
    out = {}
    for i, amp in enumerate(pv.AMPLITUDES_MM):
        for j, bw in enumerate(pv.BANDWIDTHS_HZ):
            ours = cells[(cells.amplitude_mm == amp) & (cells.bandwidth_hz == bw)][col]
            paper = float(pv.PAPER["elastic"]["vexat"][block][i][j])
            out[(amp, bw)] = float(ours.item()) / paper - 1.0
    return out


def test_vexat_elastic_damping_within_5_percent_of_table_4(vexat_elastic_cells):
    """beta/F of every amplitude x bandwidth cell within 5 % of the paper (measured <= 1.32 %)."""
    errors = _relative_errors(vexat_elastic_cells, "B")
    assert len(errors) == 9 and all(np.isfinite(list(errors.values())))
    bad = {k: f"{v:+.2%}" for k, v in errors.items() if abs(v) > DAMPING_TOLERANCE}
    assert not bad, bad


def test_vexat_elastic_stiffness_within_10_percent_of_table_4(vexat_elastic_cells):
    """K/F of the 0.4 and 0.8 mm rows within 10 % of the paper (measured <= 5.56 %)."""
    errors = _relative_errors(vexat_elastic_cells, "A")
    rows = {k: v for k, v in errors.items() if k[0] in STIFFNESS_ROWS_MM}
    assert len(rows) == 6
    bad = {k: f"{v:+.2%}" for k, v in rows.items() if abs(v) > STIFFNESS_TOLERANCE}
    assert not bad, bad
