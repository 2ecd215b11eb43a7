"""Classic active and passive force-length experiment (Gordon et al. 1966; paper Fig. 12).

Protocol (spec experiments.md (c), ``runStandardForceLengthVelocitySimulations*.m``):

* **Active**: 20 CE lengths linearly spaced over the active force-length domain (the
  zero-force corners, cat 0.524-1.625 ℓ_o; the sample nearest 1.0 is set to 1.0). The path is
  held at ℓ^M cos α + ℓ̃^T((f^L + f^PE) cos α) ℓ_s^T; the excitation steps 0 -> 1 at 0.1 s
  (initial activation 0); t_end = 2.5 + max ℓ̃ s. At the last sample the point is (ℓ^M/ℓ_o,
  f^CE/f_o - f^PE_run(ℓ^M)), the passive force being interpolated from the passive run.
* **Passive**: one ramp at u = 0 from the path of the shortest to that of the longest length
  (tendon at slack) at 0.1 ℓ_o/s starting at 0.1 s.

Configurations: every chosen model as it is (``NAME``), and a model with the capability
``curve_calibration`` also with its uncalibrated curves (``NAME-uncalibrated``; VEXAT's
"uncalibrated" = raw f^L and f^V at 0.95 ṽ, model.md §7.2), each with the tendons it has. The
default: ``vexat``, ``vexat-uncalibrated`` and ``hill`` (fibre damping 0.01). A model needs
what :data:`REQUIRES` names; one that lacks it is listed "not applicable" with the reason.

Metrics: each point's deviation from the embedded (uncalibrated) f^L, the largest |deviation|
per configuration, and the fitted horizontal shift Δ of the points (positive = to the right,
least squares of y - f^L(x - Δ)). The paper: uncalibrated VEXAT is shifted right by 2/k̃x.

References
----------
Gordon AM, Huxley AF, Julian FJ (1966). J Physiol 184:170-192.
Millard M, Franklin DW, Herzog W (2023). eLife 12:RP88344, §3.4, Fig. 12, Eqs 30-31.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from vexatlab.experiments import common
from vexatlab.models import registry
from vexatlab.study import TrialResult

NAME = "force-length"
TITLE = "Force-length (Gordon et al. 1966; paper Fig. 12)"
DESCRIPTION = (
    "Isometric contractions at 20 lengths across the active force-length domain and one slow "
    "passive stretch (0.1 lo/s); active force = total CE force minus the passive force at the "
    "same length. The chosen models (default VEXAT with calibrated and uncalibrated curves "
    "and the Hill model), elastic and rigid tendon."
)
#: What a model must have (:data:`vexatlab.models.contract.CAPABILITIES`).
REQUIRES = frozenset({"activation", "muscle_architecture", "fiber_length", "fiber_force",
                      "force_length_curve"})  # fmt: skip
UNCALIBRATED_SUFFIX = "-uncalibrated"
N_LENGTHS = 20
QUICK_N_LENGTHS = 5
STEP_TIME_S = 0.1
HOLD_S = 2.5
OUTPUT_RATE_HZ = 100.0
PASSIVE_SPEED_LO_PER_S = 0.1
#: an isometric point counts in the deviation metrics only if its CE ends within this of the
#: target (ℓ/ℓ_o); with an elastic tendon at slack the CE of a zero-force length drifts.
ON_TARGET_TOL_NORM = 0.02
SECTION_COLUMNS = [
    "name", "config", "tendon", "kind", "fiber_length_norm", "active_force_norm",
    "fl_embedded_norm", "deviation_norm", "max_abs_deviation_norm", "fitted_shift_norm",
    "paper_shift_norm", "status",
]  # fmt: skip


def configs_for(models: Sequence[str]) -> list[tuple[str, str, bool]]:
    """(configuration, model, calibrated curves) run for the requested models: each model,
    and a model with ``curve_calibration`` also uncalibrated (``NAME-uncalibrated``)."""
    out = []
    for model in dict.fromkeys(models):
        out.append((model, model, True))
        if "curve_calibration" in registry.get(model).capabilities:
            out.append((f"{model}{UNCALIBRATED_SUFFIX}", model, False))
    return out


def target_lengths_norm(lo: float, hi: float, n: int) -> np.ndarray:
    """``n`` lengths linearly spaced on [lo, hi] with the one nearest 1.0 set to 1.0."""
    x = np.linspace(lo, hi, int(n))
    x[int(np.argmin(np.abs(x - 1.0)))] = 1.0
    return x


def trial_specs(
    *,
    models: Sequence[str] = common.MODELS,
    tendons: Sequence[str] = common.TENDONS,
    quick: bool = False,
    n_lengths: int | None = None,
    **_: Any,
) -> list[dict[str, Any]]:
    """Active (one per length) and passive trials for every configuration and tendon."""
    n = int(n_lengths or (QUICK_N_LENGTHS if quick else N_LENGTHS))
    specs = []
    for tendon in tendons:
        for config, model, calibrated in configs_for(models):
            if not common.can_run(REQUIRES, model, tendon):
                continue
            base = {
                "experiment": NAME,
                "version": common.PROTOCOL_VERSION,
                "config": config,
                "model": model,
                "calibrated": calibrated,
                "tendon": tendon,
                "n_lengths": n,
            }
            for i in range(n):
                specs.append(
                    base | {"name": f"fl_{config}_{tendon}_{i:02d}", "kind": "active", "index": i}
                )
            specs.append(base | {"name": f"fl_{config}_{tendon}_passive", "kind": "passive",
                                 "index": -1})  # fmt: skip
    return specs


def _params(spec: Mapping[str, Any]):
    return common.cat_soleus(spec["model"], spec["tendon"], bool(spec["calibrated"]))


def run_trial(spec: Mapping[str, Any]) -> TrialResult:
    """Simulate one isometric (``kind = "active"``) or passive-ramp trial."""
    p = _params(spec)
    model = registry.get(spec["model"])
    lo_m = model.optimal_fiber_length_m(p)
    fo_N = model.max_isometric_force_N(p)
    elastic = spec["tendon"] == "elastic"
    x_lo, x_hi = common.sarcomere_zero_force_lengths_norm(p)
    settings = common.model_settings(spec["model"], spec["tendon"], NAME)
    if spec["kind"] == "active":
        x = float(target_lengths_norm(x_lo, x_hi, spec["n_lengths"])[spec["index"]])
        t_end = HOLD_S + x_hi
        time_s = common.time_grid(0.0, t_end, round(OUTPUT_RATE_HZ * t_end), [STEP_TIME_S])
        path_m = np.full_like(time_s, common.isometric_path_length_m(p, x, elastic))
        arrays = common.simulate_arrays(
            spec["model"], p, time_s, path_m, np.zeros_like(time_s),
            common.StepExcitation(1.0, STEP_TIME_S), tendon=spec["tendon"], **settings,
        )  # fmt: skip
        row = {"fiber_length_target_norm": x}
    else:
        lst = model.tendon_length_m(p, 0.0, False)
        p0 = common.fiber_geometry(p, x_lo)[0] + lst
        p1 = common.fiber_geometry(p, x_hi)[0] + lst
        duration = (p1 - p0) / (PASSIVE_SPEED_LO_PER_S * lo_m)
        t_end = STEP_TIME_S + duration
        time_s = common.time_grid(0.0, t_end, round(OUTPUT_RATE_HZ * t_end) + 1, [STEP_TIME_S])
        path_m, vel = common.ramp(time_s, STEP_TIME_S, t_end, p0, p1)
        arrays = common.simulate_arrays(spec["model"], p, time_s, path_m, vel, 0.0,
                                        tendon=spec["tendon"], **settings)  # fmt: skip
        row = {"fiber_length_target_norm": float("nan")}
    row |= {
        "fiber_length_norm": float(arrays["fiber_length_m"][-1] / lo_m),
        "fiber_force_norm": float(arrays["fiber_force_N"][-1] / fo_N),
        "tendon_force_norm": float(arrays["tendon_force_N"][-1] / fo_N),
        "t_end_s": float(time_s[-1]),
    }
    return TrialResult(row=row, arrays=arrays)


def passive_curve(arrays: Mapping[str, np.ndarray], lo_m: float, fo_N: float):
    """Passive CE force (f/f_o) vs CE length (ℓ/ℓ_o) of a passive run, sorted and made
    monotone in length (the reference uses a locally monotonic interpolation)."""
    x = np.asarray(arrays["fiber_length_m"], dtype=float) / lo_m
    y = np.asarray(arrays["fiber_force_N"], dtype=float) / fo_N
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    keep = np.concatenate([[True], np.diff(x) > 0])
    return x[keep], y[keep]


def interp_extrapolate(x: float, xs: np.ndarray, ys: np.ndarray, n_end: int = 5) -> float:
    """Linear interpolation of sorted (xs, ys) at x; held at the first value below the range
    (slack fibre) and extrapolated linearly above it with the slope over the last ``n_end``
    samples (an elastic-tendon passive run does not reach the longest CE lengths of the active
    trials, nor the shortest: a slack tendon leaves the fibre near the f^PE slack length)."""
    if xs.size < 2:
        return float("nan")
    if x < xs[0]:
        return float(ys[0])
    if x > xs[-1]:
        k = min(n_end, xs.size - 1)
        slope = (ys[-1] - ys[-1 - k]) / (xs[-1] - xs[-1 - k])
        return float(ys[-1] + slope * (x - xs[-1]))
    return float(np.interp(x, xs, ys))


def fit_shift_norm(x: np.ndarray, y: np.ndarray, curve, bound: float = 0.2) -> float:
    """Horizontal shift Δ (ℓ/ℓ_o, + = right) minimising Σ (y - f(x - Δ))²."""
    from scipy.optimize import minimize_scalar

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return float("nan")
    x, y = x[ok], y[ok]
    # a Bézier curve through the simulator's compiled kernel: ~600 cost evaluations took
    # 0.6 s through the numpy cross-check implementation, 3 ms here (shifts agree to 1e-14)
    f = getattr(curve, "evaluate_compiled", curve)

    def cost(d: float) -> float:
        return float(np.sum((y - f(x - d)) ** 2))

    grid = np.linspace(-bound, bound, 81)
    d0 = grid[int(np.argmin([cost(d) for d in grid]))]
    step = grid[1] - grid[0]
    res = minimize_scalar(
        cost, bounds=(d0 - step, d0 + step), method="bounded", options={"xatol": 1e-7}
    )
    return float(res.x)


def expected_shift_norm(model: str, calibrated: bool, tendon: str) -> float:
    """The paper's shift of the measured f^L: 2/k̃x for a model whose calibration compensates
    its crossbridge's shift (``curve_calibration``: VEXAT), run uncalibrated; else 0."""
    if calibrated or "curve_calibration" not in registry.get(model).capabilities:
        return 0.0
    p = common.cat_soleus(model, tendon, False)
    return 2.0 / p.sarcomere.crossbridge_stiffness_norm


