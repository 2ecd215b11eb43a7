"""How much of a table cell is the waveform's luck: Tables 4/5 over many waveform seeds.

The published tables come from one draw of MATLAB's random stream, which cannot be reproduced.
A seed ensemble runs the same study on N independent waveform draws; every cell then has a
distribution, and the paper's value a position in it (its quantile). That replaces a fixed
tolerance by the question: could this draw of the waveform have produced the paper's number?
"""

from __future__ import annotations

import math
import os
from decimal import Decimal, InvalidOperation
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


#: ``ensemble_verdict`` of a cell whose paper value lies in the widened interval, outside it,
#: or that cannot be compared (the paper prints no single number, or no seed has a value)
INSIDE = "inside"
OUTSIDE = "outside"
NOT_COMPARABLE = "not comparable"
BY_BLOCK_FILE = "paper_ensemble_by_block.csv"
OUTSIDE_FILE = "paper_ensemble_outside.csv"
BY_BLOCK_COLUMNS = (
    "table", "tendon", "block", "model", "n_cells", "n_comparable", "n_inside", "n_outside",
    "n_not_comparable",
)  # fmt: skip
OUTSIDE_COLUMNS = (
    "table", "tendon", "block", "model", "amplitude_mm", "bandwidth_hz", "paper_text",
    "paper_value", "ours_text", "ensemble_n_seeds", "ensemble_q025", "ensemble_q975",
    "paper_half_unit", "ensemble_lo_widened", "ensemble_hi_widened", "paper_quantile",
)  # fmt: skip


def _printed(text: str) -> tuple[Decimal, Decimal] | None:
    """(value, half a unit of its last digit) of a number as printed; None if not one."""
    try:
        value = Decimal(str(text).strip())
    except InvalidOperation:
        return None
    if not value.is_finite():
        return None
    return value, Decimal(5).scaleb(value.as_tuple().exponent - 1)


def printed_half_unit(text: str) -> float:
    """Half a unit of the last digit of a number as printed: its printing precision.

    A printed value stands for every number that rounds to it, ``[p - h, p + h]``.

    Parameters
    ----------
    text : str
        The number as printed, e.g. ``"0.0039"`` (h = 5e-05), ``"64"`` (h = 0.5),
        ``"0.00"`` (h = 0.005).

    Returns
    -------
    float
        ``h``, or NaN if ``text`` is not one plain decimal number (a blank cell, a band
        ``"4-15"``, a range ``"78-99%"``).
    """
    printed = _printed(text)
    return float(printed[1]) if printed else math.nan


def paper_verdict(paper_text: str, q025: float, q975: float) -> tuple[str, float, float, float]:
    """Whether a printed paper value is inside our ensemble's 2.5-97.5 % interval widened by
    the paper's printing precision.

    The paper's value ``p`` (printed with ``h`` = :func:`printed_half_unit`) is inside when
    ``q025 - h <= p <= q975 + h``: some number that prints as ``p`` lies in our interval. The
    comparison is exact (decimal arithmetic on the printed text and the binary floats).

    Parameters
    ----------
    paper_text : str
        The paper's cell as printed.
    q025, q975 : float
        Our ensemble's 2.5 % and 97.5 % quantiles of the cell.

    Returns
    -------
    verdict : str
        :data:`INSIDE`, :data:`OUTSIDE` or :data:`NOT_COMPARABLE` (``paper_text`` is not one
        number, or the interval is not finite).
    half_unit, lo, hi : float
        ``h`` and the widened interval (NaN when not comparable).
    """
    printed = _printed(paper_text)
    half_unit = float(printed[1]) if printed else math.nan
    if printed is None or not (math.isfinite(q025) and math.isfinite(q975)):
        return NOT_COMPARABLE, half_unit, math.nan, math.nan
    p, half = printed
    lo, hi = Decimal(float(q025)) - half, Decimal(float(q975)) + half
    return (INSIDE if lo <= p <= hi else OUTSIDE), half_unit, float(lo), float(hi)


