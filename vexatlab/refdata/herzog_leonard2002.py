"""Readers of the Herzog & Leonard (2002) recordings (``herzog-leonard2002/``).

The ``data*.csv`` files are Format B (:func:`vexatlab.refdata.formats.read_format_b`), the
hand-set start length is Format D. Every reader takes the reference-data folder (``root``;
default: the bundled data).

References
----------
Herzog W, Leonard TR (2002). Force enhancement following stretching of skeletal muscle: a new
mechanism. J Exp Biol 205:1275-1283.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vexatlab.refdata.errors import ReferenceDataError
from vexatlab.refdata.formats import read_format_b, read_format_d
from vexatlab.refdata.locate import reference_data_root, reference_file

__all__ = [
    "ACTIVE_TRIALS",
    "FILES",
    "FOLDER",
    "HL2002Traces",
    "PASSIVE_TRIAL",
    "ROWS_7A",
    "START_LENGTH_FILE",
    "STATIC_TRIAL",
    "hl2002_start_length_norm",
    "hl2002_traces",
]

FOLDER = "herzog-leonard2002"
#: nominal ramp speed (mm/s) -> Format-B file of Herzog & Leonard (2002).
FILES: dict[int, str] = {
    3: "dataHerzogLeonard2002Figure6and7A.csv",
    9: "dataHerzogLeonard2002Figure7B.csv",
    27: "dataHerzogLeonard2002Figure7C.csv",
}
#: nominal speed -> trial (1 = 6->9 mm, 2 = 3->9 mm, 3 = 0->9 mm) -> recording number nn.
ACTIVE_TRIALS: dict[int, dict[int, int]] = {
    3: {1: 45, 2: 47, 3: 50},
    9: {1: 53, 2: 55, 3: 57},
    27: {1: 61, 2: 63, 3: 65},
}
#: nominal speed -> recording number of the isometric trial at 0 mm ("static", column 2).
STATIC_TRIAL: dict[int, int] = {3: 43, 9: 51, 27: 59}
#: nominal speed -> recording number of the passive 0 -> 9 mm stretch.
PASSIVE_TRIAL: dict[int, int] = {3: 49, 9: 58, 27: 66}
START_LENGTH_FILE = "simulationParametersHerzogLeonard2002.csv"
#: rows of the 7A file that carry time stamps (the tail holds a separate untimed record).
ROWS_7A = 1500


def hl2002_start_length_norm(root: str | os.PathLike[str] | None = None) -> float:
    """The hand-set CE length (ℓ^M/ℓ_o) at the 0 mm position (the Format-D file).

    Parameters
    ----------
    root : path-like, optional
        Reference-data folder (default: the bundled data).
    """
    base = reference_data_root(root)
    return read_format_d(reference_file(base, f"{FOLDER}/{START_LENGTH_FILE}"))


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
    speed_mm_per_s: int, trial: int, root: str | os.PathLike[str] | None = None
) -> HL2002Traces:
    """Load the active, static and passive traces of one trial.

    Parameters
    ----------
    speed_mm_per_s : {3, 9, 27}
        Nominal ramp speed (mm/s).
    trial : {1, 2, 3}
        1 = 6 -> 9 mm, 2 = 3 -> 9 mm, 3 = 0 -> 9 mm stretch.
    root : path-like, optional
        Reference-data folder (default: the bundled data).

    Raises
    ------
    ReferenceDataError
        For an unknown speed or trial, or a missing or malformed file or column.
    """
    if speed_mm_per_s not in FILES or trial not in (1, 2, 3):
        raise ReferenceDataError(f"no Herzog-Leonard 2002 trial {speed_mm_per_s} mm/s #{trial}")
    path = reference_file(reference_data_root(root), f"{FOLDER}/{FILES[speed_mm_per_s]}")
    data = read_format_b(path, line_numbers=True)
    n = ROWS_7A if speed_mm_per_s == 3 else None
    nn = ACTIVE_TRIALS[speed_mm_per_s][trial]
    ns = STATIC_TRIAL[speed_mm_per_s]
    npas = PASSIVE_TRIAL[speed_mm_per_s]
    columns = {
        "active_length_mm": f"L{nn}_mm",
        "active_force_N": f"F{nn}_N",
        "static_force_N": f"F{ns}_N",
        "passive_length_mm": f"L{npas}_mm",
        "passive_force_N": f"F{npas}_N",
    }
    missing = [c for c in columns.values() if c not in data]
    if missing:
        raise ReferenceDataError(f"{path}: missing column(s) {', '.join(missing)}")
    lines = data["line"][:n]
    time_s = data["time_s"][:n]
    for key in ("time_s", *columns.values()):
        values = data[key][:n]
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ReferenceDataError(
                f"{path}:{int(lines[bad[0]])}: column {key!r} is empty or not a finite number "
                f"({bad.size} such cell(s) among the {values.size} rows of trial "
                f"{speed_mm_per_s} mm/s #{trial})"
            )
    steps = np.diff(time_s)
    if steps.size and not np.all(steps > 0):
        i = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ReferenceDataError(f"{path}:{int(lines[i])}: time does not increase")
    return HL2002Traces(time_s=time_s, **{f: data[k][:n] for f, k in columns.items()})
