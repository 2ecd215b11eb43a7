"""``report.html`` for a Kirsch 1994 study directory (jinja2, self-contained).

The report is one HTML file with inline CSS, no scripts and no network fetches. Figures and
downloadable tables are written next to it and referenced by relative file name.

Extra sections (hook for other experiments)
-------------------------------------------
Any ``DIR/<name>/section.html`` is appended as a section titled ``<name>`` (sorted by name).
Such a fragment is plain HTML without ``<html>``/``<body>``; its relative ``src``/``href``
links are taken relative to its own folder (they are rewritten to ``<name>/...``). Callers can
also pass ``sections=[Section(title, html), ...]`` to :func:`build_report`.
"""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
import pandas as pd

from reports import comparison as rk
from reports import ensemble as ens
from reports import figures_kirsch as fk
from reports import paper_values as pv
from reports import tables as tb
from reports._io import atomic_write_text
from reports.kirsch_data import KirschData
from reports.labels import MUSCLE_NOTE_KEY, label_tables
from reports.summary import read_trials, summarise, write_summary

REPORT_FILE = "report.html"
SECTION_FILE = "section.html"
FIGURE_CAPTIONS: dict[str, str] = {
    "fig5": "Fig. 5: A, the 1.6 mm perturbation waveforms; B, their normalised amplitude "
    "spectra. Look for: flat power up to each bandwidth (15, 35, 90 Hz), then the filter's "
    "roll-off; the analysis band of every trial ends near its bandwidth.",
    "fig6": "Fig. 6: frequency response of the elastic-tendon models (Fig.-3 fits, 1.6 mm, 5 N); "
    "dashed grey: Kirsch et al. Fig. 3; dotted: each model's fitted K-B response. Look for: "
    "a gain that rises with frequency and a phase between 0 and 90 degrees, as in the cat; how "
    "well the dotted spring-damper follows the model (the VAF).",
    "fig16": "Fig. 16: frequency response of the rigid-tendon models (as Fig. 6). Look for: the "
    "same shapes without the tendon's series compliance.",
    "fig7": "Fig. 7: stiffness K and damping B vs force at 0.8 mm, 35 Hz; grey: Kirsch et al. "
    "Fig. 12 (soleus circles, medial gastrocnemius squares). Look for: which model's points "
    "lie on the grey band, and whether K and B grow with force as the cat's do.",
    "fig8": "Fig. 8: force-normalised stiffness, damping and VAF of every waveform (bars: mean "
    "over the forces, whiskers: min-max), Kirsch et al. beside the models. Look for: bars near "
    "Kirsch's, and a VAF above 78 % (Kirsch's lowest) where a spring-damper describes the model.",
}
#: what Figs 7/8 add for a seed ensemble ({n}: the number of seeds)
ENSEMBLE_CAPTIONS: dict[str, str] = {
    "fig7": " Seed ensemble: points are the means over {n} waveform seeds at each force, the "
    "shaded band each model's 2.5-97.5 % range over the seeds.",
    "fig8": " Seed ensemble: bars are the means over {n} waveform seeds and the forces; the "
    "model whiskers are the 2.5-97.5 % range over the seeds of the per-seed cell (Kirsch: "
    "min-max).",
}
#: figures shown beside the answer on the report's first screen
HEADLINE_FIGURES = ("fig7", "fig8")
FAILED_COLUMNS: list[str] = [
    "trial_id", "model", "tendon", "fit", "amplitude_mm", "bandwidth_hz", "target_force_N",
    "status", "error",
]  # fmt: skip
COMPARISON_FILE = "paper_comparison.csv"
TABLE_FILES: list[str] = [
    f"{stem}.{ext}" for stem in tb.TABLE_STEM.values() for ext in ("csv", "html", "tex")
]
#: manifest keys shown in their own report sections (the rest is listed under "Protocol").
NOT_PROTOCOL = frozenset({"options", "presets", "versions", "counts", "files", "command",
                          "reference_models"})  # fmt: skip
