"""Readers for the digitised Kirsch et al. (1994) figures (reference-data ``kirsch1994/``).

The project never copies that data: every function takes the directory it lives in (either
the reference-data root or its ``kirsch1994/`` folder). Files are "Format A": blocks of
``x,y`` rows, each block headed by ``x,<label>``, blocks separated by empty lines.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

FIG3 = "fig_KirschBoskovRymer1994_Fig3_{}.csv"
#: Fig. 3 series label -> perturbation bandwidth (Hz), all at 1.6 mm and 5 N.
FIG3_SERIES_BANDWIDTH_HZ: dict[str, float] = {"Curve1": 90.0, "Curve2": 15.0}
FIG12 = "fig_KirschBoskovRymer1994_Fig12_{}.csv"
FIG12_SERIES_MUSCLE: dict[str, str] = {"Curve1": "soleus", "Curve2": "mg"}
#: (file, series) -> (amplitude_mm, bandwidth_hz) of the stiffness-vs-force series.
STIFFNESS_SERIES: dict[tuple[str, str], tuple[float, float]] = {
    ("fig_KirschBoskovRymer1994_Fig9A.csv", "Curve1"): (0.4, 15.0),
    ("fig_KirschBoskovRymer1994_Fig9A.csv", "Curve2"): (0.8, 15.0),
    ("fig_KirschBoskovRymer1994_Fig9A.csv", "Curve3"): (1.6, 15.0),
    ("fig_KirschBoskovRymer1994_Fig9B.csv", "Curve1"): (0.4, 15.0),
    ("fig_KirschBoskovRymer1994_Fig9B.csv", "Curve2"): (0.4, 35.0),
    ("fig_KirschBoskovRymer1994_Fig9B.csv", "Curve3"): (0.4, 90.0),
    ("fig_KirschBoskovRymer1994_Fig9B.csv", "Curve4"): (1.6, 15.0),
    ("fig_KirschBoskovRymer1994_Fig9B.csv", "Curve5"): (1.6, 35.0),
    ("fig_KirschBoskovRymer1994_Fig9B.csv", "Curve6"): (1.6, 90.0),
}
#: Fig. 10 series -> bandwidth (Hz); damping pools all amplitudes.
DAMPING_SERIES_BANDWIDTH_HZ: dict[str, float] = {"Curve1": 15.0, "Curve2": 35.0, "Curve3": 90.0}
DAMPING_FILE = "fig_KirschBoskovRymer1994_Fig10.csv"


class ReferenceDataError(ValueError):
    """A reference-data file is missing or malformed (the message names it)."""


def kirsch_dir(reference_data_dir: str | os.PathLike[str]) -> Path:
    """The ``kirsch1994`` folder given the reference-data root or the folder itself."""
    root = Path(reference_data_dir)
    sub = root / "kirsch1994"
    folder = sub if sub.is_dir() else root
    if not (folder / FIG3.format("gain")).is_file() and not any(folder.glob("fig_Kirsch*.csv")):
        raise ReferenceDataError(f"{root}: no kirsch1994 digitised files found")
    return folder


def _is_number(field: str) -> bool:
    try:
        float(field)
    except ValueError:
        return False
    return True


def read_format_a(path: str | os.PathLike[str]) -> dict[str, NDArray[np.float64]]:
    """Parse a Format-A file into its series.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    dict of str to ndarray, shape (n, 2)
        Series label -> ``[x, y]`` rows in digitising order (not sorted), in file order. A
        repeated label gets a ``#k`` suffix (k from 2).

    Raises
    ------
    ReferenceDataError
        If the file is missing, a numeric row does not have exactly two fields, or a numeric
        row comes before any ``x,<label>`` header line.
    """
    path = Path(path)
    if not path.is_file():
        raise ReferenceDataError(f"{path}: file not found")
    series: dict[str, list[tuple[float, float]]] = {}
    label: str | None = None
    for lineno, raw in enumerate(path.read_text(encoding="utf-8-sig").splitlines(), start=1):
        fields = [f.strip() for f in raw.split(",")]
        if not raw.strip():
            label = None
            continue
        if not all(_is_number(f) for f in fields):
            name = fields[1] if len(fields) > 1 and fields[1] else f"series{len(series) + 1}"
            base, k = name, 2
            while name in series:  # a repeated label starts a new series, never merges
                name = f"{base}#{k}"
                k += 1
            label = name
            series[label] = []
            continue
        if len(fields) != 2:
            raise ReferenceDataError(f"{path}:{lineno}: expected 2 fields, got {len(fields)}")
        if label is None:
            raise ReferenceDataError(
                f"{path}:{lineno}: data row before a header line (expected 'x,<label>')"
            )
        series[label].append((float(fields[0]), float(fields[1])))
    return {k: np.asarray(v, dtype=float).reshape(-1, 2) for k, v in series.items() if v}


def sorted_by_x(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rows of an ``(n, 2)`` series sorted by x (stable)."""
    return points[np.argsort(points[:, 0], kind="mergesort")]


