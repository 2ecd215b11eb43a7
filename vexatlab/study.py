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

Long sweeps use :func:`run_batches` instead: the same trial ids and code check, but one cache
file per batch of trials (:class:`BatchCache`, validated on reading; a corrupt file is
recomputed with a warning), at most a few batches in flight, and no result rows kept in the
client, so its memory does not grow with the number of trials (:func:`iter_batch_rows` reads
them back one batch at a time).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import io
import itertools
import json
import os
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Executor,
    ProcessPoolExecutor,
    as_completed,
    wait,
)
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


class ExecutorError(OSError):
    """The executor cannot run the trials, through no fault of the input: a Dask worker runs
    other code than the client, a Dask task's workers kept dying, or a local worker process
    was killed (often by the OS, out of memory). Nothing such a task returned was cached. An
    error of the environment, hence an ``OSError``: the command line prints it as one line,
    exit status 2 (the README's table)."""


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
    payload: dict[str, Any] = {"spec": spec, "code": code}
    model_source = _model_source_sha256(spec)
    if model_source is not None:
        # a model from outside the package: its source is code that decides the result
        payload["model_source_sha256"] = model_source
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _model_source_sha256(spec: Mapping[str, Any]) -> str | None:
    """The source hash of the plugin model a spec names (``spec["model"]``), else None."""
    name = spec.get("model")
    if not isinstance(name, str):
        return None
    from vexatlab.models import registry

    return registry.source_hash(name)


