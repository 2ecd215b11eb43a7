"""Readers of the digitised Kirsch, Boskov & Rymer (1994) figures (``kirsch1994/``).

All files are Format A (:func:`vexatlab.refdata.formats.read_format_a`). Every reader takes
the reference-data folder (``root``; default: the bundled data, see
:func:`vexatlab.refdata.locate.reference_data_root`) and raises
:class:`~vexatlab.refdata.errors.ReferenceDataError` naming the file when a file or an
expected series is missing or malformed.

References
----------
Kirsch RF, Boskov D, Rymer WZ (1994). Muscle stiffness during transient and continuous
movements of cat muscle: perturbation characteristics and physiological relevance. IEEE Trans
Biomed Eng 41:758-770.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from reports.kirsch_data import KirschData
from vexatlab.refdata.errors import ReferenceDataError
from vexatlab.refdata.formats import read_format_a, sorted_by_x
from vexatlab.refdata.locate import reference_data_root, reference_file

__all__ = [
    "DAMPING_FILE",
    "DAMPING_SERIES_BANDWIDTH_HZ",
    "FIG3",
    "FIG3_SERIES_BANDWIDTH_HZ",
    "FIG12",
    "FIG12_SERIES_MUSCLE",
    "FOLDER",
    "STIFFNESS_SERIES",
    "kirsch_fig3",
    "kirsch_fig12",
    "kirsch_normalised",
    "read_kirsch1994",
]

FOLDER = "kirsch1994"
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


def _series(root: Path, name: str) -> tuple[Path, dict[str, NDArray[np.float64]]]:
    path = reference_file(root, f"{FOLDER}/{name}")
    return path, read_format_a(path)


def _pick(path: Path, series: dict[str, NDArray[np.float64]], label: str) -> NDArray:
    if label not in series:
        raise ReferenceDataError(
            f"{path}: no series {label!r} (found {', '.join(series) or 'none'})"
        )
    return series[label]


def kirsch_fig3(
    root: str | os.PathLike[str] | None = None,
) -> dict[str, dict[float, NDArray[np.float64]]]:
    """Kirsch Fig. 3 (1.6 mm, 5 N): ``{"gain" | "phase" | "coherence": {bw_hz: (n, 2)}}``.

    Parameters
    ----------
    root : path-like, optional
        Reference-data folder (default: the bundled data).

    Returns
    -------
    dict
        x is frequency (Hz); y is gain (N/mm), phase (deg) or coherence^2. Sorted by frequency.
    """
    base = reference_data_root(root)
    out: dict[str, dict[float, NDArray[np.float64]]] = {}
    for kind in ("gain", "phase", "coherence"):
        path, series = _series(base, FIG3.format(kind))
        out[kind] = {
            bw: sorted_by_x(_pick(path, series, label))
            for label, bw in FIG3_SERIES_BANDWIDTH_HZ.items()
        }
    return out


def kirsch_fig12(
    root: str | os.PathLike[str] | None = None,
) -> dict[str, dict[str, NDArray[np.float64]]]:
    """Kirsch Fig. 12 (0.8 mm, 35 Hz): ``{"K" | "D": {"soleus" | "mg": (n, 2)}}``.

    Parameters
    ----------
    root : path-like, optional
        Reference-data folder (default: the bundled data).

    Returns
    -------
    dict
        x is force (N); y is K (N/mm) or B (N s/mm). Sorted by force.
    """
    base = reference_data_root(root)
    out: dict[str, dict[str, NDArray[np.float64]]] = {}
    for kind in ("K", "D"):
        path, series = _series(base, FIG12.format(kind))
        out[kind] = {
            muscle: sorted_by_x(_pick(path, series, label))
            for label, muscle in FIG12_SERIES_MUSCLE.items()
        }
    return out


def kirsch_normalised(root: str | os.PathLike[str] | None = None) -> pd.DataFrame:
    """Kirsch's K/F (Figs. 9A+9B pooled) and B/F (Fig. 10) per waveform, as in spec §5.2.

    Parameters
    ----------
    root : path-like, optional
        Reference-data folder (default: the bundled data).

    Returns
    -------
    pandas.DataFrame
        Columns ``amplitude_mm, bandwidth_hz, quantity`` ("norm_stiffness_per_mm" |
        "norm_damping_s_per_mm"), ``mean, min, max, n_points``; 9 rows per quantity (stiffness
        at 0.8 mm, 35/90 Hz is NaN with 0 points; damping is the same for every amplitude).
    """
    base = reference_data_root(root)
    pooled: dict[tuple[float, float], list[NDArray]] = {}
    files: dict[str, tuple[Path, dict[str, NDArray]]] = {}
    for (fname, label), key in STIFFNESS_SERIES.items():
        if fname not in files:
            files[fname] = _series(base, fname)
        path, series = files[fname]
        pooled.setdefault(key, []).append(_pick(path, series, label))
    damping_path, damping = _series(base, DAMPING_FILE)
    damping_by_bw = {
        bw: _pick(damping_path, damping, label) for label, bw in DAMPING_SERIES_BANDWIDTH_HZ.items()
    }
    rows = []
    for amp in (0.4, 0.8, 1.6):
        for bw in (15.0, 35.0, 90.0):
            for quantity, parts in (
                ("norm_stiffness_per_mm", pooled.get((amp, bw), [])),
                ("norm_damping_s_per_mm", [damping_by_bw[bw]]),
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


def read_kirsch1994(root: str | os.PathLike[str] | None = None) -> KirschData:
    """Everything the Kirsch study figures overlay: Figs. 3 and 12 and the K/F, B/F table.

    Parameters
    ----------
    root : path-like, optional
        Reference-data folder (default: the bundled data).

    Returns
    -------
    reports.kirsch_data.KirschData

    Raises
    ------
    ReferenceDataError
        If the folder or a file is missing, or a file is malformed (the message names it).
    """
    base = reference_data_root(root)
    return KirschData(
        fig3=kirsch_fig3(base), fig12=kirsch_fig12(base), normalised=kirsch_normalised(base)
    )
