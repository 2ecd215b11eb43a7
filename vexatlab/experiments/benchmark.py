"""Every chosen model on every experiment it can run, ranked (``vexatlab compare --protocol
all``): the comparison of the benchmark paper (Millard, Stutzig, Fehr & Siebert 2024, bioRxiv
2024.07.26.605117) for any set of registered models, in one folder with one report.

Parts (each resumable, each in its own folder; the Kirsch study in the folder itself):

* ``kirsch1994``: the impedance study; ranked by the mean relative error of K/F and β/F against
  Kirsch et al. (1994) (:func:`reports.comparison.rank_models`; VAF beside it);
* ``herzog-leonard-2002``: active lengthening; ranked by the force RMSE against the recordings,
  the mean of the ramp and recovery windows over the trials run;
* ``force-length`` and ``force-velocity``: ranked by the RMS deviation of the measured points
  from the model's own embedded f^L / f^V (no digitised Gordon et al. 1966 or Hill 1938 data
  are bundled: the score says how faithfully a model reproduces the curve it is built on,
  not how close that curve is to a muscle);
* ``leonard-2010``: run and reported, not ranked (its comparison is the slip-off annotations).

The overall table gives each model (and tendon) its rank in every ranked experiment it ran and
the mean of those ranks; a model an experiment cannot serve is "not applicable" there, with
the reason. ``benchmark/section.html`` (the first section of ``report.html``),
``benchmark/rankings.csv`` (one row per experiment × entry), ``benchmark/overall.csv`` and
``benchmark/benchmark.json`` (the wall time of every part) are written.
"""

from __future__ import annotations

import html
import importlib
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vexatlab._io import atomic_write_text, json_text
from vexatlab.experiments import common
from vexatlab.experiments.paper import part_options
from vexatlab.models import registry

#: experiment parts besides the Kirsch study -> module
EXPERIMENT_PARTS: dict[str, str] = {
    "herzog-leonard-2002": "vexatlab.experiments.herzog_leonard_2002",
    "force-length": "vexatlab.experiments.force_length",
    "force-velocity": "vexatlab.experiments.force_velocity",
    "leonard-2010": "vexatlab.experiments.leonard_2010",
}
#: ranked parts -> what the score is (lower is better)
SCORES: dict[str, str] = {
    "kirsch1994": "mean |relative error| of K/F and β/F against Kirsch et al. 1994 [%]",
    "herzog-leonard-2002": "force RMSE against Herzog & Leonard 2002, mean of ramp and "
    "recovery over the trials [N]",
    "force-length": "RMS deviation of the active points from the model's own f^L [fo]",
    "force-velocity": "RMS deviation of the points from the model's own f^V [fo]",
}
FOLDER = "benchmark"


