"""What every command that runs a batch of trials shares: the worker count and the exit
status of a run whose trials failed."""

from __future__ import annotations

import os

import click

from vexatlab.commands._errors import EXIT_TRIALS_FAILED


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS says, else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def resolve_jobs(jobs: int | None) -> int:
    """``--jobs``: the cores available by default; capped at them, with a warning.

    More workers than cores only add memory (one interpreter and compiled kernels each) and
    contention; they cannot make a CPU-bound run faster.
    """
    cores = available_cores()
    if jobs is None:
        return cores
    if jobs > cores:
        click.echo(
            f"warning: --jobs {jobs} is more than the {cores} available core(s); using {cores}",
            err=True,
        )
        return cores
    return jobs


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
