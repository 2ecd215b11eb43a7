"""Parameter sweeps: K/F, β/F and VAF of one Kirsch trial as functions of model parameters.

A sweep file (TOML) names a registered model, its tendon, a base parameter set (the model's
preset, or a parameter file), one Kirsch trial (amplitude, bandwidth, force, seed, variant) and
the parameters to vary::

    model = "vexat"
    tendon = "elastic"
    base = "preset"                      # or a parameter file, relative to this file
    [protocol]
    amplitude_mm = 1.6
    bandwidth_hz = 90.0
    force_N = 5.0
    [sample]
    method = "grid"                      # grid | random | latin-hypercube
    n = 20                               # points (random, latin-hypercube)
    seed = 0
    [sensitivity]
    relative_step = 0.05                 # one-at-a-time, around the base point; 0: none
    [parameters]
    "sarcomere.crossbridge_stiffness_norm" = {min = 30.0, max = 70.0, n = 5}
    "sarcomere.crossbridge_damping_norm" = {values = [0.2, 0.35, 0.5]}

Parameter names are the dotted field paths of the model's parameter schema
(:func:`parameter_names`); a typo is an error listing the allowed names. Every point is a trial
of the study runner (:func:`vexatlab.study.run_trials`): cached by content, resumable, and run
on a local process pool or a Dask cluster.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vexatlab.experiments import kirsch1994 as k94
from vexatlab.models import registry
from vexatlab.params.validation import LENGTH_FIELDS, check_plausible_length
from vexatlab.study import TrialResult

SAMPLE_METHODS = ("grid", "random", "latin-hypercube")
#: Most trials one sweep may hold (points plus sensitivity trials).
MAX_TRIALS = 10_000_000
RESULT_COLUMNS = (
    "kind", "point", "parameter", "stiffness_N_per_m", "damping_Ns_per_m",
    "norm_stiffness_per_mm", "norm_damping_s_per_mm", "vaf_percent", "band_lo_hz",
    "band_hi_hz", "nominal_force_N", "activation", "status", "error", "trial_id", "wall_s",
)  # fmt: skip


class SweepError(ValueError):
    """A sweep file that cannot be run (the message names the file and the field)."""


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep file (see the module docstring)."""

    source: str
    model: str
    tendon: str
    base_file: str | None
    amplitude_mm: float
    bandwidth_hz: float
    force_N: float
    seed: int
    variant: str
    method: str
    n: int
    sample_seed: int
    relative_step: float
    ranges: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: what a base file of another model or tendon gives this sweep's set, and which of its
    #: values are not used (:func:`vexatlab.experiments.kirsch1994.params_file_use`)
    notes: tuple[str, ...] = ()


def parameter_names(params: Any, prefix: str = "") -> list[str]:
    """The dotted paths of every real-valued field of a parameter set (nested dataclasses)."""
    out = []
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if dataclasses.is_dataclass(value):
            out.extend(parameter_names(value, f"{prefix}{f.name}."))
        elif isinstance(value, float):
            out.append(f"{prefix}{f.name}")
    return out


def get_value(params: Any, name: str) -> float:
    """The value of the dotted field ``name``."""
    for part in name.split("."):
        params = getattr(params, part)
    return float(params)


def apply(params: Any, overrides: Mapping[str, float]) -> Any:
    """A copy of ``params`` with the dotted fields of ``overrides`` replaced (each level is
    rebuilt, so the schema's validation runs on the new values)."""
    nested: dict[str, dict[str, float]] = {}
    direct: dict[str, Any] = {}
    for name, value in overrides.items():
        head, _, rest = name.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            direct[head] = float(value)
    for head, sub in nested.items():
        direct[head] = apply(getattr(params, head), sub)
    return dataclasses.replace(params, **direct)