def compute_metrics(ctx: common.ExperimentContext) -> pd.DataFrame:
    """Passive-subtracted points, deviations from the embedded f^L and the fitted shifts."""
    rows = []
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in ctx.rows:
        groups.setdefault((r["config"], r["tendon"]), []).append(dict(r))
    for (_config, tendon), group in groups.items():
        model_name, calibrated = group[0]["model"], bool(group[0]["calibrated"])
        model = registry.get(model_name)
        p = common.cat_soleus(model_name, tendon, calibrated)
        lo_m = model.optimal_fiber_length_m(p)
        fo_N = model.max_isometric_force_N(p)
        fl = model.active_force_length_curve(p)
        passive = next((r for r in group if r["kind"] == "passive"), None)
        pas_arrays = ctx.arrays(passive) if passive else None
        pas = passive_curve(pas_arrays, lo_m, fo_N) if pas_arrays else None
        actives = [r for r in group if r["kind"] == "active"]
        for r in actives:
            if r.get("status") == "ok" and pas is not None:
                x = r["fiber_length_norm"]
                f_pas = interp_extrapolate(x, pas[0], pas[1])
                y = r["fiber_force_norm"] - f_pas
                r |= {
                    "passive_force_norm": f_pas,
                    "active_force_norm": y,
                    "fl_embedded_norm": float(fl(x)),
                    "deviation_norm": y - float(fl(x)),
                }
            elif r.get("status") == "ok":
                r["error"] = "passive run failed: no passive subtraction"
        for r in actives:
            drift = abs(r.get("fiber_length_norm", np.nan) - r.get("fiber_length_target_norm",
                        np.nan))  # fmt: skip
            r["on_target"] = bool(drift <= ON_TARGET_TOL_NORM)
        ok = [r for r in actives if np.isfinite(r.get("deviation_norm", np.nan)) and r["on_target"]]
        max_dev = max((abs(r["deviation_norm"]) for r in ok), default=float("nan"))
        shift = fit_shift_norm(
            np.array([r["fiber_length_norm"] for r in ok]),
            np.array([r["active_force_norm"] for r in ok]),
            fl,
        )
        for r in group:
            r |= {
                "max_abs_deviation_norm": max_dev,
                "fitted_shift_norm": shift,
                "paper_shift_norm": expected_shift_norm(model_name, calibrated, tendon),
            }
        rows.extend(group)
    columns = [
        "name", "config", "model", "tendon", "kind", "index", "fiber_length_target_norm",
        "fiber_length_norm", "fiber_force_norm", "tendon_force_norm", "passive_force_norm",
        "active_force_norm", "fl_embedded_norm", "deviation_norm", "on_target",
        "max_abs_deviation_norm", "fitted_shift_norm", "paper_shift_norm", "status", "error",
        "wall_s", "trial_id",
    ]  # fmt: skip
    df = common.rows_frame(rows, columns)
    return df[columns]


