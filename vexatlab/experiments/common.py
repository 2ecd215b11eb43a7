"""Shared machinery of the benchmark experiments (Herzog & Leonard 2002, Leonard et al. 2010,
classic force-length and force-velocity): input functions, the simulator adapter, and the
output pipeline (per-simulation CSVs, ``metrics.csv``, ``manifest.json``, figures and the
``section.html`` fragment of the HTML report).

Input functions follow spec experiments.md §0: a sharp length ramp (``calcRampStateSharp``,
no smoothing, velocity discontinuous) and an excitation step (``calcStepFunction``, inclusive
on both ends).

An experiment module provides (the written contract :class:`Experiment`, which every
experiment module -- the Kirsch 1994 study included -- satisfies; the one runner of their
trials is :func:`vexatlab.study.run_trials`)

* ``NAME`` (the CLI name) and ``TITLE``;
* ``trial_specs(models, tendons, **options) -> list[dict]`` (JSON-able; each with a unique
  ``name`` used for its CSV file);
* ``run_trial(spec) -> vexatlab.study.TrialResult`` (module-level; runs in worker processes);
* ``finalize(ctx: ExperimentContext) -> Finalized`` (metrics table, figures, notes);
* ``protocol(options) -> dict`` (settings written to the manifest);
* ``REQUIRES``: the capabilities a model must declare (:data:`vexatlab.models.contract.
  CAPABILITIES`); optionally ``not_applicable(model, tendon) -> str | None`` for further
  conditions and ``tendons_used(tendons, options)``; a (model, tendon) that cannot run is
  listed in ``metrics.csv``, the notes and the manifest as "not applicable: MODEL has no
  QUANTITY" (:func:`not_applicable_rows`), never dropped silently;
* optionally ``read_reference(root: Path, specs) -> object``: the experimental data it compares
  with, parsed from the reference-data folder ``root`` (:mod:`vexatlab.refdata`) before any
  trial runs, so that a missing or malformed file stops the run at once; ``finalize`` finds
  it in ``ctx.reference``.

References
----------
Millard M, Franklin DW, Herzog W (2023). A three filament mechanistic model of musculotendon
force and impedance. eLife 12:RP88344, §3.2-3.4, Appendix G and H.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import html
import io
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from vexatlab import protocols
from vexatlab._io import csv_text, json_text, output_lock
from vexatlab.models import registry
from vexatlab.models.contract import Model, NotApplicable, not_applicable_reason
from vexatlab.params import MuscleParameters
from vexatlab.provenance import versions
from vexatlab.study import TrialCache, TrialResult, atomic_write_bytes, atomic_write_text

#: The models these experiments run by default: the paper's, those on the MuscleParameters
#: schema. Any registered model may be asked for (:func:`allowed_models`); one that lacks what
#: an experiment ``REQUIRES`` is reported "not applicable" (:func:`not_applicable_rows`).
MODELS: tuple[str, ...] = tuple(
    m.name for m in registry.MODELS if issubclass(m.parameter_type, MuscleParameters)
)
NOT_APPLICABLE = "not applicable"
TENDONS: tuple[str, ...] = ("elastic", "rigid")
FIGURE_DPI = 150
#: Bumped when a change to the protocol code must invalidate cached trials.
PROTOCOL_VERSION = 1


@runtime_checkable
class Experiment(Protocol):
    """The contract of an experiment module (a module satisfies it structurally).

    ``finalize(ctx) -> Finalized`` (the benchmark experiments, through :func:`run_experiment`)
    or a study writer of its own (the Kirsch 1994 study:
    :func:`vexatlab.experiments.kirsch1994_study.write_outputs`) turns the trial rows into
    tables, figures and a report section.
    """

    NAME: str
    TITLE: str

    def trial_specs(self, *args: Any, **kwargs: Any) -> list[dict[str, Any]]:
        """The run matrix: JSON-able trial specifications (they name the cache entries)."""
        ...

    def run_trial(self, spec: Mapping[str, Any]) -> TrialResult:
        """One trial (module-level, so worker processes can run it)."""
        ...

    def protocol(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """The protocol settings written to the manifest."""
        ...


# ---- input functions (one implementation, in vexatlab.protocols) ----------------------------

ramp = protocols.ramp
StepExcitation = protocols.StepExcitation
time_grid = protocols.time_grid


# ---- parameters and simulator adapter -------------------------------------------------------


def allowed_models() -> tuple[str, ...]:
    """Every registered model (what ``--models`` accepts)."""
    return registry.names()


def can_run(requires: frozenset[str], model: str, tendon: str | None = None) -> bool:
    """Whether a registered model (with ``tendon``) has everything ``requires`` names."""
    return not_applicable_reason(registry.get(model), requires, tendon) is None


def not_applicable_rows(
    experiment: ModuleType, models: Sequence[str], tendons: Sequence[str]
) -> list[dict[str, Any]]:
    """One row per (model, tendon) that ``experiment`` cannot run, with its reason
    (``error = "not applicable: MODEL has no QUANTITY"``, ``status = "not applicable"``)."""
    requires = getattr(experiment, "REQUIRES", frozenset())
    own = getattr(experiment, "not_applicable", None)
    rows = []
    for model in models:
        for tendon in tendons:
            reason = not_applicable_reason(registry.get(model), requires, tendon)
            if reason is None and own is not None:
                reason = own(model, tendon)
            if reason is not None:
                rows.append({"name": f"{experiment.NAME}_{model}_{tendon}_not_applicable",
                             "model": model, "tendon": tendon, "status": NOT_APPLICABLE,
                             "error": f"{NOT_APPLICABLE}: {reason}"})  # fmt: skip
    return rows


def tendons_used(
    experiment: ModuleType, tendons: Sequence[str], options: Mapping[str, Any]
) -> list[str]:
    """The tendons the experiment's run matrix has for the asked ``tendons`` (its own
    ``tendons_used``, e.g. ramp-impedance's ``--quick``: elastic only; else all of them)."""
    own = getattr(experiment, "tendons_used", None)
    return list(own(list(tendons), options)) if own is not None else list(tendons)


