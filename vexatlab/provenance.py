"""What every manifest records about the software that produced it (one package list)."""

from __future__ import annotations

import hashlib
import importlib.metadata as md
import os
import platform
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

#: The packages whose versions every manifest records: vexatlab and every library whose code
#: computes or writes its numbers.
PACKAGES: tuple[str, ...] = (
    "vexatlab", "numpy", "scipy", "pandas", "numba", "control", "matplotlib", "click", "jinja2",
)  # fmt: skip


def versions() -> dict[str, str]:
    """Python, the platform and the versions of :data:`PACKAGES` ("not installed" if absent)."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in PACKAGES:
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:  # pragma: no cover - a source checkout
            out[name] = "not installed"
    return out


def provenance() -> dict[str, Any]:
    """:func:`versions` with the time stamp and the command line."""
    return {
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv),
        **versions(),
    }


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
