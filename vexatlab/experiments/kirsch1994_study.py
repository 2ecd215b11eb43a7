"""Run the whole Kirsch 1994 study into a folder: trials, summary, tables, figures, report."""

from __future__ import annotations

import datetime as _dt
import json
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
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

#: a fitted K (B) is reported as poorly determined when it is less than this fraction of the
#: fitted impedance magnitude ``|K + j omega B|`` at every band bin: at the lowest bin for K
#: (where K's share is largest), at the highest for B. Below it the fit hardly depends on the
#: parameter: K = |Z| cos(phase), so a phase error d_phi moves K by tan(phase) d_phi, which at
#: a share of 0.2 is 17 % per 2 degrees of phase. On the 1200 N muscle of issue 24
#: (rigid-tendon Hill, ``--quick``: shares 0.012-0.22) the fitted K at 474 N ranged from -2673
#: to 15580 N/m against the model's own linearised 3298 N/m, with VAF 0.85-0.999; 17 of its 18
#: trials are below 0.2. In the default study only the rigid-tendon Hill model's trials are
#: (89 of 92; its shares 0.001-0.40, every other model/tendon's >= 0.38, B's >= 0.47).
POORLY_DETERMINED_SHARE = 0.2
#: the columns of ``trial_diagnostics.csv`` (besides the trial identification)
DIAGNOSTIC_COLUMNS = [
    "stiffness_share",
    "damping_share",
    "stiffness_poorly_determined",
    "damping_poorly_determined",
]
TRIAL_DIAGNOSTICS_CSV = "trial_diagnostics.csv"


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    atomic_write_text(path, csv_text(df))


def impedance_shares(
    stiffness_N_per_m: Any, damping_Ns_per_m: Any, band_lo_hz: Any, band_hi_hz: Any
) -> tuple[Any, Any]:
    """How much of the fitted impedance magnitude K and B account for on the band.

    Parameters
    ----------
    stiffness_N_per_m, damping_Ns_per_m : float or array
        The fitted K and B.
    band_lo_hz, band_hi_hz : float or array
        The lowest and highest band bin.

    Returns
    -------
    stiffness_share, damping_share : float or array
        ``|K| / |K + j omega_lo B|`` (K's largest share over the band, at its lowest bin) and
        ``|omega_hi B| / |K + j omega_hi B|`` (B's, at its highest), in [0, 1]; NaN where the
        fit or the band is missing or the impedance is zero.
    """
    k = np.asarray(stiffness_N_per_m, dtype=float)
    b = np.asarray(damping_Ns_per_m, dtype=float)
    wb_lo = 2.0 * np.pi * np.asarray(band_lo_hz, dtype=float) * b
    wb_hi = 2.0 * np.pi * np.asarray(band_hi_hz, dtype=float) * b
    with np.errstate(invalid="ignore", divide="ignore"):
        k_share = np.abs(k) / np.hypot(k, wb_lo)
        b_share = np.abs(wb_hi) / np.hypot(k, wb_hi)
    return k_share, b_share


def trial_diagnostics(trials: pd.DataFrame) -> pd.DataFrame:
    """The determinacy of each trial's K and B (:func:`impedance_shares`) against
    :data:`POORLY_DETERMINED_SHARE`: the rows of ``trial_diagnostics.csv``.

    Only ``status == "ok"`` trials are judged (a failed trial has no fit: shares NaN, flags
    False). The trials' own columns are not changed (``trials.csv`` keeps its schema).
    """
    keys = [c for c in ("trial_id", "seed", "model", "tendon", "fit", "amplitude_mm",
                        "bandwidth_hz", "target_force_N", "status") if c in trials]  # fmt: skip
    out = trials[keys].copy()
    k_share, b_share = impedance_shares(trials["stiffness_N_per_m"], trials["damping_Ns_per_m"],
                                        trials["band_lo_hz"], trials["band_hi_hz"])  # fmt: skip
    ok = (trials["status"] == "ok").to_numpy()
    out["stiffness_share"] = np.where(ok, k_share, np.nan)
    out["damping_share"] = np.where(ok, b_share, np.nan)
    # NaN shares of an ok trial (a zero impedance) are poorly determined too
    out["stiffness_poorly_determined"] = ok & ~(k_share >= POORLY_DETERMINED_SHARE)
    out["damping_poorly_determined"] = ok & ~(b_share >= POORLY_DETERMINED_SHARE)
    return out


def determinacy_counts(diagnostics: pd.DataFrame) -> dict[str, Any]:
    """The manifest's ``poorly_determined`` record: per ``model/tendon``, how many ok trials
    have a poorly determined K and B, of how many, with the threshold."""
    groups: dict[str, dict[str, int]] = {}
    ok = diagnostics[diagnostics["status"] == "ok"]
    for (model, tendon), g in ok.groupby(["model", "tendon"], sort=True):
        groups[f"{model}/{tendon}"] = {
            "ok_trials": len(g),
            "stiffness": int(g["stiffness_poorly_determined"].sum()),
            "damping": int(g["damping_poorly_determined"].sum()),
        }
    return {
        "threshold_share": POORLY_DETERMINED_SHARE,
        "rule": "K poorly determined: |K| < threshold |K + j omega B| at the lowest band bin; "
        "B: |omega B| < threshold |K + j omega B| at the highest",
        "per_trial": TRIAL_DIAGNOSTICS_CSV,
        "groups": groups,
    }


def determinacy_warning(record: Mapping[str, Any] | None) -> str | None:
    """One warning line naming, per model/tendon, the trials with a poorly determined K or B
    (None when there are none). ``record`` is the manifest's ``poorly_determined``."""
    if not record:
        return None
    parts = []
    for name, g in record["groups"].items():
        bad = [f"{s} in {g[p]}" for p, s in (("stiffness", "K"), ("damping", "B")) if g[p]]
        if bad:
            parts.append(f"{name}: {' and '.join(bad)} of {g['ok_trials']} trials")
    if not parts:
        return None
    thr = 100 * record["threshold_share"]
    return (
        f"warning: poorly determined fits (counted ok): {'; '.join(parts)}; K (B) is "
        f"under {thr:g} % of the fitted |K + j omega B| at every band bin, so the band holds "
        f"little information on it and its value is unreliable (see {record['per_trial']})"
    )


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
    diagnostics = trial_diagnostics(trials)
    diagnostics_csv = diagnostics.to_csv(index=False, float_format="%.10g", lineterminator="\n")
    atomic_write_text(out_dir / TRIAL_DIAGNOSTICS_CSV, diagnostics_csv)
    determinacy = determinacy_counts(diagnostics)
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
            poorly_determined=determinacy,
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
        "poorly_determined": determinacy,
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
    names = {Path(f).name for f in files} | {
        "trials.csv",
        "summary.csv",
        "waveforms.csv",
        TRIAL_DIAGNOSTICS_CSV,
    }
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
