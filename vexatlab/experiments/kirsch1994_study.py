"""Run the whole Kirsch 1994 study into a folder: trials, summary, tables, figures, report."""

from __future__ import annotations

import datetime as _dt
import json
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from reports.kirsch_data import KirschData
from reports.labels import MUSCLE_NOTE_KEY
from vexatlab._io import csv_text, json_text, output_lock
from vexatlab.experiments import kirsch1994 as k94
from vexatlab.models import registry
from vexatlab.provenance import versions
from vexatlab.refdata import reference_data_record
from vexatlab.refdata.kirsch1994 import read_kirsch1994
from vexatlab.simulate import warm_up
from vexatlab.study import atomic_write_text, run_trials

TRIAL_COLUMNS = [
    "trial_id",
    "model",
    "tendon",
    "fit",
    "amplitude_mm",
    "bandwidth_hz",
    "target_force_N",
    "nominal_force_N",
    "activation",
    "stiffness_N_per_m",
    "damping_Ns_per_m",
    "vaf",
    "band_lo_hz",
    "band_hi_hz",
    "initial_residual_N",
    "status",
    "error",
    "wall_s",
]

QUICK_FORCES_N = (3.5, 8.5)


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    atomic_write_text(path, csv_text(df))


def run_study(
    out_dir: Path,
    *,
    models: Sequence[str] = k94.FIT_MODELS,
    tendons: Sequence[str] | None = None,
    forces_N: Sequence[float] | None = None,
    quick: bool = False,
    jobs: int | None = None,
    seed: int = 0,
    variant: str = "reference",
    reference_data: Path | None = None,
    params_file: str | None = None,
    vexat_initialiser: str | None = None,
    progress: bool = True,
    stop_after: int | None = None,
    command: str = "",
    params_files: Mapping[str, str] | None = None,
    seeds: Sequence[int] | None = None,
    build_report: bool = True,
) -> dict[str, Any]:
    """Run (or resume) the study into ``out_dir`` and write every output; return the manifest.

    ``tendons`` (default: both; ``quick``: elastic) and ``forces_N`` are run as given.
    ``forces_N`` None runs the protocol's forces (:data:`QUICK_FORCES_N` with ``quick``, else
    :data:`~vexatlab.experiments.kirsch1994.FORCES_N`), which follow each model's muscle: the
    same fractions of its maximum isometric force as of the cat soleus's
    (:func:`~vexatlab.experiments.kirsch1994.force_scale`; 1 exactly for the presets); the
    manifest's ``protocol.forces`` lists them per model.

    Finished trials are cached in ``out_dir/cache``; rerunning with the same options computes
    only what is missing. ``stop_after`` interrupts after that many new trials (test hook).
    ``seeds`` (several waveform seeds, in place of ``seed``) runs the whole matrix once per seed:
    the tables then hold the pooled means, and ``ensemble_summary.csv`` and the
    ``paper_comparison.csv`` columns ``paper_quantile``/``within_ensemble_95`` the spread.
    The Kirsch et al. (1994) data the figures overlay are read first, from ``reference_data``
    (a folder laid out like the bundled one) or, by default, the bundled data; the manifest's
    ``reference_data`` says which (:func:`vexatlab.refdata.reference_data_record`).
    ``build_report=False`` leaves ``report.html`` to the caller (``vexatlab paper`` builds one
    report for all its parts at the end; building the study's own first cost ~1.6 s).

    Raises
    ------
    vexatlab.refdata.ReferenceDataError
        Before any trial runs, if ``reference_data`` is not a folder or a Kirsch file in it is
        missing or malformed (the message names the file).
    """
    kirsch = read_kirsch1994(reference_data)
    reference_record = reference_data_record(reference_data)
    started = time.perf_counter()
    started_utc = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if tendons is None:
        tendons = ["elastic"] if quick else list(k94.TENDONS)
    scale_forces = forces_N is None
    if forces_N is None:
        forces_N = QUICK_FORCES_N if quick else k94.FORCES_N
    jobs = jobs or os.cpu_count() or 1
    seed_list = [int(seed)] if seeds is None else [int(s) for s in seeds]
    if not seed_list or len(set(seed_list)) != len(seed_list):
        raise ValueError(f"seeds = {list(seed_list)!r}; allowed distinct integers >= 0")
    specs = [
        spec
        for one_seed in seed_list
        for spec in k94.trial_specs(
            models=models,
            tendons=tendons,
            forces_N=forces_N,
            seed=one_seed,
            variant=variant,
            params_file=params_file,
            vexat_initialiser=vexat_initialiser,
            params_files=params_files,
            scale_forces=scale_forces,
        )
    ]
    with output_lock(out_dir):
        rows, counts = run_trials(
            specs,
            k94.run_trial,
            out_dir,
            jobs=jobs,
            progress=progress,
            label="kirsch1994",
            stop_after=stop_after,
            warm_up=lambda: (warm_up(), k94.preload(specs)),
        )
        return write_outputs(
            out_dir,
            rows,
            counts,
            options={
                "models": list(models),
                "tendons": list(tendons),
                "forces_N": [float(f) for f in forces_N],
                "forces_follow_the_muscle": scale_forces,
                "quick": quick,
                "jobs": jobs,
                "seed": seed_list[0],
                "variant": variant,
                "reference_data": reference_record.get("path", reference_record["source"]),
                "params_file": params_file,
                "vexat_initialiser": vexat_initialiser
                or k94.VARIANT_SETTINGS[variant]["vexat_initialiser"],
            }
            | ({"params_files": dict(params_files)} if params_files else {})
            | ({"seeds": seed_list} if len(seed_list) > 1 else {}),
            kirsch=kirsch,
            reference_record=reference_record,
            started=started,
            started_utc=started_utc,
            command=command,
            build_report=build_report,
        )


