"""Progress of long runs, readable anywhere: a bar on a terminal, lines in a log or a pipe.

The one implementation every long command uses (``study``, ``compare``, ``paper``,
``experiment``, ``sweep``; the runner :mod:`vexatlab.study` and the paper's parts):

* stderr a terminal: click's progress bar (done/total, ETA), as before;
* stderr not a terminal (a pipe, a CI log, ``nohup``, a batch job): a line when the run
  starts, then one every :func:`interval_s` seconds (default 10, ``VEXATLAB_PROGRESS_INTERVAL_S``)
  whether or not anything finished, and one at the end::

      kirsch1994: 12/120 trials done, 0 failed, 0:00:41 elapsed, ETA 0:06:09

  The lines come from a timer thread, so a long trial or the first run's compile does not
  silence them;
* :func:`note`: a one-line message (e.g. the compile notice, printed *before* the compile);
* ``--quiet`` (:func:`configure`): none of the above; warnings and errors still print;
* ``--log FILE`` (:func:`configure`): every line above, and one line per trial run (its
  status and seconds), appended to FILE. Each line is one ``write`` to a file opened with
  ``O_APPEND``, so the lines of worker processes and of concurrent runs never interleave
  within a line, and a run killed at any moment leaves every line it wrote whole.

The settings are process-wide (a module global, inherited by forked workers), set by the
command line for the duration of one command.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: Seconds between two progress lines without a terminal (``VEXATLAB_PROGRESS_INTERVAL_S``).
DEFAULT_INTERVAL_S = 10.0


@dataclass(frozen=True)
class Settings:
    """How progress is reported: ``quiet`` (nothing), ``log_path`` (the full record);
    ``in_command``: inside :func:`configure` (a command's run, which ends)."""

    quiet: bool = False
    log_path: Path | None = None
    in_command: bool = False


_settings = Settings()
#: Held while a line is written, and across ``fork`` (:func:`os.register_at_fork`): a child
#: never inherits it held by the timer thread, which does not exist in the child.
_write_lock = threading.Lock()
_active_bars = 0
#: The runs in progress in this process, innermost last (:func:`phase` names the innermost's).
_current: list[Progress] = []


def _before_fork() -> None:
    _write_lock.acquire()


def _after_fork() -> None:
    _write_lock.release()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_before_fork, after_in_parent=_after_fork,
                        after_in_child=_after_fork)  # fmt: skip


class _Ticker:
    """A daemon thread calling ``emit()`` every ``every_s`` seconds until :meth:`stop`."""

    def __init__(self, emit: Callable[[], None], every_s: float) -> None:
        self._emit = emit
        self._every_s = every_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="vexatlab-progress", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self._every_s):
            self._emit()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join()


#: After a run's items, until the command ends or another run starts: lines saying that
#: its outputs are being written (:meth:`Progress.__exit__`), so the tables and figures of a
#: long ensemble are not a silence either.
_tail: list[_Ticker] = []


def _stop_tail() -> None:
    while _tail:
        _tail.pop().stop()


def settings() -> Settings:
    """The settings in force (:func:`configure`)."""
    return _settings


def interval_s() -> float:
    """Seconds between progress lines without a terminal: ``VEXATLAB_PROGRESS_INTERVAL_S``
    (a positive number) or :data:`DEFAULT_INTERVAL_S`.

    Raises
    ------
    ValueError
        If the variable is set to something other than a positive number.
    """
    text = os.environ.get("VEXATLAB_PROGRESS_INTERVAL_S", "").strip()
    if not text:
        return DEFAULT_INTERVAL_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise ValueError(
            f"VEXATLAB_PROGRESS_INTERVAL_S = {text!r}; allowed a positive number of seconds "
            f"(default {DEFAULT_INTERVAL_S:g})"
        )
    return value


