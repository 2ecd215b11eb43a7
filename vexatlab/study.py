"""Batch runner for studies: parallel workers, an on-disk cache of finished trials, resume.

A study is a list of *trial specifications* (small JSON-able dicts) and a *trial function* that
turns one specification into a result row (plus optional arrays). The runner

* names every trial by a stable hash of its specification (:func:`trial_id`), so the same
  trial always lands in the same cache file whatever the order or the worker;
* writes each finished trial to ``cache_dir`` at once and atomically (temporary file, then
  ``os.replace``), from the worker itself, so a run killed at any moment loses at most the
  trials that were in flight;
* skips trials whose cache file exists, so rerunning a command resumes where it stopped;
* records a trial that raises as ``status = "failed"`` with its error, and carries on.

The trial function must be a module-level function (it is pickled to worker processes).
"""

from __future__ import annotations

import hashlib
import io
import json
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vexatlab._io import atomic_write_bytes, atomic_write_text

TrialFunction = Callable[[Mapping[str, Any]], "TrialResult"]


@dataclass
class TrialResult:
    """What a trial function returns: one table row and optional named arrays."""

    row: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)


class StudyInterrupted(RuntimeError):
    """Raised by :func:`run_trials` when ``stop_after`` trials finished (a test hook)."""


def trial_id(spec: Mapping[str, Any]) -> str:
    """Stable 16-hex-digit identifier of a trial specification."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


class TrialCache:
    """Finished trials on disk: ``trials/<id>.json`` (row) and ``traces/<id>.npz`` (arrays)."""

    def __init__(self, cache_dir: Path) -> None:
        self.root = Path(cache_dir)

    def row_path(self, tid: str) -> Path:
        return self.root / "trials" / f"{tid}.json"

    def arrays_path(self, tid: str) -> Path:
        return self.root / "traces" / f"{tid}.npz"

    def has(self, tid: str) -> bool:
        return self.row_path(tid).exists()

    def load_row(self, tid: str) -> dict[str, Any]:
        return json.loads(self.row_path(tid).read_text())

    def load_arrays(self, tid: str) -> dict[str, np.ndarray] | None:
        path = self.arrays_path(tid)
        if not path.exists():
            return None
        with np.load(path) as data:
            return {k: data[k] for k in data.files}

    def store(self, tid: str, result: TrialResult) -> None:
        # arrays first: a row on disk promises that its arrays are complete
        if result.arrays:
            buf = io.BytesIO()
            np.savez_compressed(buf, **result.arrays)
            atomic_write_bytes(self.arrays_path(tid), buf.getvalue())
        atomic_write_text(self.row_path(tid), json.dumps(result.row, sort_keys=True, default=float))


def _execute(run_trial: TrialFunction, spec: Mapping[str, Any], cache_root: str) -> dict:
    """Run one trial in a worker, turning exceptions into a failed row, and cache it."""
    tid = trial_id(spec)
    start = time.perf_counter()
    try:
        result = run_trial(spec)
        row = dict(spec) | dict(result.row)
        row.setdefault("status", "ok")
        row.setdefault("error", "")
    except Exception as exc:  # noqa: BLE001 - one failing trial must not stop the study
        message = f"{type(exc).__name__}: {exc}".replace("\n", " ")
        last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
        if last:
            message += f" (at {Path(last[0].filename).name}:{last[0].lineno})"
        result = TrialResult(row={})
        row = dict(spec) | {"status": "failed", "error": message}
    row["trial_id"] = tid
    row["wall_s"] = time.perf_counter() - start
    TrialCache(Path(cache_root)).store(tid, TrialResult(row=row, arrays=result.arrays))
    return row


def run_trials(
    specs: Sequence[Mapping[str, Any]],
    run_trial: TrialFunction,
    cache_dir: Path,
    *,
    jobs: int = 1,
    progress: bool = True,
    label: str = "trials",
    stop_after: int | None = None,
    warm_up: Callable[[], None] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, int]]:
    """Run every trial not yet in the cache and return all rows in ``specs`` order.

    Parameters
    ----------
    specs : sequence of mapping
        Trial specifications (JSON-able). Their hash names the cache entry.
    run_trial : callable
        Module-level function ``spec -> TrialResult``.
    cache_dir : Path
        Folder of the trial cache (created when missing).
    jobs : int, default 1
        Worker processes; 1 runs in this process.
    progress : bool, default True
        Show a progress bar with trial counts and an ETA on stderr.
    label : str
        Progress-bar label.
    stop_after : int, optional
        Stop (raising :class:`StudyInterrupted`) once this many new trials finished; a hook for
        testing resume, equivalent to killing the process at that point.
    warm_up : callable, optional
        Called once in this process before the worker pool starts (only when there is work
        for more than one worker): it compiles, or loads, the numba kernels the trials use, so
        the workers load them from numba's on-disk cache instead of each compiling the same
        code at the same time (on a fresh install that would double the wait).

    Returns
    -------
    rows : list of dict
        One row per spec, from the cache or freshly computed.
    counts : dict
        ``total``, ``cached`` (found finished), ``computed``, ``ok``, ``failed``.
    """
    import click

    cache = TrialCache(cache_dir)
    ids = [trial_id(s) for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError("specs contains duplicate trial specifications")
    todo = [(tid, s) for tid, s in zip(ids, specs, strict=True) if not cache.has(tid)]
    cached = len(specs) - len(todo)
    done = 0
    root = str(cache.root)
    cache.root.mkdir(parents=True, exist_ok=True)

    bar = click.progressbar(
        length=len(todo),
        label=f"{label} ({cached} cached)",
        show_pos=True,
        show_eta=True,
        file=None if progress else io.StringIO(),
    )
    with bar:
        if jobs <= 1 or len(todo) <= 1:
            for _, spec in todo:
                _execute(run_trial, spec, root)
                done += 1
                bar.update(1)
                if stop_after is not None and done >= stop_after:
                    raise StudyInterrupted(f"stopped after {done} trials")
        else:
            if warm_up is not None:
                t0 = time.perf_counter()
                warm_up()
                if time.perf_counter() - t0 > 5.0:
                    click.echo(
                        f"\ncompiled the numerical kernels in {time.perf_counter() - t0:.0f} s "
                        "(cached for later runs)",
                        err=True,
                    )
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = [pool.submit(_execute, run_trial, spec, root) for _, spec in todo]
                try:
                    for fut in as_completed(futures):
                        fut.result()
                        done += 1
                        bar.update(1)
                        if stop_after is not None and done >= stop_after:
                            raise StudyInterrupted(f"stopped after {done} trials")
                except BaseException:
                    for f in futures:
                        f.cancel()
                    raise

    rows = [cache.load_row(tid) for tid in ids]
    n_failed = sum(r.get("status") == "failed" for r in rows)
    counts = {
        "total": len(rows),
        "cached": cached,
        "computed": done,
        "ok": len(rows) - n_failed,
        "failed": n_failed,
    }
    return rows, counts
