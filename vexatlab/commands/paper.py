"""`vexatlab paper`: everything the paper reports, in one folder with one report."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from vexatlab.commands._refdata import reference_data_error, reference_data_option
from vexatlab.commands._runs import exit_if_trials_failed, progress_options, resolve_jobs


@click.command(name="paper")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output folder (created; a rerun resumes every part from its cache).")
@click.option("--only", default=None,
              help="Comma list of parts: kirsch1994, herzog-leonard-2002, leonard-2010, "
              "force-length, force-velocity, fit [default: all].")
@click.option("--quick", is_flag=True, help="The reduced variant of every part (smoke test).")
@reference_data_option
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: all cores; capped at them].")
@click.option("--simulation-tables", is_flag=True,
              help="Also write each experiment's simulations/<name>.csv (the simulator's table "
              "of every trial, ~190 MB; the traces stay in each part's cache either way).")
@click.option("--progress/--no-progress", default=True, show_default=True)
@progress_options
def command(out_dir, only, quick, reference_data, jobs, simulation_tables, progress) -> None:
    """The whole paper: the Kirsch study (Tables 4/5, Figs 5-8, 16), Herzog & Leonard 2002
    (Figs 9, 17, 18), Leonard et al. 2010 (Fig. 10), force-length and force-velocity (Figs 11,
    12) and the App. B fitting chain, into OUT with one report.html (each part a section)."""
    from vexatlab.experiments.paper import check_parts, run_paper
    from vexatlab.refdata import ReferenceDataError, reference_data_root

    try:
        parts = check_parts(None if only is None else
                            [p.strip() for p in only.split(",") if p.strip()])  # fmt: skip
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--only") from None
    try:
        reference_data_root(reference_data)  # a bad folder stops here, before any part runs
        record = run_paper(
            out_dir, only=parts, quick=quick, jobs=resolve_jobs(jobs),
            reference_data=reference_data, progress=progress,
            command=" ".join(["vexatlab", *sys.argv[1:]]), echo=lambda m: click.echo(m, err=True),
            simulation_tables=simulation_tables,
        )  # fmt: skip
    except ReferenceDataError as exc:
        raise reference_data_error(exc, reference_data) from None
    total = {"total": 0, "failed": 0}
    for part, rec in record["parts"].items():
        c = rec["counts"]
        total["total"] += int(c.get("total", 0))
        total["failed"] += int(c.get("failed", 0))
        detail = f", {c.get('total', 0)} trials, {c.get('failed', 0)} failed" if c else ""
        wall = f"{rec['wall_s']:.1f} s" if rec.get("wall_s") is not None else "failed"
        click.echo(f"  {part}: {wall}{detail}")
    where = f"{out_dir}/report.html" if record["report"] else str(out_dir)
    click.echo(f"paper: {len(record['parts'])} parts in {record['wall_s']:.1f} s -> {where}")
    exit_if_trials_failed(total, "trials")