def config_style(config: str, model: str, calibrated: bool) -> dict[str, Any]:
    """Marker, colour and label of a configuration (the model's colour; uncalibrated: a
    triangle in purple for the first model, as the paper's Fig. 12)."""
    color = common.model_style(model, "elastic")["color"]
    title = registry.title(model)
    if not calibrated:
        return dict(marker="^", color="tab:purple" if color == "tab:blue" else color,
                    label=f"{title} (uncalibrated)")  # fmt: skip
    marker = "o" if "curve_calibration" in registry.get(model).capabilities else "s"
    label = f"{title} (calibrated)" if marker == "o" else title
    return dict(marker=marker, color=color, label=label)


def _group_params(rows: Sequence[Mapping[str, Any]]) -> dict[str, tuple[str, bool]]:
    """configuration -> (model, calibrated) of the rows."""
    return {r["config"]: (r["model"], bool(r["calibrated"])) for r in rows if "calibrated" in r
            and isinstance(r.get("model"), str)}  # fmt: skip


def plot_points(ctx: common.ExperimentContext, metrics: pd.DataFrame):
    """Fig. 12 style: measured points over each model's embedded f^L, one panel per tendon."""
    plt = common.pyplot()
    configs = _group_params(ctx.rows)
    tendons = list(dict.fromkeys(r["tendon"] for r in ctx.rows))
    fig, axes = plt.subplots(1, len(tendons), figsize=(5.5 * len(tendons), 4.2), squeeze=False)
    for ax, tendon in zip(axes[0], tendons, strict=True):
        x_min, x_max = math.inf, -math.inf
        for model_name in dict.fromkeys(m for m, _ in configs.values()):
            model = registry.get(model_name)
            p = common.cat_soleus(model_name, tendon)
            x_lo, x_hi = model.active_force_length_domain_norm(p)
            x_min, x_max = min(x_min, x_lo), max(x_max, x_hi)
            xs = np.linspace(x_lo - 0.1, x_hi + 0.1, 400)
            ax.plot(xs, model.active_force_length_curve(p)(xs), lw=1.0,
                    color=common.model_style(model_name, "elastic")["color"],
                    label=f"{registry.title(model_name)} embedded $f^L$")  # fmt: skip
        sub = metrics[(metrics["tendon"] == tendon) & (metrics["kind"] == "active")]
        for config, grp in sub.groupby("config", sort=False):
            if str(config) in configs:
                ax.plot(grp["fiber_length_norm"], grp["active_force_norm"], ls="none",
                        mfc="none", **config_style(str(config), *configs[str(config)]))  # fmt: skip
        for r in ctx.ok_rows():
            if r["tendon"] == tendon and r["kind"] == "passive":
                model = registry.get(r["model"])
                pp = common.cat_soleus(r["model"], tendon, bool(r["calibrated"]))
                arr = ctx.arrays(r)
                x, y = passive_curve(arr, model.optimal_fiber_length_m(pp),
                                     model.max_isometric_force_N(pp))  # fmt: skip
                ax.plot(x, y, lw=0.8, ls=":",
                        color=config_style(r["config"], r["model"], bool(r["calibrated"]))["color"],
                        label=f"passive run ({r['config']})")  # fmt: skip
        if math.isfinite(x_min):
            ax.set_xlim(x_min - 0.1, x_max + 0.1)
        ax.set_ylim(-0.05, 1.3)
        ax.set_xlabel(r"CE length $\ell^M/\ell_o$ (–)")
        ax.set_ylabel(r"active CE force $f/f_o$ (–)")
        ax.set_title(f"{tendon} tendon")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="upper left", ncol=2)
    fig.tight_layout()
    return common.save_figure(fig, ctx.out_dir / "force_length.png")