_LINK = re.compile(r"""(?P<attr>\b(?:src|href))=(?P<q>["'])(?P<url>[^"']*)(?P=q)""", re.I)


@dataclass(frozen=True)
class Section:
    """An extra report section: a title and an HTML fragment (inserted as is)."""

    title: str
    html: str


def _rebase_links(fragment: str, folder: str) -> str:
    """Prefix relative ``src``/``href`` URLs of ``fragment`` with ``folder/``."""

    def fix(m: re.Match[str]) -> str:
        url = m["url"]
        if not url or re.match(r"^([a-z][a-z0-9+.-]*:|/|#)", url, re.I):
            return m.group(0)
        return f"{m['attr']}={m['q']}{folder}/{url}{m['q']}"

    return _LINK.sub(fix, fragment)


def discover_sections(study_dir: str | os.PathLike[str]) -> list[Section]:
    """The ``DIR/*/section.html`` fragments, sorted by folder name (links rebased)."""
    out = []
    for path in sorted(Path(study_dir).glob(f"*/{SECTION_FILE}")):
        folder = path.parent.name
        out.append(Section(folder, _rebase_links(path.read_text(encoding="utf-8"), folder)))
    return out


def _fmt(value: Any, spec: str = "%.4g") -> str:
    """``spec % value`` for a real number ("" for NaN/None), ``str(value)`` otherwise."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return "" if math.isnan(value) else spec % value
    return "" if value is None else str(value)


def _flat(mapping: dict[str, Any], prefix: str = "") -> list[tuple[str, str]]:
    """``(dotted.key, JSON value)`` pairs of a nested mapping, sorted by key."""
    rows: list[tuple[str, str]] = []
    for key in sorted(mapping):
        value = mapping[key]
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            rows.extend(_flat(value, f"{name}."))
        else:
            rows.append((name, json.dumps(value, sort_keys=True, default=str)))
    return rows


def _read_manifest(study: Path) -> dict[str, Any]:
    path = study / "manifest.json"
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from exc
    return data if isinstance(data, dict) else {}


RANKING_TABLE_COLUMNS = ("tendon", "rank", "model", "cells", "K/F error %", "β/F error %",
                         "score %", "mean VAF %")  # fmt: skip


def _reference_models(manifest: dict[str, Any]) -> list[str]:
    """The manifest's ``reference_models`` (the study's known-answer models), or none."""
    names = manifest.get("reference_models") or []
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ValueError(f"manifest.json: reference_models = {names!r}; expected a list of names")
    return names


def _ranking_rows(ranking: pd.DataFrame) -> list[list[str]]:
    """The ranking table of the report: muscle models by rank, then the reference models
    (rank "-", not ranked)."""
    rows = []
    for r in ranking.itertuples(index=False):
        reference = r.model_kind == rk.REFERENCE
        rows.append([
            r.tendon, "\u2013" if reference else str(r.rank),
            fk.model_label(r.model) + (" (reference, not ranked)" if reference else ""),
            str(r.n_cells), _fmt(r.mean_abs_rel_error_stiffness_percent, "%.1f"),
            _fmt(r.mean_abs_rel_error_damping_percent, "%.1f"), _fmt(r.score_percent, "%.1f"),
            _fmt(r.mean_vaf_percent, "%.1f"),
        ])  # fmt: skip
    return rows


def _comparison_context(comparison: pd.DataFrame) -> dict[str, Any]:
    columns = [
        "table", "model", "block", "amplitude_mm", "bandwidth_hz", "paper", "ours", "abs_diff",
        "rel_diff_%", "tolerance", "within",
    ]  # fmt: skip
    rows = []
    for r in comparison.itertuples(index=False):
        rows.append(
            {
                "within": bool(r.within_tolerance),
                "cells": [
                    r.table, tb.COLUMN_TITLE[r.model], r.block, f"{r.amplitude_mm:g}",
                    f"{r.bandwidth_hz:g}", r.paper_text, r.ours_text, _fmt(r.abs_diff),
                    _fmt(100.0 * r.rel_diff, "%.1f"), r.tolerance,
                    "yes" if r.within_tolerance else "NO",
                ],
            }
        )  # fmt: skip
    by_model = []
    for (table, model), group in comparison.groupby(["table", "model"], sort=True):
        out = group[~group["within_tolerance"]].copy()
        out["_miss"] = out["rel_diff"].fillna(math.inf)
        worst = out.sort_values("_miss", ascending=False, kind="mergesort").head(3)
        ran = bool(np.isfinite(group["ours_value"].to_numpy(float)).any())
        by_model.append({
            "table": table,
            "model": fk.model_label(model),
            "within": int(group["within_tolerance"].sum()),
            "total": len(group),
            "worst": "; ".join(
                f"{w.block} {w.amplitude_mm:g} mm/{w.bandwidth_hz:g} Hz: {w.ours_text} vs "
                f"{w.paper_text}" for w in worst.itertuples(index=False)
            ) if ran else "not run in this study",
        })  # fmt: skip
    return {
        "comparison_by_model": by_model,
        "comparison_columns": columns,
        "comparison_rows": rows,
        "comparison_within": int(comparison["within_tolerance"].sum()),
        "comparison_total": len(comparison),
    }


def _ensemble_context(placed: pd.DataFrame | None, seeds: int | None) -> dict[str, Any] | None:
    """The paper's cells against the seed ensemble (:func:`reports.ensemble.paper_in_ensemble`):
    the totals, the count per block and the cells outside; None for a one-seed study."""
    if placed is None:
        return None
    by_block = ens.agreement_by_block(placed)
    total = by_block.iloc[-1]
    blocks = [
        [str(r.table), r.tendon, r.block, fk.model_label(r.model),
         f"{r.n_inside} / {r.n_comparable}", str(r.n_not_comparable)]
        for r in by_block.iloc[:-1].itertuples(index=False)
    ]  # fmt: skip
    outside = [
        [str(r.table), fk.model_label(r.model), r.block, f"{r.amplitude_mm:g}",
         f"{r.bandwidth_hz:g}", r.paper_text, _fmt(r.ensemble_q025), _fmt(r.ensemble_q975),
         f"{_fmt(r.ensemble_lo_widened)} \u2013 {_fmt(r.ensemble_hi_widened)}"]
        for r in ens.cells_outside(placed).itertuples(index=False)
    ]  # fmt: skip
    return {
        "seeds": seeds, "inside": int(total["n_inside"]), "comparable": int(total["n_comparable"]),
        "not_comparable": int(total["n_not_comparable"]), "total": int(total["n_cells"]),
        "block_columns": ["table", "tendon", "block", "model", "inside / comparable",
                          "not comparable"],
        "blocks": blocks,
        "outside_columns": ["table", "model", "block", "amplitude_mm", "bandwidth_hz", "paper",
                            "q2.5 %", "q97.5 %", "widened interval"],
        "outside": outside,
        "by_block_file": ens.BY_BLOCK_FILE, "outside_file": ens.OUTSIDE_FILE,
    }  # fmt: skip


def _timing_rows(trials: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    columns = ["tendon", "model", "fit", "n_trials", "total_wall_s", "mean_wall_s", "max_wall_s"]
    rows = []
    for (tendon, model, fit), g in trials.groupby(["tendon", "model", "fit"], sort=True):
        wall = g["wall_s"].astype(float)
        rows.append(
            [tendon, model, fit, str(len(g)), _fmt(wall.sum(), "%.1f"),
             _fmt(wall.mean(), "%.2f"), _fmt(wall.max(), "%.2f")]
        )  # fmt: skip
    return columns, rows


def _version() -> str:
    try:
        return importlib.metadata.version("vexatlab")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        return "unknown"


def write_study_outputs(
    study_dir: str | os.PathLike[str],
    summary: pd.DataFrame | None = None,
    kirsch: KirschData | None = None,
    trials: pd.DataFrame | None = None,
    reference_models: Sequence[str] | None = None,
    muscle_note: str = "",
) -> list[Path]:
    """Write Tables 4/5, ``paper_comparison.csv`` and the figures of a study directory.

    Parameters
    ----------
    study_dir : path-like
        The study directory (outputs are written into it).
    summary : pandas.DataFrame, optional
        ``summary.csv`` contents; default :func:`reports.summarise` of ``trials``.
    kirsch : KirschData, optional
        Kirsch et al. (1994) digitised data for the figure overlays, parsed by the caller
        (None: no overlay).
    trials : pandas.DataFrame, optional
        ``trials.csv`` contents; default read from ``study_dir/trials.csv``.
    reference_models : sequence of str, optional
        The reference (known-answer) models, listed apart from the ranking
        (:func:`reports.comparison.rank_models`); default the manifest's
        ``reference_models`` (none if it has no such entry).
    muscle_note : str, optional
        Non-empty when the study's muscle is not the cat soleus: the tables laid beside the
        cat soleus data and the paper end with it (:func:`reports.labels.label_tables`).

    Returns
    -------
    list of Path
        Every file written (tables first, then figures). ``summary.csv`` is not written here.
    """
    study = Path(study_dir)
    if trials is None:
        trials = read_trials(study / "trials.csv")
    if summary is None:
        summary = summarise(trials)
    # a seed ensemble: the tables print mean ± SD and Figs 7/8 draw the spread over the seeds
    spread = ens.ensemble_summary(trials) if ens.is_ensemble(trials) else None
    tables = tb.write_paper_tables(summary, study, spread)
    if reference_models is None:
        reference_models = _reference_models(_read_manifest(study))
    ranking = rk.rank_models(summary, reference_models)
    tables.append(rk.write_ranking(ranking, study / rk.RANKING_FILE))
    tables.extend(rk.write_comparison(trials, summary, study))
    if spread is not None:
        tables.extend(ens.write_ensemble(trials, summary, study, spread))
    label_tables(tables, muscle_note)
    return tables + fk.write_kirsch_figures(study, summary, trials, kirsch, spread=spread)


def render_report(context: dict[str, Any]) -> str:
    """Render ``templates/report.html.j2`` with ``context`` (autoescaped)."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("reports", "templates"),
        autoescape=jinja2.select_autoescape(default=True, default_for_string=True),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    return env.get_template("report.html.j2").render(**context)


