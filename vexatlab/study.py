"""Batch runner for studies: parallel workers, an on-disk cache of finished trials, resume.

A study is a list of *trial specifications* (small JSON-able dicts) and a *trial function* that
turns one specification into a result row (plus optional arrays). The runner

* names every trial by a stable hash of its specification and of the code that runs it
  (:func:`trial_id`, :func:`code_fingerprint`), so the same trial always lands in the same
  cache file whatever the order or the worker, and a code change never reuses a stale trial;
* writes each finished trial to ``cache_dir`` at once and atomically (temporary file, then
  ``os.replace``), from the worker itself, so a run killed at any moment loses at most the
  trials that were in flight;
* skips trials whose cache file exists and did not fail, so rerunning a command resumes where
  it stopped and retries the failed trials;
* records a trial that raises as ``status = "failed"`` with its error, and carries on.

Inputs that a specification names but does not contain (a parameter file, protocol constants)
must be put into the specification by content (a hash) by the experiment that builds it.

The trial function must be a module-level function (it is pickled to worker processes).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import io
import json
import os
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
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


#: Packages whose source code decides a trial's result (:func:`code_fingerprint`).
FINGERPRINT_PACKAGES: tuple[str, ...] = ("vexatlab", "perturbations", "sysid")


def source_fingerprint(roots: Mapping[str, Path], extra: str = "") -> str:
    """sha256 over every ``*.py`` file below each root (outside ``__pycache__``) and ``extra``.

    Parameters
    ----------
    roots : mapping of str to Path
        Package name → package folder. Files are hashed as ``name/relative/path`` plus their
        bytes, in sorted order, so the result does not depend on where the packages live.
    extra : str, optional
        Further text to hash (e.g. the package version).

    Returns
    -------
    str
        64 hex digits.
    """
    h = hashlib.sha256()
    h.update(extra.encode() + b"\0")
    for name in sorted(roots):
        root = Path(roots[name])
        files = sorted(
            f for f in root.rglob("*.py") if "__pycache__" not in f.relative_to(root).parts
        )
        for f in files:
            data = f.read_bytes()
            rel = f"{name}/{f.relative_to(root).as_posix()}"
            h.update(f"{rel}\0{len(data)}\0".encode() + data)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Fingerprint of the installed code that runs the trials (computed once per process).

    The sha256 of the source files of :data:`FINGERPRINT_PACKAGES` as installed (for an
    editable install, the working tree) and of the Python and library versions
    (:func:`vexatlab.provenance.versions`: vexatlab, numpy, scipy, numba, control, ...). It is
    part of every :func:`trial_id`, so trials cached by other code are recomputed, not reused.
    """
    roots: dict[str, Path] = {}
    for name in FINGERPRINT_PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            raise RuntimeError(f"cannot locate the installed package {name!r}")
        roots[name] = Path(list(spec.submodule_search_locations)[0])
    from vexatlab.provenance import versions

    # the libraries that compute the numbers (waveform filters, solver, spectra) count too
    libs = {k: v for k, v in versions().items() if k != "platform"}
    return source_fingerprint(roots, extra=json.dumps(libs, sort_keys=True))


def trial_id(spec: Mapping[str, Any], code: str | None = None) -> str:
    """Stable 16-hex-digit identifier of a trial: its specification and the code that runs it.

    Parameters
    ----------
    spec : mapping
        The JSON-able trial specification.
    code : str, optional
        Code fingerprint; by default :func:`code_fingerprint`.
    """
    code = code_fingerprint() if code is None else code
    text = json.dumps(
        {"spec": spec, "code": code}, sort_keys=True, separators=(",", ":"), default=str
    )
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

    def has_finished(self, tid: str) -> bool:
        """True if the trial is cached and did not fail (a failed trial is to be retried)."""
        return self.state(tid) == "finished"

    def state(self, tid: str) -> str:
        """``"missing"``, ``"finished"``, ``"failed"`` (to be retried) or ``"corrupt"`` (an
        entry that cannot be read as a trial row: empty, truncated or not JSON; recomputed)."""
        path = self.row_path(tid)
        if not path.exists():
            return "missing"
        try:
            row = self.load_row(tid)
        except (OSError, ValueError):
            return "corrupt"
        if not isinstance(row, dict) or row.get("trial_id", tid) != tid:
            return "corrupt"
        return "failed" if row.get("status") == "failed" else "finished"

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


def _execute(
    run_trial: TrialFunction,
    spec: Mapping[str, Any],
    cache_root: str,
    tid: str | None = None,
    code: str | None = None,
    keep_arrays: bool = True,
) -> dict:
    """Run one trial in a worker, turning exceptions into a failed row, and cache it.

    ``tid`` and ``code`` (the trial id and code fingerprint the parent computed) default to
    those of this process; ``keep_arrays`` False drops the trial's arrays (traces).
    """
    code = code_fingerprint() if code is None else code
    tid = trial_id(spec, code) if tid is None else tid
    row, arrays = _run_one(run_trial, spec, tid, code)
    TrialCache(Path(cache_root)).store(tid, TrialResult(row=row, arrays=arrays if keep_arrays
                                                        else {}))  # fmt: skip
    return row