def plot_traces(ctx: common.ExperimentContext):
    """Tendon force vs time of every isometric trial (rows: configuration, columns: tendon)."""
    plt = common.pyplot()
    configs = list(dict.fromkeys(r["config"] for r in ctx.rows))
    tendons = list(dict.fromkeys(r["tendon"] for r in ctx.rows))
    fig, axes = plt.subplots(len(configs), len(tendons), figsize=(5 * len(tendons),
                             2.6 * len(configs)), squeeze=False, sharex=True)  # fmt: skip
    for i, config in enumerate(configs):
        for j, tendon in enumerate(tendons):
            ax = axes[i][j]
            for r in ctx.ok_rows():
                if r["config"] == config and r["tendon"] == tendon and r["kind"] == "active":
                    arr = ctx.arrays(r)
                    ax.plot(arr["time_s"], arr["tendon_force_N"], lw=0.8,
                            label=f"{r['fiber_length_norm']:.2f} lo")  # fmt: skip
            ax.set_title(f"{config}, {tendon} tendon", fontsize=9)
            ax.set_ylabel("tendon force (N)")
            ax.grid(alpha=0.3)
            if i == len(configs) - 1:
                ax.set_xlabel("time (s)")
            if i == 0 and j == 0:
                ax.legend(fontsize=5, ncol=2, title="CE length", title_fontsize=6)
    fig.tight_layout()
    return common.save_figure(fig, ctx.out_dir / "force_length_traces.png")


