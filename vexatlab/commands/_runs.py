"""What every command that runs a batch of trials shares: the worker count, the progress
options (``--quiet``, ``--log``) and the exit status of a run whose trials failed."""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from vexatlab.commands._errors import EXIT_TRIALS_FAILED


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS says, else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


#: Peak resident memory of one worker process [MiB]: an interpreter with numpy, scipy and the
#: compiled kernels loaded. Measured: the two workers of ``vexatlab sweep --executor dask-local
#: --workers 2`` peaked at 214 and 307 MiB (manifest.json's ``worker_peak_rss_MiB``, 2 cores,
#: Linux); 64 of them on 2 cores took ~8 GB (issue 24).
WORKER_MEMORY_MIB = 310.0


def available_memory_mib() -> float | None:
    """Memory the system can give new processes [MiB] (Linux ``MemAvailable``; elsewhere the
    free physical pages), or None where the OS does not say."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 2.0**20
    except (AttributeError, OSError, ValueError):
        return None


def cap_processes(requested: int | None, option: str) -> int:
    """Worker processes for ``option`` (``--jobs``, ``--workers``): ``requested`` capped by the
    machine, its available cores and the workers of :data:`WORKER_MEMORY_MIB` its available
    memory holds, with a warning naming the requested and the used count; the cap when
    nothing was requested (a note when memory, not the cores, sets it).

    More workers than cores only add memory (one interpreter and compiled kernels each) and
    contention; they cannot make a CPU-bound run faster. More than the memory holds would
    swap, or have the OS kill them.
    """
    cores = available_cores()
    memory_mib = available_memory_mib()
    by_memory = None if memory_mib is None else max(1, int(memory_mib // WORKER_MEMORY_MIB))
    limit = cores if by_memory is None else min(cores, by_memory)
    memory_why = "" if memory_mib is None else (
        f"{memory_mib / 1024:.1f} GiB of available memory hold {by_memory} worker(s) of "
        f"~{WORKER_MEMORY_MIB:.0f} MiB"
    )  # fmt: skip
    if requested is None:
        if limit < cores:
            click.echo(f"note: {option} {limit}, not one per core ({cores}): {memory_why}",
                       err=True)  # fmt: skip
        return limit
    if requested > limit:
        why = [f"{cores} available core(s)"] if requested > cores else []
        if by_memory is not None and requested > by_memory:
            why.append(memory_why)
        click.echo(f"warning: {option} {requested} is more than this machine runs at once "
                   f"({'; '.join(why)}); using {limit}", err=True)  # fmt: skip
        return limit
    return requested


def resolve_jobs(jobs: int | None) -> int:
    """``--jobs``: the cores available by default; capped by the machine, with a warning
    (:func:`cap_processes`)."""
    return cap_processes(jobs, "--jobs")


def exit_if_trials_failed(counts: dict, what: str) -> None:
    """Exit with status 3 when any trial failed; the last line says how many."""
    failed = int(counts.get("failed", 0))
    if failed:
        click.echo(
            f"error: {failed} of {counts.get('total', '?')} {what} failed (their errors are in "
            f"the output's tables; rerun to retry them): exit status {EXIT_TRIALS_FAILED}",
            err=True,
        )
        raise SystemExit(EXIT_TRIALS_FAILED)


def load_model_files(paths: tuple[str, ...] | list[str]) -> None:
    """Register the models of ``--model-file`` paths (for this run and its workers).

    Raises
    ------
    click.BadParameter
        Naming the file and why it is not a model module (exit status 2).
    """
    from vexatlab.models import ModelError, registry

    for path in paths:
        try:
            registry.load_model_file(path)
        except ModelError as exc:
            raise click.BadParameter(str(exc), param_hint="--model-file") from None


def _model_file_callback(ctx: click.Context, param: click.Parameter, value) -> None:
    load_model_files(tuple(value or ()))


#: ``--model-file PATH.py`` (repeatable): a model module registered for this run, exactly like an
#: installed one (every command that takes ``--model`` or ``--models``).
model_file_option = click.option(
    "--model-file",
    "model_files",
    multiple=True,
    type=click.Path(exists=True, dir_okay=False),
    is_eager=True,
    expose_value=False,
    callback=_model_file_callback,
    help="A Python file defining a model (docs/adding-a-model.md), registered for this run "
    "like an installed one; repeatable.",
)


def model_files_in(args: list[str]) -> list[str]:
    """The ``--model-file`` values among command-line ``args`` (``--model-file X`` or
    ``--model-file=X``), so that the CLI can register them before a command module is imported
    (its choices of models are then complete)."""
    found = []
    for i, arg in enumerate(args):
        if arg == "--model-file" and i + 1 < len(args):
            found.append(args[i + 1])
        elif arg.startswith("--model-file="):
            found.append(arg.split("=", 1)[1])
    return found


#: The help text of every long command's progress, in one place (appended to its help).
PROGRESS_HELP = (
    "Progress: on a terminal a bar (done/total, ETA) on stderr; without one (a pipe, a log, "
    "CI) a line when the run starts, then every 10 s (VEXATLAB_PROGRESS_INTERVAL_S), with "
    "trials done/total, failures, elapsed time and ETA, and one at the end. A first run "
    "(or one after a code change) says before it compiles the numerical kernels that it does, "
    "and how long that is expected to take. --no-progress drops the bar and lines; --quiet "
    "also the notes (warnings and errors still print); --log FILE appends the full record: "
    "start and end, every note and progress line, and one line per trial run (status, "
    "seconds, id, fields)."
)


def progress_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """``--quiet`` and ``--log FILE`` for a long command (study, compare, paper, experiment,
    sweep): put it right above the function, under its ``click.option`` decorators. The
    options set :func:`vexatlab.progress.configure` for the command's run, so the runner and
    the compile notice below it report accordingly; the function itself never sees them.
    The command's help gets :data:`PROGRESS_HELP`.
    A log that cannot be opened is an error before anything runs (exit status 2)."""
    from vexatlab import progress

    @click.option("--quiet", is_flag=True,
                  help="No progress bar, progress lines or notes on stderr (warnings and "
                  "errors still print).")  # fmt: skip
    @click.option("--log", "log_file", type=click.Path(dir_okay=False, path_type=Path),
                  default=None,
                  help="Append the full record of the run to this file: every note and "
                  "progress line and one line per trial (status, seconds), one write a "
                  "line (safe to share between runs).")  # fmt: skip
    @functools.wraps(command)
    def wrapper(*args: Any, quiet: bool, log_file: Path | None, **kwargs: Any) -> Any:
        line = " ".join(["vexatlab", *sys.argv[1:]])
        configured = progress.configure(quiet=quiet, log_path=log_file, command=line)
        try:
            configured.__enter__()
        except OSError as exc:
            raise click.BadParameter(f"{log_file}: cannot append to it ({exc.strerror or exc})",
                                     param_hint="--log") from None  # fmt: skip
        with contextlib.ExitStack() as stack:
            stack.push(configured)
            return command(*args, **kwargs)

    wrapper.__doc__ = f"{(command.__doc__ or '').rstrip()}\n\n{PROGRESS_HELP}"
    return wrapper
