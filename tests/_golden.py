"""Shared code of the golden-data tests and of ``tests/golden/make_goldens.py``.

The golden files under ``tests/golden/`` pin what the product computes today. They are written
only by ``python tests/golden/make_goldens.py`` (a deliberate act, reviewed in the diff); the
tests read them and never write them.

Everything that produces a golden number goes through the product's own code path:

* the ``--quick`` Kirsch study through the CLI (:func:`run_quick_study`);
* single Kirsch trials through :func:`vexatlab.experiments.kirsch1994.run_trial` with the
  study's own trial specification (:func:`trajectory_spec`), the simulation result captured
  on its way out of :func:`vexatlab.simulate.simulate` (:func:`run_kirsch_trial_capturing`), so
  the waveform, operating point, activation, damping, initial state and integrator settings
  are exactly the study's.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
QUICK_SUMMARY_CSV = GOLDEN_DIR / "kirsch_quick_summary.csv"
QUICK_TRIALS_CSV = GOLDEN_DIR / "kirsch_quick_trials.csv"
PAPER_VARIANT_SUMMARY_CSV = GOLDEN_DIR / "kirsch_paper_variant_summary.csv"
PAPER_VARIANT_TRIALS_CSV = GOLDEN_DIR / "kirsch_paper_variant_trials.csv"
#: the paper-text variant's golden study: VEXAT and Hill, both tendons, one force (5.5 N), the
#: nine waveforms, plus the Fig-3 trials (5 N, 1.6 mm, 15 and 90 Hz): 44 trials
PAPER_VARIANT_ARGS = ("--variant", "paper", "--models", "vexat,hill", "--tendons",
                      "elastic,rigid", "--forces-n", "5.5")  # fmt: skip

#: trials.csv columns that are not results (wall time) or not numbers of the model (the
#: content hash of the specification, which names the cache file)
TRIALS_EXCLUDED = ("wall_s", "trial_id")
#: columns that identify a trial of the Kirsch study
TRIAL_KEYS = ["model", "tendon", "fit", "amplitude_mm", "bandwidth_hz", "target_force_N"]
#: summary.csv columns that identify a table cell
SUMMARY_KEYS = ["tendon", "model", "amplitude_mm", "bandwidth_hz"]

#: The golden trajectories: one full 1.6 mm / 90 Hz Kirsch trial per model and tendon at the
#: 5.5 N target of the table runs (Fig-12 fit, seed 0, reference variant). 5.5 N lies below
#: the 8.5 N from which the reference's greedy initialiser traps the elastic VEXAT model on
#: the slack-tendon branch, so every model starts from its equilibrium.
TRAJECTORY_MODELS = (("vexat", "elastic"), ("vexat", "rigid"), ("hill", "elastic"),
                     ("hill", "rigid"))  # fmt: skip
TRAJECTORY_AMPLITUDE_MM = 1.6
TRAJECTORY_BANDWIDTH_HZ = 90.0
TRAJECTORY_FORCE_N = 5.5
#: solver settings recorded with a trajectory (exactly compared)
SOLVER_KEYS = ("method", "scheme", "rtol", "atol", "max_step_s", "norm_control", "output",
               "jacobian")  # fmt: skip


def trajectory_path(model: str, tendon: str) -> Path:
    """Golden file of one trajectory."""
    return GOLDEN_DIR / f"kirsch_trajectory_{model}_{tendon}.npz"


# ---- the quick study ----------------------------------------------------------------------------


def run_quick_study(out_dir: Path, jobs: int = 2) -> Path:
    """Run ``vexatlab study kirsch1994 --out OUT --quick`` (through the CLI) and return OUT."""
    return run_study_cli(out_dir, ("--quick",), jobs=jobs)


def run_paper_variant_study(out_dir: Path, jobs: int = 2) -> Path:
    """Run ``vexatlab study kirsch1994 --out OUT`` with :data:`PAPER_VARIANT_ARGS` (the
    paper-text variant on VEXAT and Hill) through the CLI and return OUT."""
    return run_study_cli(out_dir, PAPER_VARIANT_ARGS, jobs=jobs)


def run_study_cli(out_dir: Path, options: Sequence[str], jobs: int = 2) -> Path:
    """Run ``vexatlab study kirsch1994 OPTIONS --out OUT`` (through the CLI) and return OUT."""
    from click.testing import CliRunner

    from vexatlab.cli import main

    args = ["study", "kirsch1994", *options, "--out", str(out_dir), "--jobs", str(jobs),
            "--no-progress"]  # fmt: skip
    result = CliRunner().invoke(main, args)
    if result.exit_code != 0:
        raise RuntimeError(f"vexatlab {' '.join(args)} failed:\n{result.output}")
    return Path(out_dir)


def read_study_csv(path: Path) -> pd.DataFrame:
    """A study CSV with the string columns as strings ('' for empty)."""
    df = pd.read_csv(path, dtype={"trial_id": str, "error": str, "status": str})
    if "error" in df:
        df["error"] = df["error"].fillna("")
    return df


def _key(index) -> tuple:
    """A row key as plain Python values (readable in messages)."""
    values = index if isinstance(index, tuple) else (index,)
    return tuple(v.item() if hasattr(v, "item") else v for v in values)


def frame_differences(
    fresh: pd.DataFrame,
    golden: pd.DataFrame,
    keys: Sequence[str],
    rtol: float,
    exclude: Sequence[str] = (),
) -> list[str]:
    """Every difference between two study tables, as readable lines (empty: they agree).

    Rows are matched on ``keys``. Object (string) columns must be equal; numeric columns must
    agree to ``rtol`` (``|a - b| <= rtol |b|``) with NaN in the same places.
    """
    problems: list[str] = []
    cols_f = [c for c in fresh.columns if c not in exclude]
    cols_g = [c for c in golden.columns if c not in exclude]
    if cols_f != cols_g:
        problems.append(f"columns differ: fresh {cols_f} vs golden {cols_g}")
        return problems
    fresh = fresh.astype({k: float for k in keys if pd.api.types.is_numeric_dtype(fresh[k])})
    golden = golden.astype({k: float for k in keys if pd.api.types.is_numeric_dtype(golden[k])})
    f = fresh.set_index(list(keys)).sort_index()
    g = golden.set_index(list(keys)).sort_index()
    if not f.index.equals(g.index):
        missing = g.index.difference(f.index).tolist()
        extra = f.index.difference(g.index).tolist()
        problems.append(f"rows differ: missing {missing}, unexpected {extra}")
        return problems
    for col in [c for c in cols_g if c not in keys]:
        a, b = f[col], g[col]
        if not (pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b)):
            bad = a.astype(str) != b.astype(str)
            for idx in a.index[bad.to_numpy()]:
                problems.append(f"{col} at {_key(idx)}: {a[idx]!r} != golden {b[idx]!r}")
            continue
        av, bv = a.to_numpy(dtype=float), b.to_numpy(dtype=float)
        nan_a, nan_b = np.isnan(av), np.isnan(bv)
        for i in np.flatnonzero(nan_a != nan_b):
            problems.append(
                f"{col} at {_key(a.index[i])}: {float(av[i])!r} vs golden {float(bv[i])!r} (NaN)"
            )
        ok = ~(nan_a | nan_b)
        dev = np.abs(av[ok] - bv[ok])
        lim = rtol * np.abs(bv[ok])
        for i in np.flatnonzero(dev > lim):
            j = np.flatnonzero(ok)[i]
            rel = dev[i] / abs(bv[j]) if bv[j] else np.inf
            problems.append(
                f"{col} at {_key(a.index[j])}: {float(av[j])!r} vs golden {float(bv[j])!r} "
                f"(rel. dev. {rel:.3g})"
            )
    return problems


# ---- single trials with their simulation -------------------------------------------------------


def trajectory_spec(model: str, tendon: str) -> dict[str, Any]:
    """The study's own specification of the golden trajectory trial of ``model``/``tendon``."""
    from vexatlab.experiments import kirsch1994 as k94

    specs = k94.trial_specs(
        models=[model],
        tendons=[tendon],
        forces_N=[TRAJECTORY_FORCE_N],
        amplitudes_mm=[TRAJECTORY_AMPLITUDE_MM],
        bandwidths_hz=[TRAJECTORY_BANDWIDTH_HZ],
        include_fig3=False,
    )
    if len(specs) != 1:
        raise AssertionError(f"expected one trial specification, got {len(specs)}")
    return specs[0]


