"""Regenerate the golden files of tests/golden/ -- deliberately, never from a test.

Usage (from the repository root, in the project's virtual environment)::

    python tests/golden/make_goldens.py            # everything
    python tests/golden/make_goldens.py quick      # the --quick Kirsch study only
    python tests/golden/make_goldens.py trajectories
    python tests/golden/make_goldens.py paper-variant   # the paper-text variant's study

What is written
---------------
kirsch_quick_summary.csv, kirsch_quick_trials.csv
    ``summary.csv`` and ``trials.csv`` (without ``wall_s``) of
    ``vexatlab study kirsch1994 --out D --quick`` (seed 0, reference variant; the quick set is
    2 forces x 9 waveforms x 2 models with the elastic tendon, plus the 4 Fig-3 trials).
kirsch_paper_variant_summary.csv, kirsch_paper_variant_trials.csv
    The same two files of ``vexatlab study kirsch1994 --variant paper --models vexat,hill
    --tendons elastic,rigid --forces-n 5.5 --out D`` (seed 0; 36 Fig-12 trials and the 8
    Fig-3 trials): they pin the paper-text variant's settings (waveform, time grid,
    derivative, band rule, objective, initialiser) on the muscle models.
kirsch_trajectory_<model>_<tendon>.npz
    One full 1.6 mm / 90 Hz Kirsch trial (5.5 N target, Fig-12 fit) per model and tendon,
    run through the study's own trial function: inputs, activation, tendon force, every
    impedance output (names containing "stiffness" or "damping"), the states, and the solver
    settings and trial specification as JSON.

Regenerating changes the numbers the tests hold the product to: do it only for an intended
change of results, and say why in the commit message.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from tests import _golden as g  # noqa: E402


def make_quick(jobs: int = 2) -> None:
    """The --quick study's summary.csv and trials.csv."""
    _make_study(g.run_quick_study, g.QUICK_SUMMARY_CSV, g.QUICK_TRIALS_CSV, jobs)


def make_paper_variant(jobs: int = 2) -> None:
    """The paper-text variant study's summary.csv and trials.csv."""
    _make_study(g.run_paper_variant_study, g.PAPER_VARIANT_SUMMARY_CSV,
                g.PAPER_VARIANT_TRIALS_CSV, jobs)  # fmt: skip


def _make_study(run, summary_csv: Path, trials_csv: Path, jobs: int) -> None:
    """Run one golden study (``run(out_dir, jobs=...)``); copy its summary.csv and trials.csv."""
    with tempfile.TemporaryDirectory() as tmp:
        out = run(Path(tmp) / "study", jobs=jobs)
        shutil.copyfile(out / "summary.csv", summary_csv)
        trials = g.read_study_csv(out / "trials.csv").drop(columns=["wall_s"])
        # the study writes %.10g floats: the golden keeps exactly the digits the product wrote
        trials.to_csv(trials_csv, index=False, float_format="%.10g", lineterminator="\n")
    print(f"wrote {summary_csv.name}, {trials_csv.name}")


def make_trajectories() -> None:
    """One golden trajectory per model and tendon."""
    for model, tendon in g.TRAJECTORY_MODELS:
        spec = g.trajectory_spec(model, tendon)
        result, sim = g.run_kirsch_trial_capturing(spec)
        arrays = g.trajectory_arrays(sim, result.row["activation"])
        meta = {"spec": spec, "solver": g.solver_settings(sim)}
        path = g.trajectory_path(model, tendon)
        np.savez_compressed(path, meta_json=np.array(json.dumps(meta, sort_keys=True)), **arrays)
        print(f"wrote {path.name} ({len(arrays)} arrays, {path.stat().st_size} bytes)")


def main(argv: list[str]) -> None:
    """Regenerate the goldens named in ``argv`` (default: all)."""
    sets = ("quick", "trajectories", "paper-variant")
    what = set(argv) or set(sets)
    unknown = what - set(sets)
    if unknown:
        raise SystemExit(f"unknown golden set(s) {sorted(unknown)}; allowed: {', '.join(sets)}")
    g.GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    if "quick" in what:
        make_quick()
    if "trajectories" in what:
        make_trajectories()
    if "paper-variant" in what:
        make_paper_variant()


if __name__ == "__main__":
    main(sys.argv[1:])
