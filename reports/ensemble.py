"""How much of a table cell is the waveform's luck: Tables 4/5 over many waveform seeds.

The published tables come from one draw of MATLAB's random stream, which cannot be reproduced.
A seed ensemble runs the same study on N independent waveform draws; every cell then has a
distribution, and the paper's value a position in it (its quantile). That replaces a fixed
tolerance by the question: could this draw of the waveform have produced the paper's number?
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from reports._io import atomic_write_csv
from reports.summary import GROUP_KEYS, summarise

ENSEMBLE_FILE = "ensemble_summary.csv"

#: summary quantity -> the paper's table block that prints it
BLOCK_OF: dict[str, str] = {
    "norm_stiffness_per_mm": "A",
    "norm_damping_s_per_mm": "B",
    "vaf_percent": "C",
}
ENSEMBLE_COLUMNS = (
    *GROUP_KEYS, "quantity", "block", "n_seeds", "mean", "sd", "q025", "q975", "min", "max",
)  # fmt: skip


def ensemble_summary(trials: pd.DataFrame) -> pd.DataFrame:
    """Every model cell's distribution over the seeds.

    Parameters
    ----------
    trials : pandas.DataFrame
        ``trials.csv`` rows of several seeds, with a ``seed`` column.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`ENSEMBLE_COLUMNS`: per (tendon, model, amplitude, bandwidth) and each
        quantity of :data:`BLOCK_OF`, the number of seeds with a finite cell, the mean, the
        sample SD (``ddof=1``; NaN for one seed), the 2.5 % and 97.5 % quantiles (linear
        interpolation, numpy's default) and the range of the per-seed cells (each the mean over
        the forces, as in :func:`reports.summarise`).
    """
    if "seed" not in trials:
        raise ValueError("trials: no 'seed' column (an ensemble needs the seed of every trial)")
    per_seed = []
    for seed, group in trials.groupby("seed", sort=True):
        s = summarise(group.drop(columns="seed"))
        s = s[s["model"] != "kirsch"].assign(seed=seed)
        per_seed.append(s)
    cells = pd.concat(per_seed, ignore_index=True)
    rows = []
    for key, group in cells.groupby(GROUP_KEYS, sort=True):
        for quantity, block in BLOCK_OF.items():
            v = group[quantity].to_numpy(float)
            v = v[np.isfinite(v)]
            row = dict(zip(GROUP_KEYS, key, strict=True)) | {
                "quantity": quantity, "block": block, "n_seeds": int(v.size),
                "mean": float(v.mean()) if v.size else math.nan,
                "sd": float(v.std(ddof=1)) if v.size > 1 else math.nan,
                "q025": float(np.quantile(v, 0.025)) if v.size else math.nan,
                "q975": float(np.quantile(v, 0.975)) if v.size else math.nan,
                "min": float(v.min()) if v.size else math.nan,
                "max": float(v.max()) if v.size else math.nan,
            }  # fmt: skip
            rows.append(row)
    return pd.DataFrame(rows, columns=list(ENSEMBLE_COLUMNS))


def per_seed_cells(trials: pd.DataFrame) -> dict[tuple, np.ndarray]:
    """(tendon, model, amplitude, bandwidth, quantity) -> the per-seed cell values."""
    out: dict[tuple, list[float]] = {}
    for _, group in trials.groupby("seed", sort=True):
        s = summarise(group.drop(columns="seed"))
        for r in s[s["model"] != "kirsch"].itertuples(index=False):
            for q in BLOCK_OF:
                key = (r.tendon, r.model, float(r.amplitude_mm), float(r.bandwidth_hz), q)
                out.setdefault(key, []).append(float(getattr(r, q)))
    return {k: np.asarray(v) for k, v in out.items()}


def paper_in_ensemble(comparison: pd.DataFrame, trials: pd.DataFrame) -> pd.DataFrame:
    """``paper_comparison`` with the paper value's place in our ensemble (blocks A-C).

    Adds ``ensemble_n_seeds``, ``ensemble_mean``, ``ensemble_sd``, ``ensemble_q025``,
    ``ensemble_q975``, ``paper_quantile`` (the fraction of our seeds whose cell is below the
    paper's value; ties count half) and ``within_ensemble_95`` (the paper's value inside our
    2.5-97.5 % range). Block D (the band, printed as integers) gets NaN / False.
    """
    cells = per_seed_cells(trials)
    quantity_of = {b: q for q, b in BLOCK_OF.items()}
    extra = []
    for r in comparison.itertuples(index=False):
        q = quantity_of.get(r.block)
        v = cells.get((r.tendon, r.model, float(r.amplitude_mm), float(r.bandwidth_hz), q))
        v = v[np.isfinite(v)] if v is not None else np.empty(0)
        paper = float(r.paper_value)
        if q is None or v.size == 0 or not math.isfinite(paper):
            extra.append({"ensemble_n_seeds": int(v.size), "ensemble_mean": math.nan,
                          "ensemble_sd": math.nan, "ensemble_q025": math.nan,
                          "ensemble_q975": math.nan, "paper_quantile": math.nan,
                          "within_ensemble_95": False})  # fmt: skip
            continue
        lo, hi = np.quantile(v, [0.025, 0.975])
        extra.append({
            "ensemble_n_seeds": int(v.size), "ensemble_mean": float(v.mean()),
            "ensemble_sd": float(v.std(ddof=1)) if v.size > 1 else math.nan,
            "ensemble_q025": float(lo), "ensemble_q975": float(hi),
            "paper_quantile": float((np.sum(v < paper) + 0.5 * np.sum(v == paper)) / v.size),
            "within_ensemble_95": bool(lo <= paper <= hi),
        })  # fmt: skip
    return pd.concat([comparison.reset_index(drop=True), pd.DataFrame(extra)], axis=1)


def is_ensemble(trials: pd.DataFrame) -> bool:
    """True if ``trials`` holds more than one waveform seed."""
    return "seed" in trials and trials["seed"].nunique() > 1


def n_seeds(trials: pd.DataFrame) -> int:
    """The number of waveform seeds in ``trials`` (1 without a ``seed`` column)."""
    return int(trials["seed"].nunique()) if "seed" in trials else 1


def write_ensemble(
    trials: pd.DataFrame,
    summary: pd.DataFrame,
    out_dir: str | os.PathLike[str],
    spread: pd.DataFrame | None = None,
) -> list[Path]:
    """Write ``ensemble_summary.csv`` (``spread``, default :func:`ensemble_summary` of
    ``trials``) and rewrite ``paper_comparison.csv`` with each paper value's place in the
    ensemble (:func:`paper_in_ensemble`)."""
    from reports.tables import paper_comparison

    out = Path(out_dir)
    if spread is None:
        spread = ensemble_summary(trials)
    return [
        atomic_write_csv(out / ENSEMBLE_FILE, spread),
        atomic_write_csv(out / "paper_comparison.csv",
                         paper_in_ensemble(paper_comparison(summary), trials)),
    ]  # fmt: skip
