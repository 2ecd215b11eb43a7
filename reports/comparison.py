"""Which model is closest to the cat soleus: every model's Table 4/5 cells against Kirsch et al.

Kirsch, Boskov & Rymer (1994) give, for each perturbation amplitude and bandwidth, the
stiffness and damping of the cat soleus normalised by the force (the paper's Kirsch columns,
:mod:`reports.paper_values`). A model's cell is the mean over the forces of its trials
(:func:`reports.summarise`). The ranking compares the two, cell by cell, and scores a model by
the mean of its mean relative errors of K/F and β/F; the VAF (how much of the force a
spring-damper explains) is reported beside it, not scored, because Kirsch et al. report only
its range (78-99 %). Reference models (known-answer models such as the spring-damper, whose
K and B are constants it was given) are scored the same way but listed apart, after the ranked
muscle models, with no rank: how close a constant fits Kirsch's cells says nothing about a
muscle model.
"""

from __future__ import annotations

import math
import os
from collections.abc import Collection
from pathlib import Path

import numpy as np
import pandas as pd

from reports._io import atomic_write_csv

RANKING_FILE = "ranking.csv"

RANKING_COLUMNS = (
    "tendon", "rank", "model", "model_kind", "n_cells",
    "mean_abs_rel_error_stiffness_percent", "mean_abs_rel_error_damping_percent",
    "score_percent", "mae_norm_stiffness_per_mm", "mae_norm_damping_s_per_mm",
    "mean_vaf_percent", "score_definition",
)  # fmt: skip
MUSCLE = "muscle"
REFERENCE = "reference"
#: what ``score_percent`` is (written in every row of ranking.csv and under every ranking)
SCORE_DEFINITION = (
    "score = mean of the mean |model - Kirsch| / Kirsch of K/F and of beta/F over the "
    "amplitude x bandwidth cells (%, lower is closer to the cat soleus; VAF not scored); "
    "reference models are not ranked"
)

_KEYS = ["tendon", "amplitude_mm", "bandwidth_hz"]


def rank_models(summary: pd.DataFrame, reference_models: Collection[str] = ()) -> pd.DataFrame:
    """Rank every model of ``summary`` by its distance to Kirsch et al.'s cells, per tendon.

    Parameters
    ----------
    summary : pandas.DataFrame
        ``summary.csv`` rows, including the ``model == "kirsch"`` rows.
    reference_models : collection of str, optional
        The reference (known-answer) models among them (the registry's ``is_reference``):
        scored, but listed after the muscle models without a rank.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`RANKING_COLUMNS`, one row per (tendon, model). Errors are over the
        ``n_cells`` amplitude × bandwidth cells where both the model and Kirsch et al. have a
        finite value: ``mae_*`` in the table's units (1/mm, s/mm), ``mean_abs_rel_error_*`` in
        percent of Kirsch's value; ``score_percent`` is the mean of the two relative errors and
        ``rank`` orders it within a tendon (1 = closest; models without a comparable cell last,
        with NaN score). ``model_kind`` is ``"muscle"`` or ``"reference"``; reference rows
        follow the muscle rows of their tendon with an empty ``rank`` (pandas ``Int64``).
        ``score_definition`` is :data:`SCORE_DEFINITION`.
    """
    kirsch = summary[summary["model"] == "kirsch"].set_index(_KEYS)
    rows = []
    for (tendon, model), group in summary[summary["model"] != "kirsch"].groupby(
        ["tendon", "model"], sort=True
    ):
        cells = group.set_index(_KEYS)
        ref = kirsch.reindex(cells.index)
        errors = {}
        finite = np.ones(len(cells), dtype=bool)
        for q in ("norm_stiffness_per_mm", "norm_damping_s_per_mm"):
            ours, theirs = cells[q].to_numpy(float), ref[q].to_numpy(float)
            finite &= np.isfinite(ours) & np.isfinite(theirs) & (theirs != 0)
            errors[q] = (ours, theirs)
        n = int(finite.sum())
        kind = REFERENCE if model in reference_models else MUSCLE
        row: dict[str, object] = {"tendon": tendon, "model": model, "model_kind": kind,
                                  "n_cells": n}  # fmt: skip
        for q, short in (("norm_stiffness_per_mm", "stiffness"),
                         ("norm_damping_s_per_mm", "damping")):  # fmt: skip
            ours, theirs = errors[q][0][finite], errors[q][1][finite]
            row[f"mae_{q}"] = float(np.mean(np.abs(ours - theirs))) if n else math.nan
            row[f"mean_abs_rel_error_{short}_percent"] = (
                float(100.0 * np.mean(np.abs(ours - theirs) / np.abs(theirs))) if n else math.nan
            )
        row["score_percent"] = 0.5 * (
            row["mean_abs_rel_error_stiffness_percent"] + row["mean_abs_rel_error_damping_percent"]
        )
        vaf = cells["vaf_percent"].to_numpy(float)
        row["mean_vaf_percent"] = float(np.nanmean(vaf)) if np.isfinite(vaf).any() else math.nan
        row["score_definition"] = SCORE_DEFINITION
        rows.append(row)
    out = pd.DataFrame(rows, columns=[c for c in RANKING_COLUMNS if c != "rank"])
    ranked = []
    for _, group in out.groupby("tendon", sort=True):
        for kind in (MUSCLE, REFERENCE):
            part = group[group["model_kind"] == kind].sort_values(
                ["score_percent", "model"], na_position="last", kind="mergesort"
            )
            ranks = range(1, len(part) + 1) if kind == MUSCLE else [pd.NA] * len(part)
            ranked.append(part.assign(rank=pd.array(ranks, dtype="Int64")))
    if not ranked:
        return pd.DataFrame(columns=list(RANKING_COLUMNS))
    return pd.concat(ranked, ignore_index=True)[list(RANKING_COLUMNS)]