def finalize(ctx: common.ExperimentContext) -> common.Finalized:
    """Metrics, figures and notes."""
    metrics = compute_metrics(ctx)
    figures = []
    notes = []
    summary: dict[str, Any] = {}
    if len(ctx.ok_rows()):
        figures.append((plot_points(ctx, metrics),
                        "Active force-length points (passive subtracted) over the embedded "
                        "curves; dotted: passive runs."))  # fmt: skip
        figures.append((plot_traces(ctx), "Tendon force of the isometric trials."))
    for (config, tendon), grp in metrics.groupby(["config", "tendon"], sort=False):
        first = grp.iloc[0]
        key = f"{config}/{tendon}"
        summary[key] = {
            "max_abs_deviation_norm": float(first["max_abs_deviation_norm"]),
            "fitted_shift_norm": float(first["fitted_shift_norm"]),
            "paper_shift_norm": float(first["paper_shift_norm"]),
        }
        notes.append(
            f"{key}: max |f - f^L| = {first['max_abs_deviation_norm']:.4f} fo; fitted shift "
            f"{first['fitted_shift_norm']:+.4f} lo (paper {first['paper_shift_norm']:+.4f} lo)."
        )
    return common.Finalized(metrics=metrics, figures=figures, notes=notes, summary=summary)


def protocol(options: Mapping[str, Any]) -> dict[str, Any]:
    """Protocol settings for the manifest."""
    return {
        "lengths": "linspace over [zero_force_length, 2(L^A + L^M + z)] (cat 0.5237-1.6247 lo), "
        "the sample nearest 1.0 set to 1.0",
        "n_lengths": int(
            options.get("n_lengths") or (QUICK_N_LENGTHS if options.get("quick") else N_LENGTHS)
        ),  # fmt: skip
        "excitation": f"0 -> 1 at {STEP_TIME_S} s, initial activation 0",
        "t_end_s": f"{HOLD_S} + max length (lo)",
        "output_rate_hz": OUTPUT_RATE_HZ,
        "passive": f"u = 0 ramp at {PASSIVE_SPEED_LO_PER_S} lo/s from {STEP_TIME_S} s, "
        "tendon at slack",
        "measurement": "last sample: fiber_force_N/fo minus the passive run's force at the "
        "same CE length (linear interpolation)",
        "solver": {
            c: common.model_settings(m, "elastic", NAME)
            for c, m, _ in configs_for(options.get("models", common.MODELS))
        },
        "configs": {
            c: {"model": m, "calibrated_curves": cal}
            for c, m, cal in configs_for(options.get("models", common.MODELS))
        },
        "fl_domain_decision": "the zero-force corners (experiments.md (c)), not the curve's "
        "outer knots (model.md §4.3): outside the corners f^L = 0",
    }