def _number(source: str, where: str, value: Any, lo: float = -math.inf, lo_open: bool = False):
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    ok = ok and math.isfinite(float(value)) and (value > lo if lo_open else value >= lo)
    if not ok:
        bracket = "(" if lo_open else "["
        raise SweepError(f"{source}: {where} = {value!r}; allowed a finite number in "
                         f"{bracket}{lo:g}, inf)")  # fmt: skip
    return float(value)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file; :class:`SweepError` names the file and the field."""
    p = Path(path)
    src = str(p)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"{src}: cannot read the sweep file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{src}: not a valid TOML file: {exc}") from None
    known = {"model", "tendon", "base", "protocol", "sample", "sensitivity", "parameters"}
    if set(data) - known:
        raise SweepError(f"{src}: unknown key(s) {sorted(set(data) - known)}; allowed "
                         f"{sorted(known)}")  # fmt: skip
    model = data.get("model")
    if model not in registry.names():
        raise SweepError(f"{src}: model = {model!r}; registered models: "
                         f"{', '.join(registry.names())}")  # fmt: skip
    tendons = registry.get(model).tendons
    tendon = data.get("tendon", tendons[0])
    if tendon not in tendons:
        raise SweepError(f"{src}: tendon = {tendon!r}; model {model!r} has {', '.join(tendons)}")
    base = data.get("base", "preset")
    base_file = None
    if base != "preset":
        if not isinstance(base, str):
            raise SweepError(f"{src}: base = {base!r}; allowed \"preset\" or a parameter file")
        base_path = (p.parent / base).resolve()
        if not base_path.is_file():
            raise SweepError(f"{src}: base = {base!r}: no such file {base_path}")
        base_file = str(base_path)
        try:
            k94.check_params_file(base_file, [model])
        except ValueError as exc:
            raise SweepError(f"{src}: base: {exc}") from None
    tables = {}
    for name in ("protocol", "sample", "sensitivity", "parameters"):
        table = data.get(name, {})
        if not isinstance(table, dict):
            raise SweepError(f"{src}: {name} = {table!r} is a plain value; allowed a table "
                             f"[{name}]")  # fmt: skip
        tables[name] = table
    proto, sample, sens = tables["protocol"], tables["sample"], tables["sensitivity"]
    for name, table, allowed in (
        ("protocol", proto, {"amplitude_mm", "bandwidth_hz", "force_N", "seed", "variant"}),
        ("sample", sample, {"method", "n", "seed"}),
        ("sensitivity", sens, {"relative_step"}),
    ):
        if set(table) - allowed:
            raise SweepError(f"{src}: unknown key(s) {sorted(set(table) - allowed)} in [{name}]; "
                             f"allowed {sorted(allowed)}")  # fmt: skip
    amplitude = _number(src, "protocol.amplitude_mm", proto.get("amplitude_mm", 1.6), 0.0, True)
    try:
        check_plausible_length("perturbation_amplitude_m", amplitude, f"{src}: protocol.", "mm")
    except ValueError as exc:
        raise SweepError(str(exc).replace("perturbation_amplitude_m", "amplitude_mm")) from None
    bandwidth = _number(src, "protocol.bandwidth_hz", proto.get("bandwidth_hz", 90.0), 0.0, True)
    if not bandwidth < 0.5 * k94.FS_HZ:
        raise SweepError(f"{src}: protocol.bandwidth_hz = {bandwidth:g}; allowed below "
                         f"{0.5 * k94.FS_HZ:g} Hz")  # fmt: skip
    force = _number(src, "protocol.force_N", proto.get("force_N", 5.0), 0.0, True)
    seed = proto.get("seed", 0)
    variant = proto.get("variant", "reference")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SweepError(f"{src}: protocol.seed = {seed!r}; allowed an integer >= 0")
    if variant not in k94.VARIANTS:
        raise SweepError(f"{src}: protocol.variant = {variant!r}; allowed "
                         f"{', '.join(k94.VARIANTS)}")  # fmt: skip
    method = sample.get("method", "grid")
    if method not in SAMPLE_METHODS:
        raise SweepError(f"{src}: sample.method = {method!r}; allowed {', '.join(SAMPLE_METHODS)}")
    n = sample.get("n", 0)
    if method != "grid" and (not isinstance(n, int) or isinstance(n, bool) or n < 1):
        raise SweepError(f"{src}: sample.n = {n!r}; allowed an integer >= 1 for {method}")
    sample_seed = sample.get("seed", 0)
    if not isinstance(sample_seed, int) or isinstance(sample_seed, bool) or sample_seed < 0:
        raise SweepError(f"{src}: sample.seed = {sample_seed!r}; allowed an integer >= 0")
    step = _number(src, "sensitivity.relative_step", sens.get("relative_step", 0.05), 0.0)
    if step >= 1.0:
        raise SweepError(f"{src}: sensitivity.relative_step = {step:g}; allowed [0, 1)")
    base_params = k94.parameters(model, tendon, "fig12", base_file)
    allowed_names = parameter_names(base_params)
    ranges: dict[str, dict[str, Any]] = {}
    if not tables["parameters"]:
        raise SweepError(f"{src}: [parameters] is empty; name at least one of "
                         f"{', '.join(allowed_names)}")  # fmt: skip
    for name, rng in tables["parameters"].items():
        if name not in allowed_names:
            raise SweepError(f"{src}: [parameters] {name!r} is not a parameter of model "
                             f"{model!r}; allowed: {', '.join(allowed_names)}")  # fmt: skip
        ranges[name] = _range(src, name, rng, method)
        _check_length_range(src, name, ranges[name])
        if step > 0 and get_value(base_params, name) == 0.0:
            raise SweepError(f"{src}: [parameters] {name!r} is 0 in the base set, so a relative "
                             "step around it is undefined; set [sensitivity] relative_step = 0 "
                             "or use a base set where it is not 0")  # fmt: skip
    notes = tuple(k94.params_file_use(base_file, [model], [tendon])) if base_file else ()
    spec = SweepSpec(src, model, tendon, base_file, amplitude, bandwidth, force, int(seed),
                     variant, method, int(n), int(sample_seed), step, ranges, notes)  # fmt: skip
    total = n_trials(spec)
    if total > MAX_TRIALS:
        raise SweepError(f"{src}: {total} trials; allowed at most {MAX_TRIALS}")
    return spec


def _range(src: str, name: str, rng: Any, method: str) -> dict[str, Any]:
    where = f"[parameters] {name!r}"
    if not isinstance(rng, dict):
        raise SweepError(f"{src}: {where} = {rng!r}; allowed {{min, max, n[, scale]}} or "
                         "{values = [...]}")  # fmt: skip
    if "values" in rng:
        if set(rng) != {"values"} or not isinstance(rng["values"], list) or not rng["values"]:
            raise SweepError(f"{src}: {where}: values must be a non-empty list, alone")
        if method != "grid":
            raise SweepError(f"{src}: {where}: a values list needs sample.method = \"grid\"")
        values = [_number(src, f"{where} value", v) for v in rng["values"]]
        if len(set(values)) != len(values):
            raise SweepError(f"{src}: {where}: values {values}; allowed distinct values (a "
                             "repeated value would be the same trial twice)")  # fmt: skip
        return {"values": values}
    allowed = {"min", "max", "n", "scale"}
    if set(rng) - allowed or not {"min", "max"} <= set(rng):
        raise SweepError(f"{src}: {where}: keys {sorted(rng)}; allowed min, max, n, scale")
    lo, hi = _number(src, f"{where}.min", rng["min"]), _number(src, f"{where}.max", rng["max"])
    scale = rng.get("scale", "linear")
    if scale not in ("linear", "log") or not lo < hi or (scale == "log" and lo <= 0):
        raise SweepError(f"{src}: {where}: min {lo:g}, max {hi:g}, scale {scale!r}; allowed "
                         "min < max, scale linear or log (log: min > 0)")  # fmt: skip
    out: dict[str, Any] = {"min": lo, "max": hi, "scale": scale}
    if method == "grid":
        n = rng.get("n")
        if not isinstance(n, int) or isinstance(n, bool) or n < 2:
            raise SweepError(f"{src}: {where}.n = {n!r}; allowed an integer >= 2 (grid)")
        out["n"] = n
    return out


def _check_length_range(src: str, name: str, rng: Mapping[str, Any]) -> None:
    """:class:`SweepError` if a swept length field (:data:`~vexatlab.params.validation.
    LENGTH_FIELDS`) reaches a length no muscle can have: a schema that does not check its
    lengths on construction (De Groote, EHTM) would run it."""
    kind = LENGTH_FIELDS.get(name.rpartition(".")[2])
    if kind is None:
        return
    try:
        check_plausible_length(name, max(rng.get("values") or [rng["max"]]), f"{src}: "
                               "[parameters] ", kind=kind)  # fmt: skip
    except ValueError as exc:
        raise SweepError(str(exc)) from None


def _scaled(u: np.ndarray, rng: Mapping[str, Any]) -> np.ndarray:
    lo, hi = rng["min"], rng["max"]
    if rng["scale"] == "log":
        return np.exp(np.log(lo) + u * (np.log(hi) - np.log(lo)))
    return lo + u * (hi - lo)


def iter_points(spec: SweepSpec) -> Iterator[dict[str, float]]:
    """The sweep's points, each a {parameter: value} dict, in a reproducible order (lazily: a
    grid is never held in memory; a random or Latin-hypercube sample is one float array)."""
    names = list(spec.ranges)
    if spec.method == "grid":
        axes = []
        for name in names:
            rng = spec.ranges[name]
            axes.append(rng["values"] if "values" in rng
                        else list(_scaled(np.linspace(0.0, 1.0, rng["n"]), rng)))  # fmt: skip
        for combo in itertools.product(*axes):
            yield dict(zip(names, map(float, combo), strict=True))
        return
    if spec.method == "random":
        u = np.random.default_rng(spec.sample_seed).random((spec.n, len(names)))
    else:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(names), seed=spec.sample_seed).random(spec.n)
    cols = [_scaled(u[:, j], spec.ranges[name]) for j, name in enumerate(names)]
    for i in range(spec.n):
        yield {name: float(cols[j][i]) for j, name in enumerate(names)}


def points(spec: SweepSpec) -> list[dict[str, float]]:
    """:func:`iter_points` as a list."""
    return list(iter_points(spec))


def n_points(spec: SweepSpec) -> int:
    """The number of sweep points (without building them)."""
    if spec.method != "grid":
        return spec.n
    return math.prod(len(r["values"]) if "values" in r else r["n"] for r in spec.ranges.values())


def n_trials(spec: SweepSpec) -> int:
    """Sweep points plus sensitivity trials (the base point and two per parameter)."""
    return n_points(spec) + (1 + 2 * len(spec.ranges) if spec.relative_step > 0 else 0)


def iter_trial_specs(spec: SweepSpec) -> Iterator[dict[str, Any]]:
    """One trial specification per point, then the sensitivity trials (the base point, and
    each parameter at base × (1 ± relative_step)), lazily."""
    base_sha = k94.file_sha256(spec.base_file) if spec.base_file else None
    protocol = json.dumps(k94.protocol_settings(spec.variant), sort_keys=True)
    common = {
        "model": spec.model, "tendon": spec.tendon, "fit": "fig12",
        "amplitude_mm": spec.amplitude_mm, "bandwidth_hz": spec.bandwidth_hz,
        "target_force_N": spec.force_N, "seed": spec.seed, "variant": spec.variant,
        "params_file": spec.base_file, "params_sha256": base_sha,
        "protocol_sha256": hashlib.sha256(protocol.encode()).hexdigest(),
        "vexat_initialiser": k94.VARIANT_SETTINGS[spec.variant]["vexat_initialiser"],
    }  # fmt: skip
    for i, p in enumerate(iter_points(spec)):
        yield common | {"kind": "point", "point": i, "parameter": "", "overrides": p}
    if spec.relative_step > 0:
        base = k94.parameters(spec.model, spec.tendon, "fig12", spec.base_file)
        yield common | {"kind": "base", "point": -1, "parameter": "", "overrides": {}}
        for name in spec.ranges:
            value = get_value(base, name)
            for sign, kind in ((-1, "minus"), (1, "plus")):
                moved = {name: value * (1 + sign * spec.relative_step)}
                yield common | {"kind": kind, "point": -1, "parameter": name,
                                "overrides": moved}  # fmt: skip


def trial_specs(spec: SweepSpec) -> list[dict[str, Any]]:
    """:func:`iter_trial_specs` as a list."""
    return list(iter_trial_specs(spec))


class TrialPlan:
    """The trial specifications of a sweep as a re-iterable (each ``iter`` a fresh
    generator), so a runner can walk them twice without holding them."""

    def __init__(self, spec: SweepSpec) -> None:
        self.spec = spec

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter_trial_specs(self.spec)

    def __len__(self) -> int:
        return n_trials(self.spec)


def sweep_trial(spec: Mapping[str, Any]) -> TrialResult:
    """One sweep trial: the base set with the trial's overrides, through the Kirsch trial."""
    base = k94.parameters(spec["model"], spec["tendon"], spec["fit"], spec.get("params_file"),
                          spec.get("params_sha256"))  # fmt: skip
    params = apply(base, spec["overrides"])
    result = k94.run_trial_with(spec, params)
    force = result.row["nominal_force_N"]
    result.row["norm_stiffness_per_mm"] = result.row["stiffness_N_per_m"] / 1000.0 / force
    result.row["norm_damping_s_per_mm"] = result.row["damping_Ns_per_m"] / 1000.0 / force
    result.row["vaf_percent"] = 100.0 * result.row["vaf"]
    return result


