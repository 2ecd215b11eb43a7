"""``vexatlab report DIR [--reference-data DIR]``: rebuild the tables, figures and
``report.html`` of a study directory from the files on disk.

The Kirsch et al. (1994) overlays come from the bundled reference data unless
``--reference-data DIR`` names another folder; the study's ``manifest.json`` then records which
(``reference_data``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from vexatlab.commands._refdata import reference_data_error, reference_data_option


def _record_reference_data(study_dir: Path, record: dict[str, Any]) -> None:
    """Write ``record`` as the manifest's ``reference_data`` if it differs from the one there.

    The figures are redrawn from that data, so the manifest must say so; its
    ``outputs_fingerprint`` is dropped, so that the next ``vexatlab study`` run into the folder
    redraws them from its own data instead of keeping these.
    """
    from vexatlab.study import atomic_write_text

    path = study_dir / "manifest.json"
    if not path.is_file():
        return
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError:
        return  # build_report reports the broken manifest
    if not isinstance(manifest, dict) or manifest.get("reference_data") == record:
        return
    manifest["reference_data"] = record
    manifest.pop("outputs_fingerprint", None)
    atomic_write_text(path, json.dumps(manifest, indent=2, default=str))


@click.command(name="report")
@click.argument(
    "study_dir", type=click.Path(exists=True, file_okay=False, dir_okay=True, path_type=Path)
)
@reference_data_option
def command(study_dir: Path, reference_data: Path | None) -> None:
    """(Re)build summary.csv, Tables 4/5, paper_comparison.csv, the figures and report.html
    of STUDY_DIR (a `vexatlab study kirsch1994` output directory) from its trials.csv."""
    from reports.html import build_report
    from vexatlab.refdata import ReferenceDataError, reference_data_record
    from vexatlab.refdata.kirsch1994 import read_kirsch1994

    try:
        kirsch = read_kirsch1994(reference_data)
        record = reference_data_record(reference_data)
    except ReferenceDataError as exc:
        raise reference_data_error(exc, reference_data) from None
    if not (study_dir / "trials.csv").is_file():
        raise click.ClickException(
            f"{study_dir / 'trials.csv'}: no trials.csv (is this a study directory?)"
        )
    _record_reference_data(study_dir, record)
    try:
        path = build_report(study_dir, kirsch=kirsch)
    except (FileNotFoundError, ValueError) as exc:
        raise click.ClickException(str(exc)) from exc
    click.echo(f"wrote {path}")