def _check_same_trial(spec: Mapping[str, Any], tid: str, code: str) -> None:
    """Raise ``RuntimeError`` when this worker would not give ``spec`` the client's trial id
    ``tid``: it lacks a plugin model the client has, or has another version of it."""
    if trial_id(spec, code) != tid:
        raise RuntimeError(
            f"this worker does not have the client's version of model {spec.get('model')!r} "
            "(install the same model plugin, or pass the same --model-file, on every worker)"
        )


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
            # uncompressed: with deflate, saving and loading 100 traces took 2.2 s instead of
            # 0.66 s, for files 2.5x smaller
            np.savez(buf, **result.arrays)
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
    if tid is None:
        tid = trial_id(spec, code)
    else:
        _check_same_trial(spec, tid, code)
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
    ExecutorError
        If this worker runs other code than the client (another vexatlab or library
        version on a cluster node): its results would be cached under the client's ids.
    """
    if code_fingerprint() != code:
        import socket

        raise ExecutorError(
            f"the Dask worker on {socket.gethostname()} (pid {os.getpid()}) runs other code "
            f"than the client (code fingerprint {code_fingerprint()[:12]}, the client's "
            f"{code[:12]}: vexatlab source or library versions differ); nothing it ran was "
            "cached; install the same versions on every worker, then rerun"
        )
    out = []
    for tid, spec in items:
        _check_same_trial(spec, tid, code)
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
        Show the progress on stderr (:class:`vexatlab.progress.Progress`: a bar on a
        terminal, else a line every ~10 s with done/total, failures, elapsed time and ETA);
        with ``--log`` every trial's status and seconds also go to the log, whatever this is.
    label : str
        What the progress lines and the log call this run.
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

    from vexatlab.progress import Progress

    bar = Progress(len(todo), label, cached=cached, show=progress)
    spec_of = dict(todo)
    with bar:
        if executor is not None:
            size = max(1, int(batch_size))
            batches = [todo[i : i + size] for i in range(0, len(todo), size)]
            futures = {  # task -> its number of trials
                executor.submit(_execute_batch, run_trial, batch, code, keep_arrays): len(batch)
                for batch in batches
            }
            try:
                for fut in as_completed(futures):
                    results = task_result(fut, _n_trials(futures[fut]))
                    for tid, row, arrays in results:
                        cache.store(tid, TrialResult(row=row, arrays=arrays))
                        bar.trial(row, spec_of[tid])
                    done += len(results)
                    if stop_after is not None and done >= stop_after:
                        raise StudyInterrupted(f"stopped after {done} trials")
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
        elif jobs <= 1 or len(todo) <= 1:
            first = _first_trial_compiles(warm_up, bool(todo))
            for tid, spec in todo:
                with _phase(first if done == 0 else ""):
                    row = _execute(run_trial, spec, root, tid, code, keep_arrays)
                done += 1
                bar.trial(row, spec)
                if stop_after is not None and done >= stop_after:
                    raise StudyInterrupted(f"stopped after {done} trials")
        else:
            if warm_up is not None:
                warm_up()  # says before a compile that it compiles, and for how long
            with process_pool(jobs) as pool:
                futures = {
                    pool.submit(_execute, run_trial, spec, root, tid, code, keep_arrays): spec
                    for tid, spec in todo
                }
                try:
                    for fut in as_completed(futures):
                        row = task_result(fut, "1 trial")
                        done += 1
                        bar.trial(row, futures[fut])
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


def _first_trial_compiles(warm_up: Callable[[], None] | None, any_todo: bool) -> str:
    """Before trials run in this process without a warm-up (one worker): when they simulate
    (``warm_up`` given) and the kernels are not cached, say before the first trial that it
    compiles them (:func:`vexatlab.simulate.announce_compile`); the phase to show meanwhile."""
    if warm_up is None or not any_todo:
        return ""
    from vexatlab.simulate import COMPILE_EXPECTED_S, announce_compile

    if not announce_compile():
        return ""
    return f"the first trial compiles the kernels, ~{COMPILE_EXPECTED_S:.0f} s expected"


def _phase(text: str):
    """:func:`vexatlab.progress.phase` of ``text``, or nothing when it is empty."""
    import contextlib

    from vexatlab.progress import phase

    return phase(text) if text else contextlib.nullcontext()


def process_pool(max_workers: int, mp_context: Any = None) -> ProcessPoolExecutor:
    """A local pool of ``max_workers`` processes that end with this process, however it ends.

    The one way vexatlab starts worker processes (the study's trials, a sweep's batches, the
    paper's parts). Without :func:`vexatlab._io.die_with_parent`, killing the main process
    (SIGTERM, or kill -9) leaves its workers orphaned, running on or blocked on a pipe nobody
    reads, and holding the output folder's lock. On Linux the workers are forked (the
    ``mp_context`` default; Python 3.14 defaults to a fork server, which would be their
    parent), so they start with the kernels the parent compiled or loaded.
    """
    import multiprocessing
    import sys

    if mp_context is None and sys.platform.startswith("linux"):
        mp_context = multiprocessing.get_context("fork")
    return ProcessPoolExecutor(max_workers=max_workers, mp_context=mp_context,
                               initializer=_worker_init, initargs=(os.getpid(),))  # fmt: skip


def _worker_init(parent_pid: int) -> None:
    """Worker start-up: end this worker when the parent process ends, however it ends."""
    from vexatlab._io import die_with_parent

    die_with_parent(parent_pid)


# ---- one cache file a batch: the runner of long sweeps ------------------------------------------

#: Format of a batch file (:class:`BatchCache`); another number is read as corrupt.
BATCH_FORMAT = 1


def batch_id(tids: Sequence[str]) -> str:
    """Stable 16-hex-digit name of a batch: the hash of its trials' ids, in order."""
    return hashlib.sha1("\n".join(tids).encode()).hexdigest()[:16]


