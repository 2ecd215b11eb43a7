"""Atomic file writes and JSON-safe dumps for every vexatlab module (the one implementation
inside ``vexatlab``).

``perturbations``, ``sysid`` and ``reports`` keep their own small copy on purpose: they are
independent top-level packages that must not import ``vexatlab`` (see ARCHITECTURE.md).
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` so that readers see either the old or the complete new file.

    The data goes to a temporary file in the destination folder (created when missing), which
    then replaces ``path`` with ``os.replace``; the file gets the permissions a plain ``open``
    would give (``0o666 & ~umask``), not ``mkstemp``'s 0600.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            # on disk before the rename: a crash never leaves an empty file under the real name
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """UTF-8 text version of :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_safe(obj: Any) -> Any:
    """A copy of ``obj`` that ``json.dumps(..., allow_nan=False)`` accepts: non-finite floats
    become null, numpy scalars and arrays plain numbers and lists, paths strings, mapping keys
    strings; anything else unknown becomes its ``str``."""
    if isinstance(obj, Mapping):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)


def json_text(obj: Any) -> str:
    """``obj`` as indented JSON text (via :func:`json_safe`), newline-terminated."""
    return json.dumps(json_safe(obj), indent=2, allow_nan=False, ensure_ascii=False) + "\n"


def csv_text(df: Any, float_format: str = "%.10g") -> str:
    """``df.to_csv(index=False, float_format=float_format, lineterminator="\\n")``, fast.

    pandas formats every float through a Python call of its own (with a missing-value test
    each), which made writing the experiments' simulation tables (10^7 numbers) the slowest
    part of a run. A frame of only float, integer and bool columns is formatted here one row
    at a time with one ``%`` template, giving the same text (tested against pandas); any
    other frame goes to pandas.

    Parameters
    ----------
    df : pandas.DataFrame
    float_format : str
        printf-style format of the float cells (NaN is written as an empty cell, as pandas
        does).

    Returns
    -------
    str
    """
    header = df.head(0).to_csv(index=False, lineterminator="\n")
    if len(df) == 0 or df.columns.nlevels != 1 or not df.columns.is_unique:
        return df.to_csv(index=False, float_format=float_format, lineterminator="\n")
    columns: list[list[Any]] = []
    formats: list[str] = []
    for name in df.columns:
        values = df[name].to_numpy()
        kind = values.dtype.kind
        if kind == "f":
            cells = values.tolist()
            if np.isnan(values).any():
                cells = ["" if v != v else float_format % v for v in cells]
                formats.append("%s")
            else:
                formats.append(float_format)
            columns.append(cells)
        elif kind in "iu":
            formats.append("%d")
            columns.append(values.tolist())
        elif kind == "b":
            formats.append("%s")
            columns.append(values.tolist())
        else:
            return df.to_csv(index=False, float_format=float_format, lineterminator="\n")
    row = ",".join(formats)
    return header + "\n".join([row % cells for cells in zip(*columns, strict=True)]) + "\n"


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write :func:`json_text` of ``obj`` atomically."""
    return atomic_write_text(path, json_text(obj))


def save_png(fig, path: str | os.PathLike[str], dpi: int = 150) -> Path:
    """Save a matplotlib figure atomically as PNG and close it."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


@contextlib.contextmanager
def output_lock(folder: str | os.PathLike[str], name: str = ".vexatlab.lock") -> Iterator[Path]:
    """Hold an exclusive lock on an output folder (``folder/name``) while writing it.

    Two runs writing one folder would interleave their outputs and their manifests; the second
    stops at once instead. The lock is an advisory ``flock``: the OS releases it when the
    holding process ends, however it ends (kill -9 included), so a stale lock file never blocks.

    Raises
    ------
    BlockingIOError
        ``errno.EBUSY``-style error naming the folder and the holder's pid, if another process
        holds the lock.
    """
    import fcntl

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip() or "?"
            raise BlockingIOError(errno.EBUSY, _lock_holder_message(holder, path),
                                  str(folder)) from None  # fmt: skip
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield folder
    finally:
        os.close(fd)


def _lock_holder_message(holder: str, path: Path) -> str:
    """Why a lock is refused: the run that holds it, or the processes a run that ended left
    holding it (children share their parent's ``flock``)."""
    try:
        os.kill(int(holder), 0)
    except ProcessLookupError:
        return (f"the vexatlab run (pid {holder}) that locked this folder has ended, but "
                f"processes it started still hold {path.name} (`fuser {path}` lists them); "
                "wait for them to end or choose another --out")  # fmt: skip
    except (ValueError, OSError):
        pass
    return (f"another vexatlab run (pid {holder}) is writing this folder; wait for it to "
            "finish or choose another --out")  # fmt: skip


def die_with_parent(parent_pid: int, poll_s: float = 0.5) -> None:
    """End this (child) process when ``parent_pid``, its parent, ends, however that ends.

    A child forked while its parent held an :func:`output_lock` shares the lock (``flock``
    belongs to the open file, which the child inherits), so a child that outlives a killed
    parent keeps the folder locked and the rerun is refused. On Linux, ``PR_SET_PDEATHSIG``
    has the kernel send this process SIGTERM when the parent dies (SIGKILL included); where
    that is not available, a daemon thread checks every ``poll_s`` seconds whether the parent
    is still this process's parent. Call it first thing in the child (a pool's initializer).
    If the parent is already gone, this process ends at once. (Linux signals the death of the
    parent *thread* that started the child: start processes from a thread that outlives them,
    as the main thread does.)
    """
    import signal
    import sys

    armed = False
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(1, int(signal.SIGTERM), 0, 0, 0) == 0  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent_pid:  # the parent died before this took effect
        os._exit(1)
    if not armed:
        watch_parent(parent_pid, poll_s)


def watch_parent(parent_pid: int, poll_s: float = 0.5) -> None:
    """Start a daemon thread that ends this process (``os._exit(1)``) once its parent is no
    longer ``parent_pid`` (the parent ended and this process was re-parented)."""
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="vexatlab-parent-watch", daemon=True).start()