def _execute_batch(
    run_trial: TrialFunction,
    items: Sequence[tuple[str, Mapping[str, Any]]],
    code: str,
    keep_arrays: bool,
) -> list[tuple[str, dict, dict]]:
    """Run a batch of trials (one task of a distributed executor) and return their rows and
    arrays; the client stores them, so workers need no access to the cache folder.

    Raises
    ------
    RuntimeError
        If this worker runs other code than the client (another vexatlab or library
        version on a cluster node): its results would be cached under the client's ids.
    """
    if code_fingerprint() != code:
        raise RuntimeError(
            "this worker runs other code than the client (vexatlab source or library "
            "versions differ); install the same versions on every worker"
        )
    out = []
    for tid, spec in items:
        row, arrays = _run_one(run_trial, spec, tid, code)
        out.append((tid, row, arrays if keep_arrays else {}))
    return out


def _run_one(
    run_trial: TrialFunction, spec: Mapping[str, Any], tid: str, code: str
) -> tuple[dict, dict]:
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
    row["code_fingerprint"] = code
    row["wall_s"] = time.perf_counter() - start
    return row, result.arrays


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
    executor: Executor | None = None,
    batch_size: int = 1,
    keep_arrays: bool = True,
) -> tuple[list[dict[str, Any]], dict[str, int]]:
    """Run every trial not yet in the cache and return all rows in ``specs`` order.

    Parameters
    ----------
    specs : sequence of mapping
        Trial specifications (JSON-able). Their hash, with the code fingerprint, names the
        cache entry (:func:`trial_id`); a cached trial that failed is run again.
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
    executor : concurrent.futures.Executor, optional
        Run the trials on this executor instead of a local process pool (e.g. a Dask
        ``Client.get_executor()``), ``batch_size`` trials per task; the results come back to
        this process, which caches each batch as it arrives (workers need not see the cache
        folder). ``jobs`` is then ignored.
    batch_size : int, default 1
        Trials per executor task.
    keep_arrays : bool, default True
        Cache the trials' arrays (traces); False keeps only the rows.

    Returns
    -------
    rows : list of dict
        One row per spec, from the cache or freshly computed.
    counts : dict
        ``total``, ``cached`` (found finished, not failed), ``computed``, ``ok``, ``failed``.
    """
    import click

    cache = TrialCache(cache_dir)
    code = code_fingerprint()
    ids = [trial_id(s, code) for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError("specs contains duplicate trial specifications")
    states = [cache.state(tid) for tid in ids]
    todo = [
        (tid, s) for tid, s, st in zip(ids, specs, states, strict=True) if st != "finished"
    ]
    cached = len(specs) - len(todo)
    corrupt = [tid for tid, st in zip(ids, states, strict=True) if st == "corrupt"]
    if corrupt:
        click.echo(
            f"warning: {len(corrupt)} cached trial file(s) could not be read (empty, truncated "
            f"or not JSON, e.g. {cache.row_path(corrupt[0])}); discarded and recomputed",
            err=True,
        )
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
        if executor is not None:
            size = max(1, int(batch_size))
            batches = [todo[i : i + size] for i in range(0, len(todo), size)]
            futures = [
                executor.submit(_execute_batch, run_trial, batch, code, keep_arrays)
                for batch in batches
            ]
            try:
                for fut in as_completed(futures):
                    results = fut.result()
                    for tid, row, arrays in results:
                        cache.store(tid, TrialResult(row=row, arrays=arrays))
                    done += len(results)
                    bar.update(len(results))
                    if stop_after is not None and done >= stop_after:
                        raise StudyInterrupted(f"stopped after {done} trials")
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
        elif jobs <= 1 or len(todo) <= 1:
            for tid, spec in todo:
                _execute(run_trial, spec, root, tid, code, keep_arrays)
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
            with ProcessPoolExecutor(
                max_workers=jobs, initializer=_worker_init, initargs=(os.getpid(),)
            ) as pool:
                futures = [
                    pool.submit(_execute, run_trial, spec, root, tid, code, keep_arrays)
                    for tid, spec in todo
                ]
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
        "retried": states.count("failed"),
        "ok": len(rows) - n_failed,
        "failed": n_failed,
    }
    return rows, counts


def _worker_init(parent_pid: int) -> None:
    """Worker start-up: end this worker when the parent process ends, however it ends.

    Without this, killing the main process (SIGTERM, or kill -9) leaves its workers orphaned,
    blocked on a pipe nobody reads. Linux's ``PR_SET_PDEATHSIG`` has the kernel send SIGTERM
    to the worker when its parent dies; elsewhere this is a no-op.
    """
    import signal
    import sys

    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)
