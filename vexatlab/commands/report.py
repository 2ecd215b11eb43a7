"""``vexatlab report DIR [--reference-data DIR]``: rebuild the tables, figures and
``report.html`` of a study directory from the files on disk."""

from __future__ import annotations

from pathlib import Path

import click


@click.command(name="report")
@click.argument(
    "study_dir", type=click.Path(exists=True, file_okay=False, dir_okay=True, path_type=Path)
)
@click.option(
    "--reference-data",
    "reference_data",
    type=click.Path(exists=True, file_okay=False, dir_okay=True, path_type=Path),
    default=None,
    help="Reference-data root (or its kirsch1994/ folder): overlay Kirsch's digitised figures.",
)
def command(study_dir: Path, reference_data: Path | None) -> None:
    """(Re)build summary.csv, Tables 4/5, paper_comparison.csv, the figures and report.html
    of STUDY_DIR (a `vexatlab study kirsch1994` output directory) from its trials.csv."""
    from reports.html import build_report

    try:
        path = build_report(study_dir, reference_data_dir=reference_data)
    except (FileNotFoundError, ValueError) as exc:
        raise click.ClickException(str(exc)) from exc
    click.echo(f"wrote {path}")