def require_some_model(
    experiment: ModuleType, models: Sequence[str], tendons: Sequence[str],
    options: Mapping[str, Any] | None = None,
) -> None:  # fmt: skip
    """``ValueError`` naming every reason when no chosen (model, tendon) can run
    ``experiment`` (before any output is written)."""
    used = tendons_used(experiment, tendons, options or {})
    unable = not_applicable_rows(experiment, list(models), used)
    if len(unable) == len(models) * len(used):
        raise ValueError(
            f"no chosen model can run {experiment.NAME}: "
            + "; ".join(f"{r['model']} ({r['tendon']}): {r['error']}" for r in unable)
        )


def model_of(params: Any) -> Model:
    """The registered model a parameter set is for (:func:`vexatlab.models.registry.model_of`)."""
    name = registry.model_of(params)
    if name is None:
        raise ValueError(f"no registered model takes a {type(params).__name__} parameter set")
    return registry.get(name)


@functools.lru_cache(maxsize=32)
def cat_soleus(model: str, tendon: str, calibrated: bool = True, beta_a: float | None = None):
    """A model's cat soleus (its default parameters: the Fig-12 fit for the VEXAT) with the
    experiment's variations.

    Parameters
    ----------
    model : str
        A registered model.
    tendon : {"elastic", "rigid"}
    calibrated : bool
        False: the model's uncalibrated f^L / f^V (model.md §7; capability
        ``curve_calibration``).
    beta_a : float, optional
        Active titin-actin damping β_A^PEVK (f_o/(ℓ_o/s)) to impose (capability
        ``titin_actin``).

    Raises
    ------
    vexatlab.models.contract.NotApplicable
        For a variation the model does not have ("MODEL has no QUANTITY").
    """
    spec = registry.get(model)
    p = spec.default_parameters(tendon)
    if not calibrated:
        p = spec.uncalibrated(p)
    if beta_a is not None:
        if "titin_actin" not in spec.capabilities:
            raise NotApplicable(not_applicable_reason(spec, {"titin_actin"}))
        p = p.replace(titin_actin_damping_active_max=float(beta_a))
    return p


class SimulationError(RuntimeError):
    """A simulation did not produce a usable result (the message says why)."""


