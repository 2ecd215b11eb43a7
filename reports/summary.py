"""Aggregate a Kirsch 1994 study's trials into ``summary.csv`` (study schema, spec §5.2)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from reports import paper_values as pv
from reports._io import atomic_write_csv

TRIAL_COLUMNS: tuple[str, ...] = (
    "trial_id", "model", "tendon", "fit", "amplitude_mm", "bandwidth_hz", "target_force_N",
    "nominal_force_N", "activation", "stiffness_N_per_m", "damping_Ns_per_m", "vaf",
    "band_lo_hz", "band_hi_hz", "status", "error", "wall_s",
)  # fmt: skip

GROUP_KEYS: list[str] = ["tendon", "model", "amplitude_mm", "bandwidth_hz"]
QUANTITIES: tuple[str, ...] = (
    "norm_stiffness_per_mm", "norm_damping_s_per_mm", "vaf_percent", "band_lo_hz", "band_hi_hz",
)  # fmt: skip
SUMMARY_COLUMNS: list[str] = [
    *GROUP_KEYS,
    *QUANTITIES,
    *(f"{stat}_{q}" for q in QUANTITIES for stat in ("min", "max")),
    "n_trials",
    "n_failed",
]


def read_trials(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read ``trials.csv`` and check its columns.

    Parameters
    ----------
    path : path-like
        A ``trials.csv`` written by the study runner.

    Returns
    -------
    pandas.DataFrame
        The trials; ``error`` is a string column ("" when ok).

    Raises
    ------
    ValueError
        If a schema column is missing (the message names them).
    """
    df = pd.read_csv(path, dtype={"trial_id": str, "error": str}, keep_default_na=True)
    check_trials(df, source=str(path))
    df["error"] = df["error"].fillna("")
    return df


def check_trials(trials: pd.DataFrame, source: str = "trials") -> None:
    """Raise ``ValueError`` naming the schema columns missing from ``trials``."""
    missing = [c for c in TRIAL_COLUMNS if c not in trials.columns]
    if missing:
        raise ValueError(f"{source}: missing column(s) {', '.join(missing)} (see study schema)")


def per_trial_normalised(trials: pd.DataFrame) -> pd.DataFrame:
    """Add the per-trial normalised quantities of spec §5.2 to a copy of ``trials``.

    ``norm_stiffness_per_mm`` = K[N/mm]/F_end[N], ``norm_damping_s_per_mm`` = B[N s/mm]/F_end[N],
    ``vaf_percent`` = 100 vaf, with F_end = ``nominal_force_N``.
    """
    out = trials.copy()
    force_N = out["nominal_force_N"].astype(float)
    out["norm_stiffness_per_mm"] = out["stiffness_N_per_m"].astype(float) / 1000.0 / force_N
    out["norm_damping_s_per_mm"] = out["damping_Ns_per_m"].astype(float) / 1000.0 / force_N
    out["vaf_percent"] = 100.0 * out["vaf"].astype(float)
    return out


def summarise(trials: pd.DataFrame) -> pd.DataFrame:
    """The ``summary.csv`` table of the study schema.

    Parameters
    ----------
    trials : pandas.DataFrame
        ``trials.csv`` rows. Only ``fit == "fig12"`` trials enter; means/min/max are over the
        trials with ``status == "ok"`` of each (tendon, model, amplitude_mm, bandwidth_hz)
        group (i.e. over the forces). ``n_trials`` counts all trials of the group, ``n_failed``
        those whose status is not "ok" ("failed" or "no-band").

    Returns
    -------
    pandas.DataFrame
        Columns :data:`SUMMARY_COLUMNS`, plus the ``model == "kirsch"`` rows (Kirsch et al.'s
        values as printed in the paper's Tables 4/5, for both tendons; NaN where none). Sorted
        by tendon, model, amplitude, bandwidth, so two calls give identical CSVs.
    """
    check_trials(trials)
    fig12 = per_trial_normalised(trials[trials["fit"] == "fig12"])
    rows = []
    for key, group in fig12.groupby(GROUP_KEYS, sort=True):
        ok = group[group["status"] == "ok"]
        row: dict[str, object] = dict(zip(GROUP_KEYS, key, strict=True))
        for q in QUANTITIES:
            values = ok[q].to_numpy(dtype=float)
            values = values[np.isfinite(values)]
            row[q] = float(values.mean()) if values.size else math.nan
            row[f"min_{q}"] = float(values.min()) if values.size else math.nan
            row[f"max_{q}"] = float(values.max()) if values.size else math.nan
        row["n_trials"] = int(len(group))
        row["n_failed"] = int((group["status"] != "ok").sum())
        rows.append(row)
    rows.extend(kirsch_rows())
    out = pd.DataFrame(rows, columns=SUMMARY_COLUMNS)
    out["amplitude_mm"] = out["amplitude_mm"].astype(float)
    out["bandwidth_hz"] = out["bandwidth_hz"].astype(float)
    out = out.sort_values(GROUP_KEYS, kind="mergesort").reset_index(drop=True)
    return out


def kirsch_rows() -> list[dict[str, object]]:
    """The ``model == "kirsch"`` summary rows, from the paper's Kirsch columns.

    K/F and beta/F are the printed means (min/max unknown: NaN); the VAF is the range
    78-99 % (mean 88.5 %, as the Fig. 8 bar); the band is [4, bw] Hz; counts are NaN.
    """
    vaf_lo, vaf_hi = pv.KIRSCH_VAF_RANGE_PERCENT
    rows = []
    for tendon in pv.TENDONS:
        for amp in pv.AMPLITUDES_MM:
            for bw in pv.BANDWIDTHS_HZ:
                k = pv.kirsch_value("A", amp, bw)
                b = pv.kirsch_value("B", amp, bw)
                rows.append(
                    {
                        "tendon": tendon, "model": "kirsch", "amplitude_mm": amp,
                        "bandwidth_hz": bw,
                        "norm_stiffness_per_mm": k, "norm_damping_s_per_mm": b,
                        "vaf_percent": 0.5 * (vaf_lo + vaf_hi),
                        "min_vaf_percent": vaf_lo, "max_vaf_percent": vaf_hi,
                        "band_lo_hz": pv.KIRSCH_BAND_LO_HZ,
                        "min_band_lo_hz": pv.KIRSCH_BAND_LO_HZ,
                        "max_band_lo_hz": pv.KIRSCH_BAND_LO_HZ,
                        "band_hi_hz": bw, "min_band_hi_hz": bw, "max_band_hi_hz": bw,
                    }
                )  # fmt: skip
    return rows


def write_summary(summary: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """Write ``summary`` atomically as CSV with ``%.10g`` floats (byte-stable)."""
    return atomic_write_csv(path, summary)
