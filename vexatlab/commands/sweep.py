"""`vexatlab sweep SPEC.toml`: K/F, β/F and VAF over a grid or a sample of model parameters."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from vexatlab.commands._runs import (
    cap_processes,
    exit_if_trials_failed,
    model_file_option,
    progress_options,
    resolve_jobs,
)


@click.command(name="sweep")
@model_file_option
@click.argument("spec_file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output folder (created; a rerun computes only the missing trials).")
@click.option("--executor", type=click.Choice(["local", "dask", "dask-local"]), default="local",
              show_default=True,
              help="local: a process pool here; dask: an existing cluster (--scheduler); "
              "dask-local: a Dask LocalCluster of --workers processes.")
@click.option("--scheduler", default=None, help="Dask scheduler address, tcp://HOST:PORT.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="dask-local: worker processes [default: all cores; capped at them and at "
              "what the available memory holds].")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="local: worker processes [default: all cores; capped at them].")
@click.option("--batch-size", type=click.IntRange(min=1), default=None,
              help="Trials per task and per cache file [default: 20, ~4 s of work].")
@click.option("--keep-traces", is_flag=True,
              help="Keep every trial's time series (off: a large sweep would fill the disk).")
@click.option("--progress/--no-progress", default=True, show_default=True)
@progress_options
def command(spec_file, out_dir, executor, scheduler, workers, jobs, batch_size, keep_traces,
            progress) -> None:
    """Run the sweep of SPEC_FILE (TOML: model, base set, Kirsch trial, parameters and their
    ranges; see examples/sweep_vexat_crossbridge.toml) into --out: results.csv (and
    results.parquet), manifest.json, sweep_outputs.png and sensitivity.png."""
    from vexatlab.experiments import sweep as sw

    if executor == "dask" and not scheduler:
        raise click.BadParameter("--executor dask needs --scheduler tcp://HOST:PORT",
                                 param_hint="--scheduler")  # fmt: skip
    if executor != "dask" and scheduler:
        raise click.BadParameter("--scheduler applies to --executor dask only",
                                 param_hint="--scheduler")  # fmt: skip
    if executor != "dask-local" and workers is not None:
        raise click.BadParameter(f"--workers applies to --executor dask-local only (not "
                                 f"{executor}; local: --jobs)", param_hint="--workers")  # fmt: skip
    if executor != "local" and jobs is not None:
        raise click.BadParameter(f"--jobs applies to --executor local only (not {executor}; "
                                 "dask-local: --workers)", param_hint="--jobs")  # fmt: skip
    try:
        spec = sw.load_spec(spec_file)  # every name and range checked before any work
    except sw.SweepError as exc:
        raise click.BadParameter(str(exc), param_hint="SPEC_FILE") from None
    for line in spec.notes:  # what a base file of another tendon or model gives this sweep
        click.echo(line, err=True)
    if executor != "local":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise click.UsageError(
                f"--executor {executor} needs Dask: pip install \"vexatlab[dask]\""
            ) from None
    n = sw.n_trials(spec)
    click.echo(f"sweep: {n} trials of {spec.model} ({spec.tendon} tendon), executor {executor}",
               err=True)  # fmt: skip
    manifest = sw.run_sweep(
        spec_file, out_dir, executor=executor, scheduler=scheduler,
        jobs=resolve_jobs(jobs) if executor == "local" else 1,
        workers=cap_processes(workers, "--workers") if executor == "dask-local" else 2,
        batch_size=batch_size or sw.DASK_BATCH, keep_traces=keep_traces,
        progress=progress, command=" ".join(["vexatlab", *sys.argv[1:]]),
        echo=lambda m: click.echo(m, err=True),
    )  # fmt: skip
    c = manifest["counts"]
    for name, values in manifest["sensitivity"].items():
        click.echo(f"  d ln K / d ln {name} = {values['stiffness_N_per_m']:+.3f}, "
                   f"d ln B / d ln {name} = {values['damping_Ns_per_m']:+.3f}")  # fmt: skip
    click.echo(f"sweep: {c['total']} trials ({c['cached']} from cache, {c['computed']} "
               f"computed), {c['ok']} ok, {c['failed']} failed, {manifest['wall_s']:.1f} s -> "
               f"{out_dir}/results.csv")  # fmt: skip
    exit_if_trials_failed(c, "trials")
