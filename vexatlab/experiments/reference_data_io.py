"""Readers for the reference-data files used by the benchmark experiments.

The project never copies the experimental data: every reader takes the reference-data root
directory (the folder holding ``herzog-leonard2002/``, ``leonard2010/``, ...; see its README).

Formats (reference-data README):

* Format A — digitised series blocks: a header line ``x,<label>`` then ``x,y`` rows, blocks
  separated by empty lines (``leonard2010/``).
* Format B — sampled time series with a header, 100 Hz (``herzog-leonard2002/data*.csv``).
* Format D — a single number, no header (``simulationParametersHerzogLeonard2002.csv``).

References
----------
Herzog W, Leonard TR (2002). Force enhancement following stretching of skeletal muscle: a new
mechanism. J Exp Biol 205:1275-1283.
Leonard TR, Joumaa V, Herzog W (2010). An activatable molecular spring reduces muscle tearing
during extreme stretching. J Biomech 43:3063-3066.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from reports import reference_data as _reports_reference_data

HL2002_DIR = "herzog-leonard2002"
LJH2010_DIR = "leonard2010"

#: nominal ramp speed (mm/s) -> Format-B file of Herzog & Leonard (2002).
HL2002_FILES: dict[int, str] = {
    3: "dataHerzogLeonard2002Figure6and7A.csv",
    9: "dataHerzogLeonard2002Figure7B.csv",
    27: "dataHerzogLeonard2002Figure7C.csv",
}
#: nominal speed -> trial (1 = 6->9 mm, 2 = 3->9 mm, 3 = 0->9 mm) -> recording number nn.
HL2002_ACTIVE_TRIALS: dict[int, dict[int, int]] = {
    3: {1: 45, 2: 47, 3: 50},
    9: {1: 53, 2: 55, 3: 57},
    27: {1: 61, 2: 63, 3: 65},
}
#: nominal speed -> recording number of the isometric trial at 0 mm ("static", column 2).
HL2002_STATIC_TRIAL: dict[int, int] = {3: 43, 9: 51, 27: 59}
#: nominal speed -> recording number of the passive 0 -> 9 mm stretch.
HL2002_PASSIVE_TRIAL: dict[int, int] = {3: 49, 9: 58, 27: 66}
HL2002_START_LENGTH_FILE = "simulationParametersHerzogLeonard2002.csv"
#: rows of the 7A file that carry time stamps (the tail holds a separate untimed record).
HL2002_7A_ROWS = 1500

LJH2010_MAIN = "fig_LeonardJoumaaHerzog2010_Fig2_Main.csv"
LJH2010_INSET = "fig_LeonardJoumaaHerzog2010_Fig2_Inset.csv"
#: Normalisation used by Millard et al. (2023) for the Leonard et al. (2010) data.
LJH2010_OPTIMAL_SARCOMERE_LENGTH_UM = 2.2
LJH2010_REFERENCE_STRESS_KPA = 200.0


ReferenceDataError = _reports_reference_data.ReferenceDataError
"""A reference-data file is missing or malformed (the message names the file)."""


def _require(path: Path) -> Path:
    if not path.is_file():
        raise ReferenceDataError(f"{path}: reference-data file not found")
    return path


def read_format_a(path: str | os.PathLike[str]) -> dict[str, NDArray[np.float64]]:
    """Parse a Format-A file (digitised series blocks); see
    :func:`reports.reference_data.read_format_a` (the one implementation)."""
    return _reports_reference_data.read_format_a(path)


def read_format_b(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a Format-B time-series table, keeping only the rows that carry a time stamp.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    pandas.DataFrame
        Columns renamed to ``time_s``, ``F<nn>_N`` and ``L<nn>_mm``.
    """
    path = _require(Path(path))
    df = pd.read_csv(path)
    rename = {}
    for col in df.columns:
        name = col.strip()
        if name.lower().startswith("time"):
            rename[col] = "time_s"
        else:
            head, _, unit = name.partition(" ")
            rename[col] = f"{head}_{unit.strip('()')}"
    df = df.rename(columns=rename)
    if "time_s" not in df:
        raise ReferenceDataError(f"{path}: no time column")
    df = df[df["time_s"].notna()].reset_index(drop=True)
    return df


def reference_root(reference_data: str | os.PathLike[str]) -> Path:
    """Validate and return the reference-data root directory."""
    root = Path(reference_data)
    if not root.is_dir():
        raise ReferenceDataError(f"{root}: reference-data directory not found")
    return root


def hl2002_start_length_norm(reference_data: str | os.PathLike[str]) -> float:
    """The hand-set CE length (ℓ^M/ℓ_o) at the 0 mm position (Format D file)."""
    path = _require(reference_root(reference_data) / HL2002_DIR / HL2002_START_LENGTH_FILE)
    return float(path.read_text().strip())