def simulate_arrays(
    model: str,
    params: Any,
    time_s: NDArray[np.float64],
    path_length_m: NDArray[np.float64],
    path_velocity_m_per_s: NDArray[np.float64],
    excitation: float | Callable[[float], float],
    **settings: Any,
) -> dict[str, NDArray[np.float64]]:
    """Run :func:`vexatlab.simulate.simulate` and return its table as named arrays.

    Every setting is passed to the simulator as given (an unknown one is an error).

    Returns
    -------
    dict of str to ndarray
        ``time_s`` first, then every column of ``SimulationResult.to_dataframe()``.

    Raises
    ------
    SimulationError
        If the tendon force contains NaN or inf.
    """
    from vexatlab.simulate import simulate

    result = simulate(
        model,
        params,
        np.asarray(time_s, dtype=float),
        np.asarray(path_length_m, dtype=float),
        np.asarray(path_velocity_m_per_s, dtype=float),
        excitation=excitation,
        **settings,
    )
    df = result.to_dataframe()
    arrays = registry.get(model).standard_outputs({str(c): df[c].to_numpy() for c in df.columns})
    force = np.asarray(arrays["tendon_force_N"], dtype=float)
    if force.size == 0 or not np.all(np.isfinite(force)):
        raise SimulationError("the simulated tendon force contains NaN or inf")
    numeric = {k: v.astype(float) for k, v in arrays.items() if np.issubdtype(v.dtype, np.number)}
    return {"time_s": numeric.pop("time_s")} | numeric


# ---- model configurations -----------------------------------------------------------------------


def parse_list(text: str | Sequence[str], allowed: Sequence[str], what: str) -> list[str]:
    """Split a comma-separated option and check every item against ``allowed``."""
    items = [s.strip() for s in text.split(",")] if isinstance(text, str) else list(text)
    items = [s for s in items if s]
    bad = [s for s in items if s not in allowed]
    if bad or not items:
        raise ValueError(f"{what} = {','.join(items)!r}; allowed a subset of {','.join(allowed)}")
    return list(dict.fromkeys(items))


# ---- outputs ------------------------------------------------------------------------------------


def write_csv(df: pd.DataFrame, path: Path) -> Path:
    """Write a table atomically (no index, 10 significant digits)."""
    atomic_write_text(path, csv_text(df))
    return path