def kirsch_fig3(reference_data_dir: str | os.PathLike[str]) -> dict[str, dict[float, NDArray]]:
    """Kirsch Fig. 3 (1.6 mm, 5 N): ``{"gain" | "phase" | "coherence": {bw_hz: (n, 2)}}``.

    x is frequency (Hz); y is gain (N/mm), phase (deg) or coherence^2. Sorted by frequency.
    """
    folder = kirsch_dir(reference_data_dir)
    out: dict[str, dict[float, NDArray]] = {}
    for kind in ("gain", "phase", "coherence"):
        series = read_format_a(folder / FIG3.format(kind))
        out[kind] = {
            bw: sorted_by_x(series[label])
            for label, bw in FIG3_SERIES_BANDWIDTH_HZ.items()
            if label in series
        }
    return out


def kirsch_fig12(reference_data_dir: str | os.PathLike[str]) -> dict[str, dict[str, NDArray]]:
    """Kirsch Fig. 12 (0.8 mm, 35 Hz): ``{"K" | "D": {"soleus" | "mg": (n, 2)}}``.

    x is force (N); y is K (N/mm) or B (N s/mm). Sorted by force.
    """
    folder = kirsch_dir(reference_data_dir)
    out: dict[str, dict[str, NDArray]] = {}
    for kind in ("K", "D"):
        series = read_format_a(folder / FIG12.format(kind))
        out[kind] = {
            muscle: sorted_by_x(series[label])
            for label, muscle in FIG12_SERIES_MUSCLE.items()
            if label in series
        }
    return out


def kirsch_normalised(reference_data_dir: str | os.PathLike[str]) -> pd.DataFrame:
    """Kirsch's K/F (Figs. 9A+9B pooled) and B/F (Fig. 10) per waveform, as in spec §5.2.

    Returns
    -------
    pandas.DataFrame
        Columns ``amplitude_mm, bandwidth_hz, quantity`` ("norm_stiffness_per_mm" |
        "norm_damping_s_per_mm"), ``mean, min, max, n_points``; 9 rows per quantity (stiffness
        at 0.8 mm, 35/90 Hz is NaN with 0 points; damping is the same for every amplitude).
    """
    folder = kirsch_dir(reference_data_dir)
    pooled: dict[tuple[float, float], list[NDArray]] = {}
    cache: dict[str, dict[str, NDArray]] = {}
    for (fname, label), key in STIFFNESS_SERIES.items():
        series = cache.setdefault(fname, read_format_a(folder / fname))
        if label in series:
            pooled.setdefault(key, []).append(series[label])
    damping = read_format_a(folder / DAMPING_FILE)
    rows = []
    for amp in (0.4, 0.8, 1.6):
        for bw in (15.0, 35.0, 90.0):
            stiff = pooled.get((amp, bw), [])
            damp_label = next(k for k, v in DAMPING_SERIES_BANDWIDTH_HZ.items() if v == bw)
            for quantity, parts in (
                ("norm_stiffness_per_mm", stiff),
                ("norm_damping_s_per_mm", [damping[damp_label]] if damp_label in damping else []),
            ):
                pts = np.concatenate(parts) if parts else np.empty((0, 2))
                ratio = pts[:, 1] / pts[:, 0]
                rows.append(
                    {
                        "amplitude_mm": amp, "bandwidth_hz": bw, "quantity": quantity,
                        "mean": float(ratio.mean()) if ratio.size else math.nan,
                        "min": float(ratio.min()) if ratio.size else math.nan,
                        "max": float(ratio.max()) if ratio.size else math.nan,
                        "n_points": int(ratio.size),
                    }
                )  # fmt: skip
    return pd.DataFrame(rows)
