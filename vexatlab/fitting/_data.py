"""Locating and reading the reference data sets (``../shared/reference-data``).

The project never copies the digitised data: every fit takes the folder as an argument
(``--reference-data DIR`` on the command line). When no folder is given it is looked for in
the environment variable ``VEXATLAB_REFERENCE_DATA`` and then at
``<repo>/../shared/reference-data``.

File formats follow ``reference-data/README.md``: Format A (digitised ``x,<label>`` series
blocks), Format B (Herzog & Leonard 2002 sampled time series with a header) and Format C
(the Prado et al. 2005 titin table).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

__all__ = [
    "ENV_VAR",
    "ReferenceDataError",
    "default_reference_data_dir",
    "file_record",
    "read_herzog_leonard_2002",
    "read_prado_2005",
    "read_series_blocks",
    "reference_file",
    "resolve_reference_data",
]

#: Environment variable naming the reference-data folder.
ENV_VAR = "VEXATLAB_REFERENCE_DATA"


class ReferenceDataError(ValueError):
    """A reference-data folder or file is missing or malformed."""


def default_reference_data_dir() -> Path | None:
    """The reference-data folder from ``$VEXATLAB_REFERENCE_DATA`` or ``<repo>/../shared``.

    Returns ``None`` when neither exists (tests then skip).
    """
    env = os.environ.get(ENV_VAR)
    if env:
        p = Path(env).expanduser()
        return p if p.is_dir() else None
    repo = Path(__file__).resolve().parents[2]
    p = repo.parent / "shared" / "reference-data"
    return p if p.is_dir() else None


def resolve_reference_data(path: str | os.PathLike | None) -> Path:
    """Return the reference-data folder, raising :class:`ReferenceDataError` if absent."""
    if path is None:
        found = default_reference_data_dir()
        if found is None:
            raise ReferenceDataError(
                "reference data folder not found: pass --reference-data DIR or set "
                f"{ENV_VAR} (expected <repo>/../shared/reference-data)"
            )
        return found
    p = Path(path).expanduser()
    if not p.is_dir():
        raise ReferenceDataError(f"reference-data = {str(p)!r} is not a directory")
    return p


def reference_file(root: str | os.PathLike, relative: str) -> Path:
    """Path of one reference file below ``root``; a clear error if it is missing."""
    p = Path(root) / relative
    if not p.is_file():
        raise ReferenceDataError(f"reference data file {relative!r} not found under {str(root)!r}")
    return p


def file_record(path: str | os.PathLike, root: str | os.PathLike | None = None) -> dict:
    """Provenance record of a data file: relative path, size and SHA-256."""
    p = Path(path)
    data = p.read_bytes()
    rel = str(p.relative_to(root)) if root is not None else str(p)
    return {"file": rel, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def read_series_blocks(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a Format A file: ``x,<label>`` header blocks of ``x,y`` rows.

    A thin wrapper of :func:`reports.reference_data.read_format_a` (the one Format-A parser)
    that also refuses a file without any series.

    Returns
    -------
    dict
        label -> array of shape (n, 2), in digitising order (not sorted).
    """
    from reports.reference_data import ReferenceDataError as _ReportsError
    from reports.reference_data import read_format_a

    try:
        out = read_format_a(path)
    except _ReportsError as exc:
        raise ReferenceDataError(str(exc)) from None
    if not out:
        raise ReferenceDataError(f"{path}: no series blocks found")
    return out


def read_herzog_leonard_2002(
    path: str | os.PathLike, include_untimed: bool = False
) -> dict[str, np.ndarray]:
    """Read a Herzog & Leonard 2002 Format B file (rows with a time value only).

    Parameters
    ----------
    include_untimed : bool
        Keep the rows without a time value (the F50/L50-only tail of the 6and7A file), with
        empty fields read as 0 like MATLAB ``csvread``; row numbers then match the file's.

    Returns
    -------
    dict
        ``"time_s"`` and one array per trial column, keyed ``"F43"``, ``"L43"``, ... (forces
        in N, length changes in mm).
    """
    with open(path, encoding="utf-8") as fh:
        header = [h.strip() for h in fh.readline().strip().split(",")]
        rows = []
        for raw in fh:
            fields = raw.strip().split(",")
            if not fields or not fields[0].strip():
                if not include_untimed or not any(f.strip() for f in fields):
                    continue  # the untimed tail of the 6and7A file (F50/L50 only)
                rows.append([float(f) if f.strip() else 0.0 for f in fields])
                continue
            rows.append([float(f) if f.strip() else np.nan for f in fields])
    data = np.asarray(rows, dtype=float)
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        key = "time_s" if name.lower().startswith("time") else name.split(" ")[0]
        out[key] = data[:, j]
    return out


def read_prado_2005(path: str | os.PathLike) -> list[dict]:
    """Read the Prado et al. 2005 titin isoform table (Format C)."""
    rows = []
    with open(path, encoding="utf-8") as fh:
        header = [h.strip() for h in fh.readline().split(",") if h.strip()]
        for raw in fh:
            fields = [f.strip() for f in raw.split(",")]
            if not any(fields):
                continue
            rec = dict(zip(header, fields, strict=False))
            rows.append(
                {
                    "mass_kD": float(rec["massInkD"]),
                    "igp_domains": float(rec["IgP"]),
                    "pevk_residues": float(rec["PEVK"]),
                    "igd_domains": float(rec["IgD"]),
                    "animal": rec["animal"],
                    "muscle": rec["muscle"],
                    "fraction": float(rec["fraction"]),
                }
            )
    return rows