def save_figure(fig: Any, path: Path) -> Path:
    """Save a matplotlib figure as PNG (150 dpi) atomically and close it.

    The figure must be laid out already (``tight_layout`` or ``layout="constrained"``, as
    every experiment figure is): ``bbox_inches="tight"`` would draw it once more only to crop
    its margins, ~40 % of the time of saving it.
    """
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=FIGURE_DPI)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def pyplot():
    """matplotlib.pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


@dataclass
class ExperimentContext:
    """What an experiment's ``finalize`` receives.

    Attributes
    ----------
    out_dir : Path
        Output folder.
    rows : list of dict
        One row per trial (spec fields + trial row + ``status``/``error``/``trial_id``).
    cache : TrialCache
        Trial cache; :meth:`arrays` loads a trial's table.
    reference_data : Path
        The reference-data folder used (the bundled one unless overridden).
    reference : object
        What the experiment's ``read_reference`` returned (None if it has none).
    options : dict
        The experiment options.
    """

    out_dir: Path
    rows: list[dict[str, Any]]
    cache: TrialCache
    reference_data: Path
    reference: Any
    options: dict[str, Any]
    _arrays: dict[str, dict[str, NDArray]] = field(default_factory=dict, repr=False)

    def arrays(self, row: Mapping[str, Any]) -> dict[str, NDArray] | None:
        """The simulation table of a trial row (None for a failed trial)."""
        tid = str(row["trial_id"])
        if tid not in self._arrays:
            data = self.cache.load_arrays(tid) if row.get("status") == "ok" else None
            if data is None:
                return None
            self._arrays[tid] = data
        return self._arrays[tid]

    def ok_rows(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r.get("status") == "ok"]


@dataclass
class Finalized:
    """What an experiment's ``finalize`` returns.

    Attributes
    ----------
    metrics : pandas.DataFrame
        One row per simulation.
    figures : list of (Path, str)
        Figure files and their captions.
    notes : list of str
        Sentences for the report section (findings, deviations from the paper).
    summary : dict
        Headline numbers written to the manifest.
    """

    metrics: pd.DataFrame
    figures: list[tuple[Path, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)


SIMULATIONS_DIR = "simulations"


def write_simulation_tables(ctx: ExperimentContext) -> list[Path]:
    """One CSV per successful simulation, ``simulations/<name>.csv`` (the simulator's table)."""
    paths = []
    for row in ctx.ok_rows():
        arrays = ctx.arrays(row)
        if not arrays:
            continue
        df = pd.DataFrame({k: v for k, v in arrays.items() if np.ndim(v) == 1})
        paths.append(write_csv(df, ctx.out_dir / SIMULATIONS_DIR / f"{row['name']}.csv"))
    return paths


def remove_simulation_tables(ctx: ExperimentContext) -> list[Path]:
    """Remove the ``simulations/<name>.csv`` of this run's trials that an earlier run wrote
    (none are written this time); returns no files."""
    folder = ctx.out_dir / SIMULATIONS_DIR
    if folder.is_dir():
        for row in ctx.rows:
            (folder / f"{row['name']}.csv").unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            folder.rmdir()  # only if nothing else is in it
    return []


def _fmt(value: Any) -> str:
    if isinstance(value, float | np.floating):
        if not np.isfinite(value):
            return ""
        return f"{value:.4g}"
    return html.escape(str(value))


def section_html(
    title: str,
    description: str,
    metrics: pd.DataFrame,
    figures: Sequence[tuple[Path, str]],
    notes: Sequence[str],
    out_dir: Path,
    metric_columns: Sequence[str] | None = None,
) -> str:
    """Plain-HTML report fragment: heading, description, notes, figures, metrics table.

    Image links are relative to ``out_dir`` (the fragment lives in that folder).
    """
    parts = [f'<section class="experiment">\n<h2>{html.escape(title)}</h2>']
    parts.append(f"<p>{html.escape(description)}</p>")
    if notes:
        parts.append("<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
    for path, caption in figures:
        rel = os.path.relpath(path, out_dir).replace(os.sep, "/")
        parts.append(
            f'<figure><img src="{html.escape(rel)}" alt="{html.escape(caption)}" '
            f'style="max-width:100%"><figcaption>{html.escape(caption)}</figcaption></figure>'
        )
    cols = [c for c in (metric_columns or metrics.columns) if c in metrics.columns]
    if len(metrics) and cols:
        head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
        body = "".join(
            "<tr>" + "".join(f"<td>{_fmt(r[c])}</td>" for c in cols) + "</tr>"
            for _, r in metrics.iterrows()
        )
        parts.append(
            '<table class="metrics"><caption>metrics.csv (selected columns)</caption>'
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
        )
    parts.append("</section>\n")
    return "\n".join(parts)


def run_experiment(
    experiment: ModuleType,
    out_dir: Path,
    *,
    models: Sequence[str] = MODELS,
    tendons: Sequence[str] = TENDONS,
    reference_data: Path | None = None,
    jobs: int = 1,
    progress: bool = True,
    options: Mapping[str, Any] | None = None,
    command: str = "",
    simulation_tables: bool = True,
) -> dict[str, Any]:
    """Run (or resume) one experiment into ``out_dir`` and write every output.

    ``simulation_tables`` False skips ``simulations/<name>.csv`` (the simulator's full table
    of every trial, ~10^7 numbers for Herzog & Leonard, whose formatting cost more than the
    experiment's figures) and removes such tables left by an earlier run in ``out_dir``, so
    that no table older than the manifest remains; the traces stay in the cache.

    Trials are cached in ``out_dir/cache``; a rerun computes only what is missing. A failing
    simulation is recorded (``status = "failed"``, ``error``) and the rest completes. The
    experimental data are read from ``reference_data`` (default: the bundled data) before any
    trial runs; the manifest's ``reference_data`` says which
    (:func:`vexatlab.refdata.reference_data_record`).

    Returns
    -------
    dict
        The manifest (also written to ``manifest.json``).

    Raises
    ------
    vexatlab.refdata.ReferenceDataError
        Before any trial runs (and before ``out_dir`` is created), if ``reference_data`` is
        not a folder or a file the experiment needs is missing or malformed.
    """
    from vexatlab.refdata import reference_data_record, reference_data_root
    from vexatlab.simulate import warm_up
    from vexatlab.study import run_trials

    started = time.perf_counter()
    started_utc = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    opts = dict(options or {})
    unknown = [m for m in models if m not in allowed_models()]
    if unknown:
        raise ValueError(f"models = {','.join(models)!r}; {', '.join(unknown)} not registered; "
                         f"allowed a subset of {','.join(allowed_models())}")  # fmt: skip
    used_tendons = tendons_used(experiment, tendons, opts)
    not_applicable = not_applicable_rows(experiment, list(models), used_tendons)
    specs = experiment.trial_specs(models=list(models), tendons=list(tendons), **opts)
    root = reference_data_root(reference_data)
    reader = getattr(experiment, "read_reference", None)
    reference = reader(root, specs) if reader is not None else None
    reference_record = reference_data_record(reference_data)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with output_lock(out_dir):
        rows, counts = run_trials(
            specs,
            experiment.run_trial,
            out_dir / "cache",
            jobs=max(1, int(jobs)),
            progress=progress,
            label=experiment.NAME,
            warm_up=warm_up,
        )
        ctx = ExperimentContext(
            out_dir=out_dir,
            rows=rows,
            cache=TrialCache(out_dir / "cache"),
            reference_data=root,
            reference=reference,
            options=opts | {"models": list(models), "tendons": list(tendons)},
        )
        files = write_simulation_tables(ctx) if simulation_tables else remove_simulation_tables(ctx)
        fin: Finalized = experiment.finalize(ctx)
        metrics = with_not_applicable(fin.metrics, not_applicable)
        fin.notes.extend(f"{r['model']} ({r['tendon']} tendon): {r['error']}"
                         for r in not_applicable)  # fmt: skip
        for col in ("status", "error"):
            if col in metrics:
                metrics[col] = metrics[col].fillna("")
        files.append(write_csv(metrics, out_dir / "metrics.csv"))
        files.extend(p for p, _ in fin.figures)
        section = section_html(
            experiment.TITLE,
            experiment.DESCRIPTION,
            metrics,
            fin.figures,
            fin.notes,
            out_dir,
            getattr(experiment, "SECTION_COLUMNS", None),
        )
        atomic_write_text(out_dir / "section.html", section)
        files.append(out_dir / "section.html")
        manifest: dict[str, Any] = {
            "command": command,
            "experiment": experiment.NAME,
            "title": experiment.TITLE,
            "options": ctx.options | {"jobs": int(jobs), "simulation_tables": simulation_tables},
            "reference_data": reference_record,
            "protocol": experiment.protocol(ctx.options),
            "protocol_version": PROTOCOL_VERSION,
            "counts": counts,
            "summary": fin.summary,
            "notes": fin.notes,
            "failed": [
                {"name": r.get("name"), "error": r.get("error")}
                for r in rows
                if r.get("status") == "failed"
            ],
            "not_applicable": [
                {"model": r["model"], "tendon": r["tendon"], "reason": r["error"]}
                for r in not_applicable
            ],
            "versions": versions(),
            "started_utc": started_utc,
            "finished_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "wall_s": time.perf_counter() - started,
            "section": "section.html",
        }
        manifest["files"] = sorted(os.path.relpath(p, out_dir) for p in files) + ["manifest.json"]
        atomic_write_text(out_dir / "manifest.json", json_text(manifest))
        return manifest


def with_not_applicable(metrics: pd.DataFrame, rows: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """``metrics`` with one row per not-applicable (model, tendon) appended (its columns kept;
    a configuration or variant column names the model)."""
    if not rows:
        return metrics.copy()
    extra = pd.DataFrame([dict(r) for r in rows])
    for col in ("config", "variant"):
        if col in metrics.columns:
            extra[col] = extra["model"]
    if "status" not in metrics.columns and len(metrics):
        # a table of results only (ramp-impedance's identified courses): each row is one
        metrics = metrics.assign(status="ok", error="")
    columns = list(metrics.columns) + [c for c in extra.columns if c not in metrics.columns]
    if metrics.empty:
        return extra.reindex(columns=columns)
    return pd.concat([metrics, extra], ignore_index=True).reindex(columns=columns)


def rows_frame(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> pd.DataFrame:
    """Rows as a table with the given leading columns (missing ones filled with NaN/"")."""
    df = pd.DataFrame(list(rows))
    for col in columns:
        if col not in df:
            df[col] = "" if col in ("status", "error") else np.nan
    rest = [c for c in df.columns if c not in columns]
    return df[list(columns) + rest]


def interp_crossing(x: NDArray, y: NDArray, level: float, rising: bool = True) -> float:
    """First x at which ``y`` crosses ``level`` in the given direction (linear interpolation);
    NaN if it never does."""
    y = np.asarray(y, dtype=float) - level
    x = np.asarray(x, dtype=float)
    if rising:
        idx = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    else:
        idx = np.nonzero((y[:-1] > 0) & (y[1:] <= 0))[0]
    if idx.size == 0:
        return float("nan")
    i = int(idx[0])
    if y[i + 1] == y[i]:
        return float(x[i + 1])
    return float(x[i] + (x[i + 1] - x[i]) * (-y[i]) / (y[i + 1] - y[i]))


# ---- musculotendon geometry (through the model: capability muscle_architecture) ------------


def fiber_geometry(params: Any, fiber_length_norm: float) -> tuple[float, float]:
    """(fiber length along the tendon ℓ^M cos α [m], cos α) of the set's model at
    ``fiber_length_norm`` ℓ_o (:meth:`Model.fiber_length_along_tendon_m`)."""
    return model_of(params).fiber_length_along_tendon_m(params, fiber_length_norm)


def tendon_length_m(params: Any, tendon_force_norm: float, elastic: bool) -> float:
    """Tendon length (m) carrying ``tendon_force_norm`` (f/f_o): the inverse tendon curve
    (elastic), or the slack length (rigid) (:meth:`Model.tendon_length_m`)."""
    return model_of(params).tendon_length_m(params, tendon_force_norm, elastic)


def isometric_path_length_m(params: Any, fiber_length_norm: float, elastic: bool) -> float:
    """Path length putting the CE at ``fiber_length_norm`` when fully active and isometric:
    ℓ^M cos α + ℓ̃^T((f^L + f^PE) cos α) ℓ_s^T (spec experiments.md (c)), with the
    uncalibrated f^L."""
    model = model_of(params)
    lat_m, cos_a = model.fiber_length_along_tendon_m(params, fiber_length_norm)
    f_norm = model.isometric_fiber_force_norm(params, fiber_length_norm)
    return lat_m + model.tendon_length_m(params, f_norm * cos_a, elastic)


def sarcomere_zero_force_lengths_norm(params: Any) -> tuple[float, float]:
    """Ends of the active force-length domain (ℓ/ℓ_o): for the Bézier-curve muscles the
    filament geometry's zero-force length and 2(L^A + L^M + z)
    (:meth:`Model.active_force_length_domain_norm`)."""
    return model_of(params).active_force_length_domain_norm(params)


#: Integrator tolerances (rtol, atol) of a model that states none for an experiment
DEFAULT_TOLERANCES = (1e-6, 1e-6)


def model_settings(model: str, tendon: str, experiment: str) -> dict[str, Any]:
    """Solver settings and Hill fibre damping of spec experiments.md per experiment: the
    model's own tolerances for the experiment (:attr:`Model.solver_tolerances`, key
    ``"EXPERIMENT/TENDON"`` then ``"EXPERIMENT"``), else :data:`DEFAULT_TOLERANCES`."""
    own = registry.get(model).solver_tolerances
    tol = own.get(f"{experiment}/{tendon}", own.get(experiment, DEFAULT_TOLERANCES))
    damping = 0.1 if experiment == "herzog-leonard-2002" else 0.01
    return {"rtol": tol[0], "atol": tol[1], "max_step_s": 1e-3, "hill_fiber_damping": damping}


def model_style(model: str, tendon: str) -> dict[str, str]:
    """Colour, line style and label of a model and tendon in the experiment figures (the
    registry order picks the colour: the first two models keep the paper's blue and red)."""
    palette = [("tab:blue", "tab:cyan"), ("tab:red", "tab:orange"), ("tab:gray", "0.6"),
               ("tab:green", "tab:olive"), ("tab:purple", "tab:pink"),
               ("tab:brown", "goldenrod")]  # fmt: skip
    names = list(registry.names())
    i = names.index(model) if model in names else len(names)
    elastic, rigid = palette[i % len(palette)]
    label = f"{registry.title(model)} {'ET' if tendon == 'elastic' else 'RT'}"
    if tendon == "elastic":
        return {"color": elastic, "ls": "-", "label": label}
    return {"color": rigid, "ls": "--", "label": label}
