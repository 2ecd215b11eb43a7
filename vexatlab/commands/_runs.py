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