class BatchCache:
    """Finished trials on disk, one file a batch: ``batches/<batch id>.json.gz``.

    A batch file holds its trial ids and one row per trial, gzip-compressed (its CRC catches a
    truncated or damaged file) and written atomically, so a file under its real name is either
    complete or detected as corrupt by :meth:`load`. Arrays (traces), when kept, go to
    ``traces/<trial id>.npz`` as in :class:`TrialCache`, before the batch file that lists them.

    The number of trials a batch holds is pinned by the first run in ``batching.json``: the
    batch ids depend on it, so a rerun with another ``batch_size`` reuses the cache's.
    """

    def __init__(self, cache_dir: str | os.PathLike[str]) -> None:
        self.root = Path(cache_dir)

    def path(self, bid: str) -> Path:
        """The file of batch ``bid``."""
        return self.root / "batches" / f"{bid}.json.gz"

    def pinned_batch_size(self, requested: int) -> int:
        """The cache's batch size (written now, as ``requested``, if the cache has none)."""
        path = self.root / "batching.json"
        try:
            size = json.loads(path.read_text())["batch_size"]
            if isinstance(size, int) and size >= 1:
                return size
        except (OSError, ValueError, KeyError, TypeError):
            pass
        atomic_write_text(path, json.dumps({"batch_size": int(requested)}) + "\n")
        return int(requested)

    def load(self, bid: str, tids: Sequence[str]) -> tuple[str, list[dict[str, Any]] | None]:
        """``("missing", None)``, ``("corrupt", None)`` (unreadable, truncated, another
        format, or not the rows of ``tids``: to be recomputed, never read as data) or
        ``("ok", rows)`` with one row per trial id, in order."""
        import gzip
        import zlib

        path = self.path(bid)
        try:
            raw = path.read_bytes()
        except FileNotFoundError:
            return "missing", None
        except OSError:
            return "corrupt", None
        try:
            data = json.loads(gzip.decompress(raw))
        except (OSError, EOFError, ValueError, zlib.error):
            return "corrupt", None
        ok = (
            isinstance(data, dict) and data.get("format") == BATCH_FORMAT
            and data.get("trial_ids") == list(tids) and isinstance(data.get("rows"), list)
            and len(data["rows"]) == len(tids)
            and all(isinstance(r, dict) and r.get("trial_id") == t
                    for r, t in zip(data["rows"], tids, strict=True))
        )  # fmt: skip
        return ("ok", data["rows"]) if ok else ("corrupt", None)

    def store(
        self,
        bid: str,
        tids: Sequence[str],
        rows: Sequence[Mapping[str, Any]],
        arrays: Mapping[str, Mapping[str, np.ndarray]] | None = None,
    ) -> None:
        """Write batch ``bid`` (its arrays first: a batch file promises they are complete)."""
        import gzip

        for tid, arr in (arrays or {}).items():
            if arr:
                buf = io.BytesIO()
                np.savez_compressed(buf, **arr)
                atomic_write_bytes(self.root / "traces" / f"{tid}.npz", buf.getvalue())
        text = json.dumps({"format": BATCH_FORMAT, "batch_id": bid, "trial_ids": list(tids),
                           "rows": list(rows)}, sort_keys=True, default=float)  # fmt: skip
        atomic_write_bytes(self.path(bid), gzip.compress(text.encode(), compresslevel=1))


def plan_batches(
    specs: Iterable[Mapping[str, Any]], size: int, code: str
) -> Iterator[tuple[str, list[str], list[Mapping[str, Any]]]]:
    """``(batch id, trial ids, specs)`` of consecutive runs of ``size`` specs (lazily)."""
    it = iter(specs)
    while True:
        chunk = list(itertools.islice(it, size))
        if not chunk:
            return
        tids = [trial_id(s, code) for s in chunk]
        if len(set(tids)) != len(tids):
            raise ValueError("specs contains duplicate trial specifications")
        yield batch_id(tids), tids, chunk