@dataclass(frozen=True)
class HL2002Traces:
    """Experimental traces of one Herzog & Leonard (2002) trial.

    Attributes
    ----------
    time_s : ndarray
        Sample times (s), 100 Hz.
    active_length_mm, active_force_N : ndarray
        Length change (mm) and musculotendon force (N) of the active stretch.
    static_force_N : ndarray
        Isometric force at 0 mm (the file's column 2; see spec pitfall 1).
    passive_length_mm, passive_force_N : ndarray
        The passive 0 -> 9 mm stretch.
    """

    time_s: NDArray[np.float64]
    active_length_mm: NDArray[np.float64]
    active_force_N: NDArray[np.float64]
    static_force_N: NDArray[np.float64]
    passive_length_mm: NDArray[np.float64]
    passive_force_N: NDArray[np.float64]


def hl2002_traces(
    reference_data: str | os.PathLike[str], speed_mm_per_s: int, trial: int
) -> HL2002Traces:
    """Load the active, static and passive traces of one trial.

    Parameters
    ----------
    reference_data : path-like
        Reference-data root.
    speed_mm_per_s : {3, 9, 27}
        Nominal ramp speed (mm/s).
    trial : {1, 2, 3}
        1 = 6 -> 9 mm, 2 = 3 -> 9 mm, 3 = 0 -> 9 mm stretch.
    """
    if speed_mm_per_s not in HL2002_FILES or trial not in (1, 2, 3):
        raise ReferenceDataError(f"no Herzog-Leonard 2002 trial {speed_mm_per_s} mm/s #{trial}")
    path = reference_root(reference_data) / HL2002_DIR / HL2002_FILES[speed_mm_per_s]
    df = read_format_b(path)
    if speed_mm_per_s == 3:
        df = df.iloc[:HL2002_7A_ROWS]
    nn = HL2002_ACTIVE_TRIALS[speed_mm_per_s][trial]
    ns = HL2002_STATIC_TRIAL[speed_mm_per_s]
    npas = HL2002_PASSIVE_TRIAL[speed_mm_per_s]
    try:
        return HL2002Traces(
            time_s=df["time_s"].to_numpy(float),
            active_length_mm=df[f"L{nn}_mm"].to_numpy(float),
            active_force_N=df[f"F{nn}_N"].to_numpy(float),
            static_force_N=df[f"F{ns}_N"].to_numpy(float),
            passive_length_mm=df[f"L{npas}_mm"].to_numpy(float),
            passive_force_N=df[f"F{npas}_N"].to_numpy(float),
        )
    except KeyError as exc:
        raise ReferenceDataError(f"{path}: missing column {exc}") from None


@dataclass(frozen=True)
class FailurePoint:
    """Mean ± SD of a failure point, normalised (ℓ/ℓ_o, f/f_o)."""

    length_norm: float
    length_sd_norm: float
    force_norm: float
    force_sd_norm: float


def ljh2010_failure_points(reference_data: str | os.PathLike[str]) -> dict[str, FailurePoint]:
    """Active and passive failure points of Leonard et al. (2010) Fig. 2 (main panel).

    The bar ends are digitised; the mean is their midpoint, the SD half their distance.
    Lengths are divided by 2.2 µm, stresses by 200 kPa (Millard et al. 2023).

    Returns
    -------
    dict
        ``{"active": FailurePoint, "passive": FailurePoint}``.
    """
    path = reference_root(reference_data) / LJH2010_DIR / LJH2010_MAIN
    blocks = read_format_a(path)
    need = ("Curve1", "Curve2", "Curve3", "Curve4")
    if any(k not in blocks or blocks[k].shape[0] != 2 for k in need):
        raise ReferenceDataError(f"{path}: expected blocks {need} of 2 points each")
    sl, st = LJH2010_OPTIMAL_SARCOMERE_LENGTH_UM, LJH2010_REFERENCE_STRESS_KPA
    out = {}
    for role, horiz, vert in (("active", "Curve1", "Curve2"), ("passive", "Curve3", "Curve4")):
        h, v = blocks[horiz], blocks[vert]
        out[role] = FailurePoint(
            length_norm=float(h[:, 0].mean()) / sl,
            length_sd_norm=float(abs(h[1, 0] - h[0, 0]) / 2.0) / sl,
            force_norm=float(v[:, 1].mean()) / st,
            force_sd_norm=float(abs(v[1, 1] - v[0, 1]) / 2.0) / st,
        )
    return out


def ljh2010_envelopes(
    reference_data: str | os.PathLike[str],
) -> dict[str, NDArray[np.float64]]:
    """The ±SD envelopes of the inset (normalised length, force), sorted by length.

    Returns
    -------
    dict
        ``active_lower``, ``active_upper``, ``passive_lower``, ``passive_upper`` ->
        arrays of shape (n, 2).
    """
    path = reference_root(reference_data) / LJH2010_DIR / LJH2010_INSET
    blocks = read_format_a(path)
    names = {
        "Curve1": "active_lower",
        "Curve2": "active_upper",
        "Curve3": "passive_lower",
        "Curve4": "passive_upper",
    }
    out = {}
    for key, name in names.items():
        if key not in blocks:
            raise ReferenceDataError(f"{path}: missing series {key}")
        pts = blocks[key][np.argsort(blocks[key][:, 0], kind="stable")]
        out[name] = np.column_stack(
            [
                pts[:, 0] / LJH2010_OPTIMAL_SARCOMERE_LENGTH_UM,
                pts[:, 1] / LJH2010_REFERENCE_STRESS_KPA,
            ]
        )
    return out