def _rank(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` (experiment, tendon, entry, score ...) with ``rank`` within experiment × tendon
    (1 = lowest score; NaN scores last)."""
    out = []
    for _, g in df.groupby(["experiment", "tendon"], sort=False):
        g = g.sort_values(["score", "entry"], na_position="last", kind="mergesort").copy()
        g["rank"] = range(1, len(g) + 1)
        out.append(g)
    return pd.concat(out, ignore_index=True) if out else df.assign(rank=[])


def kirsch_scores(out_dir: Path) -> pd.DataFrame:
    """The Kirsch study's ``ranking.csv`` as score rows."""
    path = out_dir / "ranking.csv"
    if not path.is_file():
        return pd.DataFrame()
    r = pd.read_csv(path)
    return pd.DataFrame({
        "experiment": "kirsch1994", "tendon": r["tendon"], "entry": r["model"],
        "model": r["model"], "score": r["score_percent"],
        "detail": [f"K/F {k:.1f} %, β/F {b:.1f} %, VAF {v:.1f} %" for k, b, v in zip(
            r["mean_abs_rel_error_stiffness_percent"], r["mean_abs_rel_error_damping_percent"],
            r["mean_vaf_percent"], strict=True)],
    })  # fmt: skip


def experiment_scores(name: str, metrics: pd.DataFrame) -> pd.DataFrame:
    """Score rows of one experiment's ``metrics.csv`` (:data:`SCORES`); empty if unranked."""
    ok = metrics[metrics["status"] == "ok"]
    rows: list[dict[str, Any]] = []
    if name == "herzog-leonard-2002":
        for (model, tendon), g in ok.groupby(["model", "tendon"], sort=False):
            ramp, rec = float(g["rmse_ramp_N"].mean()), float(g["rmse_recovery_N"].mean())
            rows.append({"tendon": tendon, "entry": model, "model": model,
                         "score": 0.5 * (ramp + rec),
                         "detail": f"ramp {ramp:.2f} N, recovery {rec:.2f} N"})  # fmt: skip
    elif name in ("force-length", "force-velocity"):
        if name == "force-length":
            ok = ok[(ok["kind"] == "active") & (ok["on_target"].astype(str) == "True")]
        for (config, tendon), g in ok.groupby(["config", "tendon"], sort=False):
            dev = g["deviation_norm"].to_numpy(float)
            dev = dev[np.isfinite(dev)]
            rms = float(np.sqrt(np.mean(dev**2))) if dev.size else math.nan
            rows.append({"tendon": tendon, "entry": config, "model": g["model"].iloc[0],
                         "score": rms, "detail": f"{dev.size} points, max "
                         f"{np.max(np.abs(dev)) if dev.size else math.nan:.4f} fo"})  # fmt: skip
    out = pd.DataFrame(rows)
    if len(out):
        out.insert(0, "experiment", name)
    return out


def not_applicable_frame(part: str, rows: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """Not-applicable rows of a part as rank rows (no score)."""
    return pd.DataFrame([{"experiment": part, "tendon": r["tendon"], "entry": r["model"],
                          "model": r["model"], "score": math.nan, "detail": r["reason"],
                          "not_applicable": True} for r in rows])  # fmt: skip


def overall_table(rankings: pd.DataFrame, models: Sequence[str],
                  tendons: Sequence[str] = common.TENDONS) -> pd.DataFrame:  # fmt: skip
    """One row per (model, tendon): its rank in each ranked experiment ("n/a: reason" where it
    could not run), the number ranked and the mean rank (the models themselves, not their
    uncalibrated force-length/velocity configurations)."""
    rows = []
    parts = [p for p in SCORES if p in set(rankings["experiment"])]
    for model in models:
        for tendon in (t for t in registry.get(model).tendons if t in tendons):
            row: dict[str, Any] = {"model": model, "tendon": tendon,
                                   "reference": is_reference(model)}  # fmt: skip
            ranks = []
            for part in parts:
                sel = rankings[(rankings["experiment"] == part) & (rankings["entry"] == model)
                               & (rankings["tendon"] == tendon)]  # fmt: skip
                if not len(sel):
                    row[part] = ""
                elif bool(sel["not_applicable"].iloc[0]):
                    row[part] = "not applicable"
                else:
                    n = int(((rankings["experiment"] == part) & (rankings["tendon"] == tendon)
                             & ~rankings["not_applicable"]).sum())  # fmt: skip
                    row[part] = f"{int(sel['rank'].iloc[0])}/{n}"
                    ranks.append(int(sel["rank"].iloc[0]))
            row["n_ranked"] = len(ranks)
            row["mean_rank"] = float(np.mean(ranks)) if ranks else math.nan
            rows.append(row)
    df = pd.DataFrame(rows)
    # reference (known-answer) models apart from the muscle models: after them
    return df.sort_values(["tendon", "reference", "mean_rank", "model"], na_position="last",
                          kind="mergesort").reset_index(drop=True)  # fmt: skip


def is_reference(model: str) -> bool:
    """Whether a model is a reference (known-answer) model, shown apart from the muscle models
    (``Model.is_reference`` where the model declares it)."""
    return registry.get(model).is_reference


def section_html(rankings: pd.DataFrame, overall: pd.DataFrame, timings: Mapping[str, float],
                 skipped: Mapping[str, str]) -> str:  # fmt: skip
    """The report section: the overall table, then one ranking per experiment."""

    def table(df: pd.DataFrame, caption: str) -> str:
        head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(v))}</td>" for v in r) + "</tr>"
                       for r in df.itertuples(index=False))  # fmt: skip
        return (f'<table class="metrics"><caption>{html.escape(caption)}</caption>'
                f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")  # fmt: skip

    parts = ['<section class="experiment">\n<h2>Benchmark: every model on every experiment</h2>',
             "<p>Each chosen model on every experiment it can run, ranked per experiment "
             "(1 = closest; lower score is better) and overall (mean rank over the ranked "
             "experiments it ran). Force-length and force-velocity are scored against each "
             "model's own embedded curve: no digitised Gordon et al. (1966) or Hill (1938) data "
             "are bundled. Leonard et al. (2010) is run and reported, not ranked.</p>",
             table(overall, "overall ranking (rank/number ranked per experiment)")]  # fmt: skip
    for part, what in SCORES.items():
        sub = rankings[rankings["experiment"] == part]
        if len(sub):
            cols = ["tendon", "rank", "entry", "score", "detail"]
            shown = sub[cols].assign(
                rank=[
                    ("" if na else str(int(r)))
                    for r, na in zip(sub["rank"], sub["not_applicable"], strict=True)
                ]
            )
            parts.append(table(shown, f"{part}: {what}"))  # fmt: skip
    for part, why in skipped.items():
        parts.append(f"<p>{html.escape(part)}: not run ({html.escape(why)}).</p>")
    split = ", ".join(f"{p} {t:.1f} s" for p, t in timings.items())
    parts.append(f"<p>Wall time per part: {html.escape(split)}.</p>\n</section>\n")
    return "\n".join(parts)


def _cell(v: Any) -> str:
    if isinstance(v, float | np.floating):
        return "" if not np.isfinite(v) else f"{v:.4g}"
    return str(v)


def run_all(
    out_dir: Path,
    *,
    models: Sequence[str],
    tendons: Sequence[str],
    quick: bool,
    jobs: int,
    reference_data: Path | None,
    progress: bool,
    command: str,
    kirsch: Callable[[Path], dict[str, Any]],
    echo: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run every part into ``out_dir`` (:data:`EXPERIMENT_PARTS`, ``kirsch`` runs the Kirsch
    study there with ``build_report=False``), rank, write the benchmark section and build the
    one ``report.html``; returns ``benchmark.json``'s content."""
    import reports

    out_dir = Path(out_dir)
    started = time.perf_counter()
    timings: dict[str, float] = {}
    counts: dict[str, Any] = {}
    skipped: dict[str, str] = {}
    frames = []
    t0 = time.perf_counter()
    manifest = kirsch(out_dir)
    timings["kirsch1994"] = time.perf_counter() - t0
    counts["kirsch1994"] = manifest["counts"]
    frames.append(kirsch_scores(out_dir).assign(not_applicable=False))
    echo(f"compare (all): kirsch1994 {timings['kirsch1994']:.1f} s")
    for part, module in EXPERIMENT_PARTS.items():
        experiment = importlib.import_module(module)
        part_tendons = ["rigid"] if part == "leonard-2010" else list(tendons)
        options = part_options(part, quick)
        try:
            common.require_some_model(experiment, models, part_tendons, options)
        except ValueError as exc:
            skipped[part] = str(exc)
            echo(f"compare (all): {part}: {exc}")
            continue
        t0 = time.perf_counter()
        m = common.run_experiment(
            experiment, out_dir / part, models=list(models), tendons=part_tendons,
            reference_data=reference_data, jobs=jobs, progress=progress, options=options,
            command=command, simulation_tables=False,
        )  # fmt: skip
        timings[part] = time.perf_counter() - t0
        counts[part] = m["counts"]
        echo(f"compare (all): {part} {timings[part]:.1f} s")
        scores = experiment_scores(part, pd.read_csv(out_dir / part / "metrics.csv"))
        frames.append(scores.assign(not_applicable=False) if len(scores) else scores)
        if part in SCORES:
            frames.append(not_applicable_frame(part, m.get("not_applicable", [])))
    rankings = _rank(pd.concat([f for f in frames if len(f)], ignore_index=True))
    rankings["not_applicable"] = rankings["not_applicable"].astype(bool)
    rankings.loc[rankings["not_applicable"], "rank"] = np.nan
    overall = overall_table(rankings, models, tendons)
    folder = out_dir / FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    common.write_csv(rankings[["experiment", "tendon", "rank", "entry", "model", "score",
                               "detail", "not_applicable"]], folder / "rankings.csv")  # fmt: skip
    common.write_csv(overall, folder / "overall.csv")
    atomic_write_text(folder / "section.html", section_html(rankings, overall, timings, skipped))
    t0 = time.perf_counter()
    reports.build_report(out_dir, rebuild_outputs=False)
    timings["report"] = time.perf_counter() - t0
    record = {"command": command, "models": list(models), "tendons": list(tendons),
              "quick": quick, "jobs": jobs, "wall_s": time.perf_counter() - started,
              "parts_wall_s": timings, "counts": counts, "skipped": skipped,
              "files": ["report.html", f"{FOLDER}/rankings.csv", f"{FOLDER}/overall.csv",
                        f"{FOLDER}/section.html"]}  # fmt: skip
    atomic_write_text(folder / "benchmark.json", json_text(record))
    return record | {"overall": overall}