def paper_in_ensemble(comparison: pd.DataFrame, trials: pd.DataFrame) -> pd.DataFrame:
    """``paper_comparison`` with the paper value's place in our ensemble (blocks A-C).

    Adds ``ensemble_n_seeds``, ``ensemble_mean``, ``ensemble_sd``, ``ensemble_q025``,
    ``ensemble_q975``, ``paper_quantile`` (the fraction of our seeds whose cell is below the
    paper's value; ties count half), ``paper_half_unit`` (half a unit of the paper's last
    printed digit, :func:`printed_half_unit`), ``ensemble_lo_widened`` /
    ``ensemble_hi_widened`` (the 2.5-97.5 % range widened by it), ``ensemble_verdict``
    (:func:`paper_verdict`: inside, outside or not comparable) and ``within_ensemble_95``
    (True inside, False outside, empty when not comparable). Not comparable: block D (bands,
    printed as ``lo-hi``), a blank paper cell, or no seed with a finite value.
    """
    cells = per_seed_cells(trials)
    quantity_of = {b: q for q, b in BLOCK_OF.items()}
    extra = []
    for r in comparison.itertuples(index=False):
        q = quantity_of.get(r.block)
        v = cells.get((r.tendon, r.model, float(r.amplitude_mm), float(r.bandwidth_hz), q))
        v = v[np.isfinite(v)] if v is not None else np.empty(0)
        paper = float(r.paper_value)
        row: dict[str, object] = {
            "ensemble_n_seeds": int(v.size), "ensemble_mean": math.nan, "ensemble_sd": math.nan,
            "ensemble_q025": math.nan, "ensemble_q975": math.nan, "paper_quantile": math.nan,
        }  # fmt: skip
        text = str(r.paper_text) if q is not None else ""
        if q is not None and v.size and math.isfinite(paper):
            lo, hi = np.quantile(v, [0.025, 0.975])
            row |= {
                "ensemble_mean": float(v.mean()),
                "ensemble_sd": float(v.std(ddof=1)) if v.size > 1 else math.nan,
                "ensemble_q025": float(lo), "ensemble_q975": float(hi),
                "paper_quantile": float((np.sum(v < paper) + 0.5 * np.sum(v == paper)) / v.size),
            }  # fmt: skip
        verdict, half, lo_w, hi_w = paper_verdict(text, row["ensemble_q025"],
                                                  row["ensemble_q975"])  # fmt: skip
        row |= {"paper_half_unit": half, "ensemble_lo_widened": lo_w,
                "ensemble_hi_widened": hi_w, "ensemble_verdict": verdict}  # fmt: skip
        extra.append(row)
    out = pd.concat([comparison.reset_index(drop=True), pd.DataFrame(extra)], axis=1)
    within = out["ensemble_verdict"].map({INSIDE: True, OUTSIDE: False})
    out["within_ensemble_95"] = within.astype("boolean")
    return out


def agreement_by_block(ensemble_comparison: pd.DataFrame) -> pd.DataFrame:
    """How many of the paper's cells lie inside our ensemble, per block of Tables 4 and 5.

    Parameters
    ----------
    ensemble_comparison : pandas.DataFrame
        :func:`paper_in_ensemble`'s table.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`BY_BLOCK_COLUMNS`: one row per (table, tendon, block, model) and a last
        row ``table = "all"`` with the totals; ``n_comparable = n_inside + n_outside`` and
        ``n_cells = n_comparable + n_not_comparable``.
    """
    keys = ["table", "tendon", "block", "model"]

    def counts(group: pd.DataFrame) -> dict[str, int]:
        verdict = group["ensemble_verdict"]
        inside, outside = int((verdict == INSIDE).sum()), int((verdict == OUTSIDE).sum())
        missing = int((verdict == NOT_COMPARABLE).sum())
        return {"n_cells": len(group), "n_comparable": inside + outside, "n_inside": inside,
                "n_outside": outside, "n_not_comparable": missing}  # fmt: skip

    rows = [
        dict(zip(keys, key, strict=True)) | counts(group)
        for key, group in ensemble_comparison.groupby(keys, sort=True)
    ]
    rows.append(dict.fromkeys(keys, "all") | counts(ensemble_comparison))
    return pd.DataFrame(rows, columns=list(BY_BLOCK_COLUMNS))


def cells_outside(ensemble_comparison: pd.DataFrame) -> pd.DataFrame:
    """The cells whose paper value lies outside our widened ensemble interval (columns
    :data:`OUTSIDE_COLUMNS`), in table order."""
    out = ensemble_comparison[ensemble_comparison["ensemble_verdict"] == OUTSIDE]
    return out[list(OUTSIDE_COLUMNS)].reset_index(drop=True)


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
    ``trials``), rewrite ``paper_comparison.csv`` with each paper value's place in the
    ensemble (:func:`paper_in_ensemble`), and write its count per block
    (:data:`BY_BLOCK_FILE`, :func:`agreement_by_block`) and the cells outside
    (:data:`OUTSIDE_FILE`, :func:`cells_outside`)."""
    from reports.tables import paper_comparison

    out = Path(out_dir)
    if spread is None:
        spread = ensemble_summary(trials)
    placed = paper_in_ensemble(paper_comparison(summary), trials)
    return [
        atomic_write_csv(out / ENSEMBLE_FILE, spread),
        atomic_write_csv(out / "paper_comparison.csv", placed),
        atomic_write_csv(out / BY_BLOCK_FILE, agreement_by_block(placed)),
        atomic_write_csv(out / OUTSIDE_FILE, cells_outside(placed)),
    ]
