"""Guard against stale numba on-disk caches across modules.

numba's ``cache=True`` keys a cached function on its *own* source file only, but a compiled
function embeds the code of the jitted functions it calls. The simulator's kernels call the
models, which call the Bézier kernels of :mod:`vexatlab.curves.bezier`; after an edit of a
callee's file the caller would keep running the old code from its cache. This module hashes the
sources of the whole compiled call graph and, when the hash changes, deletes the numba cache
files (``*.nbi``, ``*.nbc``) of the dependent packages before any of them is loaded.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_PKG = Path(__file__).resolve().parent.parent
_SOURCES = ("curves/bezier.py", "models/*.py", "simulation/*.py")
_CACHE_DIRS = ("models/__pycache__", "simulation/__pycache__")
_STAMP = "models/__pycache__/numba_sources.sha256"


def _digest() -> str:
    h = hashlib.sha256()
    for pattern in _SOURCES:
        for path in sorted(_PKG.glob(pattern)):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def invalidate_stale_caches() -> None:
    """Delete the numba caches of the models and the simulator if any source changed."""
    try:
        digest = _digest()
        stamp = _PKG / _STAMP
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return
        for d in _CACHE_DIRS:
            for f in (_PKG / d).glob("*.nb[ic]"):
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{id(digest)}.tmp")
        tmp.write_text(digest + "\n")
        tmp.replace(stamp)
    except OSError:
        # read-only install or a concurrent writer: numba then compiles or uses its own cache
        pass