def write_outputs(
    out_dir: Path,
    rows: list[dict[str, Any]],
    counts: dict[str, int],
    *,
    options: dict[str, Any],
    kirsch: KirschData,
    reference_record: dict[str, Any],
    started: float,
    started_utc: str,
    command: str,
    build_report: bool = True,
) -> dict[str, Any]:
    """Write waveforms, trials, summary, tables, figures, report and manifest from trial rows.

    ``kirsch`` is the parsed Kirsch et al. (1994) data the figures overlay and
    ``reference_record`` its provenance (written to the manifest as ``reference_data``).
    ``build_report=False``: no ``report.html`` (the caller builds it; the manifest still lists
    it, so outputs are only reused where it exists).
    """
    import reports

    trials = pd.DataFrame(rows)
    for col in TRIAL_COLUMNS:
        if col not in trials:
            trials[col] = float("nan") if col not in ("status", "error") else ""
    ensemble = len(options.get("seeds", [])) > 1
    # one seed: the schema's columns exactly (byte-stable); an ensemble adds each trial's seed
    trials = trials[[*TRIAL_COLUMNS[:1], "seed", *TRIAL_COLUMNS[1:]] if ensemble else TRIAL_COLUMNS]
    trials["error"] = trials["error"].fillna("")
    trials_csv = trials.to_csv(index=False, float_format="%.10g", lineterminator="\n")
    atomic_write_text(out_dir / "trials.csv", trials_csv)
    fingerprint = _fingerprint(trials, options, reference_record)
    previous = _previous_manifest(out_dir)
    if previous.get("outputs_fingerprint") == fingerprint and all(
        (out_dir / f).exists() for f in previous.get("files", ["-"])
    ):
        # nothing changed since the outputs were written: keep them, refresh the manifest only
        previous.update(
            command=command,
            counts=counts,
            wall_s=time.perf_counter() - started,
            started_utc=started_utc,
            finished_utc=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            outputs_reused=True,
        )
        atomic_write_text(out_dir / "manifest.json", json_text(previous))
        return previous

    wave_set = k94.waveforms(int(options["seed"]), options["variant"])
    _write_csv(wave_set.to_dataframe(), out_dir / "waveforms.csv")

    summary = reports.summarise(trials)
    _write_csv(summary, out_dir / "summary.csv")

    manifest: dict[str, Any] = {
        "command": command,
        "study": "kirsch1994",
        "options": options,
        "variant": options["variant"],
        "variant_settings": k94.VARIANT_SETTINGS[options["variant"]],
        "seed": options["seed"],
        "waveform_settings": {k: v for k, v in wave_set.settings.items() if k != "versions"},
        "presets": {
            m: (
                "cat_soleus(tendon, model='hill')"
                if m == "hill"
                else f"cat_soleus(tendon, fit='fig12'|'fig3', model={m!r})"
                if m in k94.FIT_MODELS
                else f"registry.get({m!r}).default_parameters(tendon)"
            )
            for m in options["models"]
        },
        # the known-answer models the report lists apart from the ranked muscle models
        "reference_models": [m for m in options["models"] if registry.get(m).is_reference],
        "protocol": k94.protocol(options),
        "reference_data": reference_record,
        "versions": versions(),
        "counts": counts,
        "started_utc": started_utc,
        "outputs_fingerprint": fingerprint,
        "outputs_reused": False,
    }
    note = k94.muscle_note(options["models"], options.get("params_file"),
                           options.get("params_files"))  # fmt: skip
    if note:  # the tables and the report label their cat soleus comparisons with it
        manifest[MUSCLE_NOTE_KEY] = note
    # the report reads the manifest, so write a provisional one first
    manifest["wall_s"] = time.perf_counter() - started
    atomic_write_text(out_dir / "manifest.json", json_text(manifest))

    files = reports.write_study_outputs(out_dir, summary=summary, kirsch=kirsch,
                                        muscle_note=note)  # fmt: skip
    names = {Path(f).name for f in files} | {"trials.csv", "summary.csv", "waveforms.csv"}
    manifest["files"] = sorted(names | {"report.html"})
    manifest["wall_s"] = time.perf_counter() - started
    manifest["finished_utc"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    atomic_write_text(out_dir / "manifest.json", json_text(manifest))
    if build_report:
        reports.build_report(out_dir, rebuild_outputs=False)
    return manifest


def _fingerprint(
    trials: pd.DataFrame, options: dict[str, Any], reference_record: dict[str, Any]
) -> str:
    """Hash of everything the tables, figures and report are made from: the trial results
    (without their wall times, which change on every rerun of a retried trial), the options,
    the reference data, and the code that draws them (``reports``, vexatlab and the library
    versions)."""
    import hashlib

    import reports
    from vexatlab.study import code_fingerprint, source_fingerprint

    results = trials.drop(columns=["wall_s"]).to_csv(index=False, float_format="%.10g")
    opts = {k: v for k, v in options.items() if k != "jobs"}
    drawing = source_fingerprint({"reports": Path(reports.__file__).parent}, code_fingerprint())
    text = json.dumps([results, opts, reference_record, drawing], sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()


def _previous_manifest(out_dir: Path) -> dict[str, Any]:
    try:
        return json.loads((out_dir / "manifest.json").read_text())
    except (OSError, ValueError):
        return {}