def sensitivities(rows: Sequence[Mapping[str, Any]], step: float) -> dict[str, dict[str, float]]:
    """Normalised one-at-a-time sensitivities d ln(output) / d ln(p) at the base point, by
    central differences: (ln y+ - ln y-) / (ln(1+h) - ln(1-h)); NaN where an output is not
    positive or a trial failed."""
    by = {(r["kind"], r["parameter"]): r for r in rows if r["kind"] != "point"}
    out: dict[str, dict[str, float]] = {}
    outputs = ("stiffness_N_per_m", "damping_Ns_per_m", "vaf_percent")
    for (kind, name), plus in by.items():
        if kind != "plus":
            continue
        minus = by.get(("minus", name), {})
        out[name] = {}
        for y in outputs:
            a, b = float(plus.get(y, math.nan)), float(minus.get(y, math.nan))
            ok = a > 0 and b > 0 and plus.get("status") == "ok" and minus.get("status") == "ok"
            out[name][y] = (math.log(a) - math.log(b)) / (math.log1p(step) - math.log1p(-step)) \
                if ok else math.nan
    return out


# ---- running a sweep -----------------------------------------------------------------------------

EXECUTORS = ("local", "dask", "dask-local")
#: Trials per task and per cache file: ~4 s of work at ~0.2 core-s a trial (this machine), so
#: the scheduler's per-task cost (~1 ms) is < 0.1 %, a killed worker loses at most that much
#: work per task, and a 10^6-trial sweep is 5 * 10^4 cache files (benchmarks/bench_sweep.py,
#: docs/scaling.md).
DASK_BATCH = 20
#: Most sweep points drawn in ``sweep_outputs.png`` (every k-th point beyond that): the figure
#: of a 10^6-trial sweep must not hold every point in memory.
MAX_PLOTTED_POINTS = 10_000
#: Batches' plotted rows held as separate frames before they are merged into one: a small
#: pandas frame costs ~17 KB of objects whatever its rows, so one kept per batch made the
#: client grow with the number of batches (~0.85 KB a trial at 20 trials a batch).
PLOTTED_FRAMES = 64
#: Rows per Parquet row group of ``results.parquet`` (buffered, then written): big enough to
#: read fast, small enough (~5 MB) that the client's memory stays bounded.
PARQUET_ROW_GROUP = 20_000
#: Dask settings of the sweep's clusters (see docs/scaling.md for what each one costs): the
#: worker's statistical profiler samples the task thread every 10 ms, which a CPU-bound
#: Python/numba trial pays for in GIL hand-offs; it is off. The scheduler keeps the last
#: ``low-level-log-length`` entries of each developer log topic ("all", "scheduler", one per
#: client), and ``dask-local`` runs it in this process: at Dask's default of 1000 the client
#: grew from 390 to 501 MiB between 10^4 and 10^5 trials (batches of 100), at 50 it stays flat.
DASK_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.low-level-log-length": 50,
}