@contextlib.contextmanager
def configure(*, quiet: bool = False, log_path: str | os.PathLike[str] | None = None,
              command: str = "") -> Iterator[Settings]:  # fmt: skip
    """Report progress this way until the block ends (the command line's ``--quiet`` and
    ``--log``); the log, when given, gets a ``start`` line naming ``command`` and an ``end``
    line with the exit status.

    Raises
    ------
    OSError
        Before anything runs, if ``log_path`` cannot be opened for appending.
    """
    global _settings
    path = None if log_path is None else Path(log_path)
    if path is not None:
        if path.parent != Path(""):
            path.parent.mkdir(parents=True, exist_ok=True)
        os.close(os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644))
    previous, _settings = _settings, Settings(quiet=quiet, log_path=path, in_command=True)
    status = "error"
    try:
        log("start", f"pid {os.getpid()}: {command}".rstrip(": "))
        yield _settings
        status = "exit status 0"
    except SystemExit as exc:
        status = f"exit status {exc.code if isinstance(exc.code, int) else 1}"
        raise
    except BaseException as exc:
        status = f"error {type(exc).__name__}: {exc}".replace("\n", " ")
        raise
    finally:
        _stop_tail()
        log("end", status)
        _settings = previous


def _utc() -> str:
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def log(kind: str, text: str) -> None:
    """Append ``<UTC time>  <kind>  <text>`` to the log (nothing without ``--log``)."""
    path = _settings.log_path
    if path is None:
        return
    line = f"{_utc()}\t{kind}\t{text}".replace("\n", " ") + "\n"
    with _write_lock:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode())
        finally:
            os.close(fd)


def _stderr_line(text: str) -> None:
    with _write_lock:
        stream = sys.stderr
        stream.write(("\n" if _active_bars else "") + text + "\n")
        stream.flush()


def note(text: str) -> None:
    """A one-line message on stderr (not with ``--quiet``) and in the log."""
    log("note", text)
    if not _settings.quiet:
        _stderr_line(text)


