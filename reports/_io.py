"""Atomic file writes: write a temporary file in the target's directory, then ``os.replace``.

A reader (or a crashed writer) never sees a half-written table, figure or report.
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, with the permissions an ``open()`` would give
    (``0o666 & ~umask``, not ``mkstemp``'s 0600).

    Parameters
    ----------
    path : path-like
        Destination; its directory must exist.
    data : bytes

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())  # on disk before the rename
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (``\\n`` line endings); return the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_csv(path: str | os.PathLike[str], df: pd.DataFrame) -> Path:
    """Write ``df`` as CSV (no index, ``%.10g`` floats, ``\\n`` endings) atomically."""
    text = df.to_csv(index=False, float_format="%.10g", lineterminator="\n")
    return atomic_write_text(path, text)


def atomic_savefig(path: str | os.PathLike[str], fig: Any, dpi: int = 150) -> Path:
    """Save a matplotlib figure as PNG atomically and return the path.

    The figure is rendered to memory first (Agg), so a failed render leaves no file.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return atomic_write_bytes(path, buf.getvalue())