def _warm_worker() -> bool:
    from vexatlab.simulate import warm_up

    warm_up()
    return True


def _peak_rss_mib() -> float:
    """This process's peak resident memory in MiB (Linux ``ru_maxrss`` is in KiB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_sweep(
    spec_path: str | Path,
    out_dir: str | Path,
    *,
    executor: str = "local",
    jobs: int = 1,
    scheduler: str | None = None,
    workers: int = 2,
    batch_size: int = DASK_BATCH,
    keep_traces: bool = False,
    progress: bool = True,
    command: str = "",
    echo=print,
    stop_after: int | None = None,
) -> dict[str, Any]:
    """Run (or resume) a sweep into ``out_dir``: ``results.csv`` (and ``results.parquet``
    where pyarrow is installed), ``manifest.json`` and the figures.

    The client keeps no result rows: every finished batch goes to its cache file
    (``cache/batches``, :class:`vexatlab.study.BatchCache`), and the result tables are then
    assembled from those files one batch at a time, so the client's memory does not grow with
    the number of trials.

    Parameters
    ----------
    spec_path : path-like
        The sweep file (:func:`load_spec`).
    out_dir : path-like
        Output folder; its ``cache/`` holds the finished batches (a rerun computes only what
        is missing, whichever executor ran them).
    executor : {"local", "dask", "dask-local"}
        A local process pool of ``jobs`` workers; an existing Dask cluster at ``scheduler``;
        or a Dask ``LocalCluster`` of ``workers`` single-threaded worker processes.
    batch_size : int
        Trials per task and per cache file (:data:`DASK_BATCH`); a cache made with another
        keeps its own.
    keep_traces : bool, default False
        Keep every trial's time series in the cache (a large sweep would fill the disk).
    stop_after : int, optional
        Stop once this many trials were computed (a test hook, like killing the client).
    """
    import datetime as _dt
    import time

    from vexatlab._io import atomic_write_text, json_text, output_lock
    from vexatlab.provenance import versions
    from vexatlab.simulate import warm_up
    from vexatlab.study import run_batches

    if executor not in EXECUTORS:
        raise ValueError(f"executor = {executor!r}; allowed {', '.join(EXECUTORS)}")
    spec = load_spec(spec_path)
    out = Path(out_dir)
    started = time.perf_counter()
    started_utc = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    client = cluster = None
    config = contextlib.nullcontext()
    try:
        pool = None
        slots = jobs
        if executor != "local":
            try:
                import dask
                from dask.distributed import Client, LocalCluster
            except ImportError:
                raise ValueError(
                    f"--executor {executor} needs Dask: pip install \"vexatlab[dask]\" (or "
                    "pip install \"dask[distributed]\")"
                ) from None
            config = dask.config.set(DASK_CONFIG)
            config.__enter__()
            if executor == "dask":
                if not scheduler:
                    raise ValueError("--executor dask needs --scheduler tcp://HOST:PORT")
                client = Client(scheduler)
            else:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                       processes=True, dashboard_address=":0")  # fmt: skip
                client = Client(cluster)
            echo(f"sweep: Dask dashboard {client.dashboard_link}")
            client.run(_warm_worker)  # each worker compiles or loads the kernels once
            slots = max(1, sum(client.nthreads().values()))
            pool = client.get_executor()
        with output_lock(out):
            bids, counts = run_batches(
                TrialPlan(spec), sweep_trial, out / "cache", jobs=jobs, executor=pool,
                slots=slots, batch_size=batch_size, keep_arrays=keep_traces,
                progress=progress, label=f"sweep {spec.model}", warm_up=warm_up,
                stop_after=stop_after, echo=echo,
            )  # fmt: skip
            files, extra = write_results_streamed(out, bids, spec, echo)
            sens = sensitivities(extra["sensitivity_rows"], spec.relative_step) \
                if spec.relative_step > 0 else {}  # fmt: skip
            files += write_figures(extra["plotted"], spec, out, sens, extra["n_points"])
            manifest = {
                "command": command, "sweep_file": spec.source,
                "sweep_file_sha256": k94.file_sha256(spec.source),
                "spec": dataclasses.asdict(spec), "executor": executor,
                "jobs": jobs if executor == "local" else None,
                "workers": workers if executor == "dask-local" else None,
                "scheduler": scheduler, "batch_size": counts.pop("batch_size"),
                "keep_traces": keep_traces, "counts": counts,
                "sensitivity": sens, "protocol": k94.protocol_settings(spec.variant),
                "dask_config": DASK_CONFIG if pool is not None else None,
                "versions": versions(), "started_utc": started_utc,
                "finished_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                "wall_s": time.perf_counter() - started,
                "files": sorted(p.name for p in files) + ["manifest.json"],
            }  # fmt: skip
            if client is not None:  # the workers' peak memory, for benchmarks/bench_sweep.py
                manifest["worker_peak_rss_MiB"] = client.run(_peak_rss_mib)
            atomic_write_text(out / "manifest.json", json_text(manifest))
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        config.__exit__(None, None, None)
    return manifest


#: results.csv column of a swept parameter's value (its name may equal an output's, e.g. the
#: spring-damper's stiffness_N_per_m: the set's value versus the identified one)
PARAM_PREFIX = "param."


def results_table(rows: Sequence[Mapping[str, Any]], spec: SweepSpec, base: Any = None):
    """One row per trial: the swept parameters' values (``param.<name>``), then
    :data:`RESULT_COLUMNS` (``base``: the base parameter set, looked up when not given)."""
    import pandas as pd

    if base is None:
        base = k94.parameters(spec.model, spec.tendon, "fig12", spec.base_file)
    records = []
    for r in rows:
        values = {PARAM_PREFIX + name: r["overrides"].get(name, get_value(base, name))
                  for name in spec.ranges}  # fmt: skip
        records.append(values | {c: r.get(c, math.nan) for c in RESULT_COLUMNS})
    df = pd.DataFrame(records, columns=[*(PARAM_PREFIX + n for n in spec.ranges),
                                        *RESULT_COLUMNS])  # fmt: skip
    df["error"] = df["error"].fillna("").astype(str)
    df["parameter"] = df["parameter"].fillna("").astype(str)
    for c in ("kind", "status", "trial_id"):
        df[c] = df[c].astype(str)
    df["point"] = df["point"].astype("int64")
    floats = [c for c in df.columns if c not in _TEXT_COLUMNS and c != "point"]
    df[floats] = df[floats].astype(float)
    return df


_TEXT_COLUMNS = frozenset({"kind", "parameter", "status", "error", "trial_id"})


def write_results(results, out: Path, echo=print) -> list[Path]:
    """``results.csv`` and, where pyarrow is installed, ``results.parquet`` (else a note),
    from a table in memory (a small sweep; :func:`write_results_streamed` is the runner's)."""
    import io

    from vexatlab._io import atomic_write_bytes, atomic_write_text

    files = [atomic_write_text(out / "results.csv", results.to_csv(
        index=False, float_format="%.10g", lineterminator="\n"))]  # fmt: skip
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        echo(_NO_PYARROW)
        return files
    buf = io.BytesIO()
    results.to_parquet(buf, index=False)
    files.append(atomic_write_bytes(out / "results.parquet", buf.getvalue()))
    return files


_NO_PYARROW = ("note: results.parquet not written: pyarrow is not installed (pip install "
               "\"vexatlab[dask]\" or pyarrow); results.csv holds the same table")  # fmt: skip


def write_results_streamed(
    out: Path, bids: Sequence[str], spec: SweepSpec, echo=print
) -> tuple[list[Path], dict[str, Any]]:
    """Assemble ``results.csv`` and ``results.parquet`` from the cache, one batch at a time.

    Each file is written under a temporary name and renamed when complete. Returns the files
    and what the figures and the sensitivities need, bounded whatever the sweep's size: every
    k-th sweep point (at most :data:`MAX_PLOTTED_POINTS`), the sensitivity trials' rows, and
    the number of points.
    """
    import os
    import tempfile

    import pandas as pd

    from vexatlab.study import iter_batch_rows

    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pa = pq = None
        echo(_NO_PYARROW)
    base = k94.parameters(spec.model, spec.tendon, "fig12", spec.base_file)
    n_pts = n_points(spec)
    every = max(1, math.ceil(n_pts / MAX_PLOTTED_POINTS))
    plotted, sens_rows = [], []
    out.mkdir(parents=True, exist_ok=True)
    targets = [out / "results.csv"] + ([out / "results.parquet"] if pq is not None else [])
    tmps = []
    for t in targets:
        fd, name = tempfile.mkstemp(dir=out, prefix=f".{t.name}.", suffix=".tmp")
        os.close(fd)
        tmps.append(Path(name))
    writer = None
    pending: list = []  # Arrow tables of the next Parquet row group
    plot_columns = [*(PARAM_PREFIX + n for n in spec.ranges), "kind", "status",
                    "norm_stiffness_per_mm", "norm_damping_s_per_mm", "vaf_percent"]  # fmt: skip

    def flush_row_group() -> None:
        nonlocal writer
        table = pa.concat_tables(pending)
        pending.clear()
        if writer is None:
            writer = pq.ParquetWriter(tmps[1], table.schema)
        writer.write_table(table.cast(writer.schema))

    try:
        with open(tmps[0], "w", encoding="utf-8", newline="") as csv:
            for k, rows in enumerate(iter_batch_rows(out / "cache", bids)):
                df = results_table(rows, spec, base)
                csv.write(df.to_csv(index=False, header=k == 0, float_format="%.10g",
                                    lineterminator="\n"))  # fmt: skip
                if pq is not None:
                    table = pa.Table.from_pandas(df, preserve_index=False)
                    if pending and table.schema != pending[0].schema:
                        table = table.cast(pending[0].schema)
                    pending.append(table)
                    if sum(t.num_rows for t in pending) >= PARQUET_ROW_GROUP:
                        flush_row_group()
                pts = df[df["kind"] == "point"]
                plotted.append(pts.loc[pts["point"] % every == 0, plot_columns])
                if len(plotted) >= PLOTTED_FRAMES:
                    plotted[:] = [pd.concat(plotted, ignore_index=True)]
                sens_rows += [r for r in rows if r.get("kind") != "point"]
            csv.flush()
            os.fsync(csv.fileno())
        if pending:
            flush_row_group()
        if writer is not None:
            writer.close()
            writer = None
        for tmp, target in zip(tmps, targets, strict=True):
            os.chmod(tmp, 0o644)
            os.replace(tmp, target)
    finally:
        if writer is not None:
            writer.close()
        for tmp in tmps:
            tmp.unlink(missing_ok=True)
    shown = pd.concat(plotted, ignore_index=True) if plotted else \
        results_table([], spec, base)[plot_columns]  # fmt: skip
    return targets, {"plotted": shown, "sensitivity_rows": sens_rows, "n_points": n_pts}


def write_figures(
    results,
    spec: SweepSpec,
    out: Path,
    sens: Mapping[str, Mapping[str, float]] | None = None,
    n_points_total: int | None = None,
) -> list[Path]:
    """Each output against each swept parameter (the sweep points of ``results``), and the
    one-at-a-time sensitivity bars (when the sweep has them).

    Parameters
    ----------
    results : pandas.DataFrame
        :func:`results_table` rows: all of a small sweep, or every k-th point of a large one.
    sens : mapping, optional
        :func:`sensitivities`; default computed from the rows of ``results``.
    n_points_total : int, optional
        The sweep's number of points; the title says when fewer are drawn.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vexatlab._io import save_png

    outputs = (("norm_stiffness_per_mm", "K/F (1/mm)"), ("norm_damping_s_per_mm", "β/F (s/mm)"),
               ("vaf_percent", "VAF (%)"))  # fmt: skip
    pts = results[results["kind"] == "point"]
    names = list(spec.ranges)
    fig, axes = plt.subplots(len(outputs), len(names), figsize=(3.6 * len(names), 8.0),
                             squeeze=False, layout="constrained")  # fmt: skip
    for j, name in enumerate(names):
        for i, (col, label) in enumerate(outputs):
            ax = axes[i, j]
            ok = pts[pts["status"] == "ok"]
            x = PARAM_PREFIX + name
            ax.plot(ok[x], ok[col], "o", ms=4, color="tab:blue", label="sweep point")
            bad = pts[pts["status"] != "ok"]
            if len(bad):
                ax.plot(bad[x], np.zeros(len(bad)), "x", color="tab:red", label="failed")
            ax.set(xlabel=name, ylabel=label)
            if spec.ranges[name].get("scale") == "log":
                ax.set_xscale("log")
            if i == 0 and j == 0:
                ax.legend(frameon=False, fontsize=7)
    shown = ""
    if n_points_total is not None and len(pts) < n_points_total:
        shown = f" ({len(pts)} of {n_points_total} points drawn: every k-th)"
    fig.suptitle(f"Sweep of {registry.title(spec.model)} ({spec.tendon} tendon): "
                 f"{spec.amplitude_mm:g} mm, {spec.bandwidth_hz:g} Hz, {spec.force_N:g} N"
                 f"{shown}", fontsize=10)  # fmt: skip
    files = [save_png(fig, out / "sweep_outputs.png")]
    if spec.relative_step > 0:
        if sens is None:
            sens = sensitivities(results.to_dict("records"), spec.relative_step)
        fig, ax = plt.subplots(figsize=(6.4, 0.6 + 0.5 * len(names)), layout="constrained")
        y = np.arange(len(names))
        for k, (key, label, color) in enumerate((
            ("stiffness_N_per_m", "K", "tab:blue"), ("damping_Ns_per_m", "B", "tab:orange"),
            ("vaf_percent", "VAF", "tab:green"),
        )):  # fmt: skip
            ax.barh(y + (k - 1) * 0.25, [sens.get(n, {}).get(key, np.nan) for n in names],
                    height=0.25, color=color, label=label)  # fmt: skip
        ax.set_yticks(y, names)
        ax.axvline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel(f"normalised sensitivity d ln(output) / d ln(p) (±{spec.relative_step:g})")
        ax.legend(frameon=False, fontsize=7)
        files.append(save_png(fig, out / "sensitivity.png"))
    return files
