"""Atomic output writing and provenance shared by the fits and the muscle commands."""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from vexatlab._io import atomic_write_bytes, atomic_write_text

__all__ = [
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "file_record",
    "provenance",
    "save_png",
]


def file_record(
    path: str | os.PathLike[str], root: str | os.PathLike[str] | None = None
) -> dict[str, Any]:
    """Provenance record of an input file: path (relative to ``root`` if given), size, SHA-256.

    Parameters
    ----------
    path : path-like
        The file.
    root : path-like, optional
        Folder the recorded path is relative to (e.g. the reference-data folder).

    Returns
    -------
    dict
        ``file``, ``bytes`` and ``sha256``.
    """
    p = Path(path)
    data = p.read_bytes()
    rel = p.relative_to(root).as_posix() if root is not None else str(p)
    return {"file": rel, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        f = float(obj)
        return f if np.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def atomic_write_json(path: str | os.PathLike, payload: dict) -> Path:
    return atomic_write_text(path, json.dumps(_jsonable(payload), indent=2, sort_keys=False) + "\n")


def save_png(fig, path: str | os.PathLike, dpi: int = 150) -> Path:
    """Save a matplotlib figure atomically as PNG and close it."""
    import matplotlib.pyplot as plt

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".png", dir=p.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi, format="png")
        os.replace(tmp, p)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return p


def provenance() -> dict:
    """Software versions and time stamp recorded in every JSON report."""
    import matplotlib
    import scipy

    try:
        from importlib.metadata import version

        vexatlab_version = version("vexatlab")
    except Exception:  # pragma: no cover - not installed
        vexatlab_version = "unknown"
    return {
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "vexatlab": vexatlab_version,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "matplotlib": matplotlib.__version__,
        "command": " ".join(sys.argv),
    }