@contextlib.contextmanager
def _capturing_simulate(captured: list) -> Iterator[None]:
    """Record every :func:`vexatlab.simulate.simulate` result while the block runs."""
    import vexatlab.simulate as sim_module

    original = sim_module.simulate

    def recording(*args: Any, **kwargs: Any):
        result = original(*args, **kwargs)
        captured.append(result)
        return result

    sim_module.simulate = recording
    try:
        yield
    finally:
        sim_module.simulate = original


def run_kirsch_trial_capturing(spec: Mapping[str, Any]):
    """Run one Kirsch trial exactly as the study does; return (TrialResult, SimulationResult).

    :func:`vexatlab.experiments.kirsch1994.run_trial` imports ``simulate`` from
    :mod:`vexatlab.simulate` when it runs, so wrapping the module attribute captures the
    simulation the trial analyses without re-deriving any of its inputs.
    """
    from vexatlab.experiments import kirsch1994 as k94

    captured: list = []
    with _capturing_simulate(captured):
        result = k94.run_trial(spec)
    if len(captured) != 1:
        raise AssertionError(f"run_trial made {len(captured)} simulations; expected 1")
    sim = captured[0]
    if not np.array_equal(result.arrays["force_N"], sim.tendon_force_N):
        raise AssertionError("the captured simulation is not the one the trial analysed")
    return result, sim


def impedance_output_names(sim) -> list[str]:
    """The simulation's impedance outputs: every output whose name has stiffness or damping."""
    return sorted(n for n in sim.outputs if "stiffness" in n or "damping" in n)


def trajectory_arrays(sim, activation: float) -> dict[str, np.ndarray]:
    """What a golden trajectory stores: inputs, tendon force, impedance outputs and states."""
    arrays: dict[str, np.ndarray] = {
        "time_s": sim.time_s,
        "path_length_m": sim.path_length_m,
        "path_velocity_m_per_s": sim.path_velocity_m_per_s,
        "activation": np.asarray([activation]),
        "tendon_force_N": sim.tendon_force_N,
    }
    for name in impedance_output_names(sim):
        arrays[name] = sim.outputs[name]
    for i, name in enumerate(sim.state_names):
        arrays[f"state_{name}"] = sim.states[:, i]
    return {k: np.array(v, dtype=float) for k, v in arrays.items()}


def solver_settings(sim) -> dict[str, Any]:
    """The integrator settings of a simulation (no step statistics, no wall time)."""
    return {k: sim.solver[k] for k in SOLVER_KEYS}