def write_ranking(ranking: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """Write :func:`rank_models`'s table atomically as CSV (``%.10g`` floats)."""
    return atomic_write_csv(path, ranking)


def headline(ranking: pd.DataFrame, label=lambda model: model) -> list[str]:
    """One sentence per tendon: the closest muscle model and by how much; then one per
    reference model (not ranked).

    Parameters
    ----------
    ranking : pandas.DataFrame
        :func:`rank_models`'s table.
    label : callable, optional
        Model name -> the name to print.
    """
    lines = []
    kinds = ranking["model_kind"] if "model_kind" in ranking else pd.Series(MUSCLE, ranking.index)
    for tendon, group in ranking[kinds != REFERENCE].groupby("tendon", sort=True):
        best = group.iloc[0]
        if not math.isfinite(float(best["score_percent"])):
            continue
        text = (
            f"{tendon.capitalize()} tendon: {label(best['model'])} is closest to the cat soleus "
            f"(K/F off by {best['mean_abs_rel_error_stiffness_percent']:.0f} %, β/F by "
            f"{best['mean_abs_rel_error_damping_percent']:.0f} % on average over "
            f"{int(best['n_cells'])} cells; mean VAF {best['mean_vaf_percent']:.0f} %)"
        )
        if len(group) > 1 and math.isfinite(float(group.iloc[1]["score_percent"])):
            second = group.iloc[1]
            k_err = second["mean_abs_rel_error_stiffness_percent"]
            b_err = second["mean_abs_rel_error_damping_percent"]
            text += f"; next {label(second['model'])} (K/F {k_err:.0f} %, β/F {b_err:.0f} %)"
        lines.append(text + ".")
    for r in ranking[kinds == REFERENCE].itertuples(index=False):
        if math.isfinite(float(r.score_percent)):
            lines.append(
                f"{r.tendon.capitalize()} tendon: reference model {label(r.model)} (a known "
                f"answer, not ranked): K/F off by {r.mean_abs_rel_error_stiffness_percent:.0f} "
                f"%, β/F by {r.mean_abs_rel_error_damping_percent:.0f} %."
            )
    return lines


COMPARISON_FILE = "comparison.csv"
COMPARISON_TABLES_STEM = "comparison_tables"

COMPARISON_COLUMNS = (
    "model", "tendon", "fit", "amplitude_mm", "bandwidth_hz", "target_force_N",
    "nominal_force_N", "stiffness_N_per_m", "damping_Ns_per_m", "norm_stiffness_per_mm",
    "norm_damping_s_per_mm", "vaf_percent", "band_lo_hz", "band_hi_hz", "status", "error",
)  # fmt: skip


def comparison_rows(trials: pd.DataFrame) -> pd.DataFrame:
    """One row per trial (model × tendon × amplitude × bandwidth × force): K, B, K/F, β/F, VAF,
    band and status (columns :data:`COMPARISON_COLUMNS`), sorted so two calls give one CSV."""
    from reports.summary import per_trial_normalised

    out = per_trial_normalised(trials)[list(COMPARISON_COLUMNS)]
    keys = ["model", "tendon", "fit", "amplitude_mm", "bandwidth_hz", "target_force_N"]
    return out.sort_values(keys, kind="mergesort").reset_index(drop=True)


def write_comparison(
    trials: pd.DataFrame, summary: pd.DataFrame, out_dir: str | os.PathLike[str]
) -> list[Path]:
    """Write ``comparison.csv`` (per trial) and ``comparison_tables.{csv,html,tex}`` (the
    paper's Table 4/5 layout, one column block per model beside Kirsch et al., both tendons).

    Returns
    -------
    list of Path
        The four files.
    """
    from reports import paper_values as pv
    from reports import tables as tb
    from reports._io import atomic_write_text

    out = Path(out_dir)
    written = [atomic_write_csv(out / COMPARISON_FILE, comparison_rows(trials))]
    cells = [tb.table_cells(summary, tendon) for tendon in pv.TENDONS]
    stem = out / COMPARISON_TABLES_STEM
    long = pd.concat([c.drop(columns="cell") for c in cells], ignore_index=True)
    written.append(atomic_write_csv(stem.with_suffix(".csv"), long))
    html = "\n".join(
        tb.table_html(c, tb.table_caption(t)) for c, t in zip(cells, pv.TENDONS, strict=True)
    )
    written.append(
        atomic_write_text(stem.with_suffix(".html"), tb.standalone_html("Model comparison", html))
    )
    tex = "\n".join(
        tb.table_tex(c, tb.table_caption(t)) for c, t in zip(cells, pv.TENDONS, strict=True)
    )
    written.append(atomic_write_text(stem.with_suffix(".tex"), tex))
    return written