def format_s(seconds: float) -> str:
    """``H:MM:SS`` of a duration (whole seconds)."""
    s = max(0, round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def describe_spec(spec: Mapping[str, Any], limit: int = 40) -> str:
    """``key=value`` of a trial specification's short scalar fields (for the log)."""
    items = []
    for key, value in spec.items():
        if isinstance(value, bool | int | float | str) and len(str(value)) <= limit:
            items.append(f"{key}={value}")
    return " ".join(items)


class Progress:
    """Progress of ``total`` items of one run (a context manager).

    Parameters
    ----------
    total : int
        Items to do in this run.
    label : str
        What runs ("kirsch1994"), the start of every line.
    unit : str, default "trials"
        What the items are.
    cached : int, default 0
        Items found done (named in the first line).
    show : bool, default True
        False: no bar and no lines (the log still gets every line); as with ``--quiet``.
    every_s : float, optional
        Seconds between lines without a terminal (default :func:`interval_s`).
    """

    def __init__(self, total: int, label: str, *, unit: str = "trials", cached: int = 0,
                 show: bool = True, every_s: float | None = None) -> None:  # fmt: skip
        self.total = int(total)
        self.label = label
        self.unit = unit
        self.cached = int(cached)
        self.done = 0
        self.failed = 0
        self.phase = ""
        self._show = show and not _settings.quiet
        self._tty = self._show and _is_tty(sys.stderr)
        self._interval_s = interval_s() if every_s is None else float(every_s)
        self._t0 = self._t_rate = time.monotonic()
        self._done_at_rate = 0
        self._bar: Any = None
        self._ticker: _Ticker | None = None

    # ---- lifecycle
    def __enter__(self) -> Progress:
        global _active_bars
        _stop_tail()
        self._t0 = self._t_rate = time.monotonic()
        first = f"{self.label}: {self.total} {self.unit} to run" + (
            f" ({self.cached} cached)" if self.cached else "")  # fmt: skip
        log("progress", first)
        _current.append(self)
        if self._tty:
            import click

            self._bar = click.progressbar(length=self.total, label=f"{self.label} ({self.cached} "
                                          "cached)", show_pos=True, show_eta=True,
                                          file=sys.stderr)  # fmt: skip
            self._bar.__enter__()
            _active_bars += 1
        elif self._show:
            _stderr_line(first)
            self._ticker = _Ticker(lambda: self._emit(self.line()), self._interval_s)
        return self

    def __exit__(self, *exc: object) -> None:
        global _active_bars
        if self._ticker is not None:
            self._ticker.stop()
        if self in _current:
            _current.remove(self)
        if self._bar is not None:
            self._bar.__exit__(*exc)
            _active_bars -= 1
        line = self.line(final=True)
        log("progress", line)
        if self._show and not self._tty:
            _stderr_line(line)
        if exc[0] is None and not _current:
            self._start_tail()

    @staticmethod
    def _emit(line: str) -> None:
        log("progress", line)
        _stderr_line(line)

    def _start_tail(self) -> None:
        """Lines while the caller writes the outputs, inside a command (:func:`configure`)."""
        if not (self._show and not self._tty and _settings.in_command):
            return
        t_end = time.monotonic()
        head = f"{self.label}: {self.done}/{self.total} {self.unit} done, writing the outputs"
        _tail.append(_Ticker(lambda: self._emit(f"{head}, {format_s(time.monotonic() - t_end)}"
                                                " since"), self._interval_s))  # fmt: skip

    # ---- reporting
    def set_phase(self, text: str) -> None:
        """What the run is doing instead of its items (e.g. compiling); "" when back at them,
        which restarts the ETA's clock (the phase's time would otherwise count as work)."""
        if self.phase and not text:
            self._t_rate, self._done_at_rate = time.monotonic(), self.done
        self.phase = text

    def trial(self, row: Mapping[str, Any], spec: Mapping[str, Any] | None = None) -> None:
        """Record one finished trial: its ``status`` and ``wall_s`` go to the log."""
        status = str(row.get("status", "ok"))
        wall = row.get("wall_s")
        seconds = f"{float(wall):.2f} s" if isinstance(wall, int | float) else "? s"
        what = describe_spec(spec if spec is not None else row)
        error = f"\terror={row.get('error')}" if status == "failed" else ""
        tid = f"id={row.get('trial_id', '?')}"
        log("trial", f"{self.label}\t{self.done + 1}/{self.total}\t{status}\t{seconds}\t{tid} "
                     f"{what}{error}")  # fmt: skip
        self.update(1, failed=int(status == "failed"))

    def update(self, n: int = 1, failed: int = 0) -> None:
        """``n`` more items done, ``failed`` of them failed."""
        self.done += n
        self.failed += failed
        if self._bar is not None:
            self._bar.update(n)

    def eta_s(self) -> float | None:
        """Seconds still to go at the rate since the work (re)started; None before an item."""
        n = self.done - self._done_at_rate
        if n <= 0:
            return None
        rate = (time.monotonic() - self._t_rate) / n
        return rate * (self.total - self.done)

    def line(self, final: bool = False) -> str:
        """``label: done/total unit done, failed, elapsed, ETA`` (the line without a TTY)."""
        elapsed = format_s(time.monotonic() - self._t0)
        head = f"{self.label}: {self.done}/{self.total} {self.unit} done, {self.failed} failed"
        if final:
            return f"{head}, {elapsed} elapsed" + ("" if self.done == self.total else " (stopped)")
        eta = self.eta_s()
        tail = f"ETA {format_s(eta)}" if eta is not None else "ETA unknown"
        if self.phase:
            tail += f" ({self.phase})"
        return f"{head}, {elapsed} elapsed, {tail}"


def _is_tty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


@contextlib.contextmanager
def phase(text: str) -> Iterator[None]:
    """The running :class:`Progress` (if any) says ``text`` instead of an ETA until the block
    ends (e.g. "compiling the numerical kernels, ~75 s expected")."""
    current = _current[-1] if _current else None
    if current is not None:
        current.set_phase(text)
    try:
        yield
    finally:
        if current is not None:
            current.set_phase("")