def run_batches(
    specs: Iterable[Mapping[str, Any]],
    run_trial: TrialFunction,
    cache_dir: str | os.PathLike[str],
    *,
    jobs: int = 1,
    executor: Executor | None = None,
    slots: int = 1,
    batch_size: int = 20,
    keep_arrays: bool = False,
    progress: bool = True,
    label: str = "trials",
    stop_after: int | None = None,
    warm_up: Callable[[], None] | None = None,
    echo: Callable[[str], None] | None = None,
) -> tuple[list[str], dict[str, int]]:
    """Run every trial not yet in a :class:`BatchCache`, with memory that does not grow with
    the number of trials.

    The specs are taken ``batch_size`` at a time (each batch one task), at most
    ``2 * slots + 2`` tasks in flight; each finished batch is written to its cache file at
    once by this process, and its rows are not kept. A run killed at any moment loses at most
    the batches in flight; a rerun computes only the batches without a valid file and, in a
    batch with failed trials, only those.

    Parameters
    ----------
    specs : iterable of mapping
        Trial specifications in order. Iterated twice (a list, or an object whose
        ``__iter__`` starts a fresh generator): once to find what is cached, once to run it.
    run_trial : callable
        Module-level function ``spec -> TrialResult``.
    cache_dir : path-like
        Folder of the batch cache (created when missing).
    jobs : int, default 1
        Local worker processes (forked after ``warm_up``) when no ``executor`` is given;
        1 runs the batches in this process.
    executor : concurrent.futures.Executor, optional
        Run the batches there (e.g. a Dask ``Client.get_executor()``); ``jobs`` is then
        ignored and ``slots`` is the number of tasks it runs at once.
    batch_size : int, default 20
        Trials per batch and task, unless the cache was made with another
        (:meth:`BatchCache.pinned_batch_size`).
    keep_arrays : bool, default False
        Keep the trials' arrays (traces) in ``cache_dir/traces``.
    progress : bool, default True
        Show the progress on stderr, as :func:`run_trials` does.
    label : str
        What the progress lines and the log call this run.
    stop_after : int, optional
        Stop (raising :class:`StudyInterrupted`) once at least this many new trials finished
        (a test hook, like killing the client then).
    warm_up : callable, optional
        Called here before a local process pool starts (its workers fork with the kernels).
    echo : callable, optional
        Where warnings go (default: stderr).

    Returns
    -------
    batch_ids : list of str
        The batch ids in order (read them with :func:`iter_batch_rows`).
    counts : dict
        ``total``, ``cached``, ``computed``, ``retried``, ``ok``, ``failed`` (trials) and
        ``batch_size``.
    """
    import click

    echo = echo or (lambda m: click.echo(m, err=True))
    cache = BatchCache(cache_dir)
    cache.root.mkdir(parents=True, exist_ok=True)
    code = code_fingerprint()
    size = cache.pinned_batch_size(max(1, int(batch_size)))
    if size != batch_size:
        echo(f"note: this cache holds batches of {size} trials; using {size}, not {batch_size}")
    # pass 1: what is there (one batch file in memory at a time)
    bids: list[str] = []
    todo: dict[int, int] = {}  # batch index -> trials to compute
    counts = dict.fromkeys(("total", "cached", "computed", "retried", "ok", "failed"), 0)
    corrupt = []
    for k, (bid, tids, _) in enumerate(plan_batches(specs, size, code)):
        bids.append(bid)
        counts["total"] += len(tids)
        state, rows = cache.load(bid, tids)
        if state == "corrupt":
            corrupt.append(cache.path(bid))
        if rows is None:
            todo[k] = len(tids)
            continue
        failed = sum(r.get("status") == "failed" for r in rows)
        counts["cached"] += len(tids) - failed
        counts["retried"] += failed
        counts["ok"] += len(tids) - failed
        if failed:
            todo[k] = failed
    if corrupt:
        echo(f"warning: {len(corrupt)} cached batch file(s) could not be read as their "
             f"trials (empty, truncated, damaged or of other trials, e.g. {corrupt[0]}); "
             "discarded and recomputed")  # fmt: skip
    if not todo:
        return bids, counts | {"batch_size": size}

    pool = None
    if executor is None and jobs > 1:
        if warm_up is not None:
            warm_up()
        pool = executor = process_pool(jobs)
        slots = jobs
    elif executor is None:
        _first_trial_compiles(warm_up, True)  # the notice; the batch's trials follow at once
    window = 2 * max(1, int(slots)) + 2
    from vexatlab.progress import Progress

    bar = Progress(sum(todo.values()), label, cached=counts["cached"], show=progress)
    in_flight: dict[Any, tuple[str, list[str], list[dict[str, Any]] | None]] = {}

    def finish(bid, tids, kept, results) -> None:
        new = {tid: row for tid, row, _ in results}
        rows = [new.get(t) or kept_row for t, kept_row in
                zip(tids, kept or [None] * len(tids), strict=True)]  # fmt: skip
        cache.store(bid, tids, rows, {t: a for t, _, a in results if a})
        n_failed = sum(r.get("status") == "failed" for r in new.values())
        counts["computed"] += len(new)
        counts["ok"] += len(new) - n_failed
        counts["failed"] += n_failed
        for row in new.values():
            bar.trial(row)

    try:
        with bar:
            for k, (bid, tids, chunk) in enumerate(plan_batches(specs, size, code)):
                if k not in todo:
                    continue
                kept = None
                if todo[k] < len(tids):  # a cached batch with failed trials: rerun those
                    kept = cache.load(bid, tids)[1]
                items = [(t, s) for t, s, r in zip(tids, chunk, kept or [None] * len(tids),
                                                   strict=True)
                         if r is None or r.get("status") == "failed"]  # fmt: skip
                if executor is None:
                    finish(bid, tids, kept, _execute_batch(run_trial, items, code, keep_arrays))
                else:
                    fut = executor.submit(_execute_batch, run_trial, items, code, keep_arrays)
                    in_flight[fut] = (bid, tids, kept)
                    while len(in_flight) >= window:
                        _drain(in_flight, finish, return_when=FIRST_COMPLETED)
                if stop_after is not None and counts["computed"] >= stop_after:
                    raise StudyInterrupted(f"stopped after {counts['computed']} trials")
            while in_flight:
                _drain(in_flight, finish, return_when=FIRST_COMPLETED)
                if stop_after is not None and counts["computed"] >= stop_after:
                    raise StudyInterrupted(f"stopped after {counts['computed']} trials")
    finally:
        for f in in_flight:
            f.cancel()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return bids, counts | {"batch_size": size}


