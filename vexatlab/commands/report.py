"""``vexatlab report DIR [--reference-data DIR]``: rebuild the tables, figures and
``report.html`` of a study directory from the files on disk.

The Kirsch et al. (1994) overlays come from the reference data the study was run with (its
``manifest.json``'s ``reference_data``: the bundled data, or the folder given then) unless
``--reference-data DIR`` names another folder; the manifest then records the new source, once
the report has been rebuilt.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from vexatlab.commands._refdata import reference_data_error, reference_data_option


def _manifest(study_dir: Path) -> dict[str, Any]:
    try:
        manifest = json.loads((study_dir / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return {}  # build_report reports a missing or broken manifest
    return manifest if isinstance(manifest, dict) else {}


def _reference_models(manifest: dict[str, Any]) -> list[str] | None:
    """The known-answer models the ranking lists apart: the manifest's, or for a study
    written before manifests recorded them, every registered model with ``is_reference``."""
    if "reference_models" in manifest:
        return None  # build_report reads (and checks) the manifest's list
    from vexatlab.models import registry

    return [name for name in registry.names() if registry.get(name).is_reference]


def _recorded_folder(manifest: dict[str, Any]) -> Path | None:
    """The reference-data folder the study was run with (None: the bundled data)."""
    record = manifest.get("reference_data")
    if isinstance(record, dict) and record.get("source") == "directory" and record.get("path"):
        return Path(record["path"])
    return None


def _record_reference_data(study_dir: Path, manifest: dict[str, Any], record: dict) -> None:
    """Write ``record`` as the manifest's ``reference_data`` (and its options') if it differs.

    The figures were redrawn from that data, so the manifest must say so; its
    ``outputs_fingerprint`` is dropped, so that the next ``vexatlab study`` run into the folder
    redraws them from its own data instead of keeping these.
    """
    from vexatlab._io import atomic_write_json

    if not manifest or manifest.get("reference_data") == record:
        return
    manifest["reference_data"] = record
    if isinstance(manifest.get("options"), dict) and "reference_data" in manifest["options"]:
        manifest["options"]["reference_data"] = record.get("path")
    manifest.pop("outputs_fingerprint", None)
    atomic_write_json(study_dir / "manifest.json", manifest)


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

    if not (study_dir / "trials.csv").is_file():
        raise click.ClickException(
            f"{study_dir / 'trials.csv'}: no trials.csv (is this a study directory?)"
        )
    manifest = _manifest(study_dir)
    source = reference_data if reference_data is not None else _recorded_folder(manifest)
    try:
        kirsch = read_kirsch1994(source)
        record = reference_data_record(source)
    except ReferenceDataError as exc:
        raise reference_data_error(exc, source) from None
    from vexatlab._io import atomic_write_bytes

    # the report shows the manifest, so it records the new source first; a failed rebuild
    # restores the old manifest (it must not claim data the figures were never drawn from)
    manifest_path = study_dir / "manifest.json"
    before = manifest_path.read_bytes() if manifest_path.is_file() else None
    _record_reference_data(study_dir, manifest, record)
    try:
        path = build_report(study_dir, kirsch=kirsch,
                            reference_models=_reference_models(manifest))  # fmt: skip
    except BaseException as exc:
        if before is not None:
            atomic_write_bytes(manifest_path, before)
        if isinstance(exc, FileNotFoundError | ValueError):
            raise click.ClickException(str(exc)) from exc
        raise
    click.echo(f"wrote {path}")