def build_report(
    study_dir: str | os.PathLike[str],
    kirsch: KirschData | None = None,
    sections: list[Section] | None = None,
    rebuild_outputs: bool = True,
    reference_models: Sequence[str] | None = None,
) -> Path:
    """Rebuild ``summary.csv``, Tables 4/5, the paper comparison, the figures and
    ``report.html`` of a study directory from ``trials.csv`` (and traces, waveforms,
    manifest) on disk.

    Parameters
    ----------
    study_dir : path-like
        A study directory (``notes/study_schema.md``); must hold ``trials.csv``.
    kirsch : KirschData, optional
        Kirsch et al. (1994) digitised data for the figure overlays, parsed by the caller
        (None: no overlay). Only used when ``rebuild_outputs`` is true.
    sections : list of Section, optional
        Extra sections appended after the discovered ``DIR/*/section.html`` ones.
    rebuild_outputs : bool, default True
        Rewrite ``summary.csv``, the tables and the figures first (:func:`write_study_outputs`).
        False: only render ``report.html`` (for a caller that has just written them).
    reference_models : sequence of str, optional
        The reference (known-answer) models, listed apart from the ranking; default the
        manifest's ``reference_models`` (none if it has no such entry).

    Returns
    -------
    Path
        ``study_dir/report.html``.

    Raises
    ------
    FileNotFoundError
        If ``study_dir/trials.csv`` does not exist.
    ValueError
        If ``trials.csv`` lacks schema columns or ``manifest.json`` is not valid JSON.
    """
    study = Path(study_dir)
    trials_path = study / "trials.csv"
    if not trials_path.is_file():
        raise FileNotFoundError(f"{trials_path}: no trials.csv (is this a study directory?)")
    trials = read_trials(trials_path)
    manifest = _read_manifest(study)
    summary = summarise(trials)
    if rebuild_outputs:
        write_summary(summary, study / "summary.csv")
        write_study_outputs(study, summary, kirsch, trials=trials,
                            reference_models=reference_models,
                            muscle_note=manifest.get(MUSCLE_NOTE_KEY, ""))  # fmt: skip
    comparison = tb.paper_comparison(summary)
    if reference_models is None:
        reference_models = _reference_models(manifest)
    ranking = rk.rank_models(summary, reference_models)
    spread = ens.ensemble_summary(trials) if ens.is_ensemble(trials) else None
    seeds = ens.n_seeds(trials) if spread is not None else None
    placed = ens.paper_in_ensemble(comparison, trials) if spread is not None else None
    failed = trials[trials["status"] != "ok"].sort_values("trial_id", kind="mergesort")
    timing_columns, timing_rows = _timing_rows(trials)
    counts = manifest.get("counts") or {
        "total": len(trials), "ok": int((trials["status"] == "ok").sum()),
        "failed": len(failed),
    }  # fmt: skip
    context = {
        "title": "Kirsch et al. (1994) impedance study",
        "study_name": study.resolve().name,
        "built_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%SZ"),
        "vexatlab_version": _version(),
        "manifest": manifest,
        "muscle_note": manifest.get(MUSCLE_NOTE_KEY, ""),
        "options": _flat(manifest.get("options") or {}),
        "protocol": _flat({k: v for k, v in manifest.items() if k not in NOT_PROTOCOL}),
        "presets": _flat(manifest.get("presets") or {}),
        "versions": _flat(manifest.get("versions") or {}),
        "tables": [
            {
                "title": tb.table_caption(tendon, seeds),
                "html": tb.table_html(tb.table_cells(summary, tendon, spread)),
            }
            for tendon in pv.TENDONS
        ],
        "table_files": [f for f in [*TABLE_FILES, "summary.csv"] if (study / f).is_file()],
        "comparison_file": (study / COMPARISON_FILE).is_file(),
        **_comparison_context(comparison),
        "ensemble_agreement": _ensemble_context(placed, seeds),
        "headline": rk.headline(ranking, label=fk.model_label),
        "ranking_columns": RANKING_TABLE_COLUMNS,
        "ranking_rows": _ranking_rows(ranking),
        "ranking_file": (study / rk.RANKING_FILE).is_file(),
        "figures": [
            {
                "file": name,
                "caption": FIGURE_CAPTIONS[key]
                + (ENSEMBLE_CAPTIONS.get(key, "").format(n=seeds) if seeds else ""),
                "headline": key in HEADLINE_FIGURES,
            }
            for key, name in fk.FIG_FILES.items()
            if (study / name).is_file()
        ],
        "failed_columns": FAILED_COLUMNS,
        "failed_rows": [[_fmt(v, "%g") for v in r] for r in failed[FAILED_COLUMNS].to_numpy()],
        "study_wall": _fmt(manifest.get("wall_s"), "%.1f s") or "unknown",
        "counts": ", ".join(f"{k} {v}" for k, v in counts.items()),
        "timing_columns": timing_columns,
        "timing_rows": timing_rows,
        "sections": discover_sections(study) + list(sections or []),
    }
    return atomic_write_text(study / REPORT_FILE, render_report(context))