def task_result(fut: Any, what: str) -> Any:
    """The result of an executor task (``what`` it runs, for the message: "3 trials").

    Raises
    ------
    ExecutorError
        In one line, if the task was lost because the process running it died: every Dask
        worker that ran it (Dask's ``KilledWorker``, naming the last worker), or a local
        pool's worker (``BrokenProcessPool``); often a worker out of memory.
    """
    from concurrent.futures.process import BrokenProcessPool

    try:
        return fut.result()
    except BrokenProcessPool as exc:
        raise ExecutorError(
            f"a worker process ended abruptly while running {what} (killed by a signal, often "
            "by the OS when out of memory, or crashed); the trials finished before were "
            "cached; rerun to resume (fewer --jobs need less memory)"
        ) from exc
    except Exception as exc:
        if type(exc).__name__ != "KilledWorker":  # by name: Dask is an optional dependency
            raise
        failures = getattr(exc, "allowed_failures", None)
        last = getattr(getattr(exc, "last_worker", None), "address", None)
        count = f"all {failures + 1}" if isinstance(failures, int) else "all the"
        where = f"; the last was {last}" if last else ""
        raise ExecutorError(
            f"Dask gave up a task ({what}): {count} workers that ran it died (distributed "
            f"KilledWorker{where}; often out of memory: see the workers' logs); its trials "
            "were not cached, those finished before were; rerun to resume"
        ) from exc


def _n_trials(n: int) -> str:
    return f"{n} trial{'s' * (n != 1)}"


def _drain(in_flight: dict, finish: Callable, return_when: str) -> None:
    """Wait for tasks of ``in_flight`` and hand each finished one to ``finish``."""
    done, _ = wait(list(in_flight), return_when=return_when)
    for fut in done:
        bid, tids, kept = in_flight.pop(fut)
        finish(bid, tids, kept, task_result(fut, _n_trials(len(tids))))


def iter_batch_rows(
    cache_dir: str | os.PathLike[str], bids: Sequence[str]
) -> Iterator[list[dict[str, Any]]]:
    """The rows of each batch of ``bids`` in order, one batch in memory at a time.

    Raises
    ------
    RuntimeError
        If a batch file is missing or unreadable (it was removed or damaged after the run).
    """
    import gzip

    cache = BatchCache(cache_dir)
    for bid in bids:
        try:
            data = json.loads(gzip.decompress(cache.path(bid).read_bytes()))
            rows = data["rows"]
        except (OSError, EOFError, ValueError, KeyError, TypeError) as exc:
            raise RuntimeError(f"{cache.path(bid)}: cannot read this batch of the run ({exc}); "
                               "rerun to recompute it") from None  # fmt: skip
        yield rows
