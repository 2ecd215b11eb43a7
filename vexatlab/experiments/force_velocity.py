"""Classic force-velocity experiment (Hill 1938; paper Fig. 11).

Protocol (spec experiments.md (c), ``runStandardForceLengthVelocitySimulations*.m``):

* Fully active (u = 1 from t = 0, initial activation 1) ramps between CE lengths 1.1 and
  0.9 ℓ_o (shortening 1.1 -> 0.9, lengthening 0.9 -> 1.1); the elastic-tendon paths include
  the tendon stretch at (f^L + f^PE) cos α of each end length.
* CE speeds {0, 1/9, ..., 1} × 4.0 ℓ_o/s, converted to path speed through the pennation
  kinematics at ℓ_o (v_path = v / cos α_o); ramp from 0.1 s, t_end = ramp end + 0.1 s.
  v = 0: isometric at ℓ_o for 2 s, measured at 1 s.
* Measurement: elastic tendon, where the CE length crosses ℓ_o in the ramp direction; rigid
  tendon, at the ramp's midpoint time (the reference uses an ODE event; here the output
  samples are interpolated linearly on a grid of at most 1 ms and 1/200 of the ramp).
  Point: (ℓ̇^M/(ℓ_o v_max), tendon force/f_o); no passive subtraction (spec Discrepancy 6).

Metrics: each point's deviation from the embedded (raw) f^V and the largest |deviation| per
configuration. Note (model.md §7.2): "calibrated" VEXAT evaluates the raw f^V; "uncalibrated"
VEXAT evaluates f^V at 0.95 ṽ.

References
----------
Hill AV (1938). Proc R Soc Lond B 126:136-195.
Millard M, Franklin DW, Herzog W (2023). eLife 12:RP88344, §3.4, Fig. 11.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from vexatlab.experiments import common
from vexatlab.experiments.force_length import config_style, configs_for
from vexatlab.models import registry
from vexatlab.study import TrialResult

NAME = "force-velocity"
TITLE = "Force-velocity (Hill 1938; paper Fig. 11)"
DESCRIPTION = (
    "Fully activated constant-velocity shortening and lengthening between 1.1 and 0.9 lo at "
    "0 to 4 lo/s; the tendon force is read where the CE passes lo (elastic tendon) or at the "
    "ramp midpoint (rigid tendon). The chosen models (default VEXAT with calibrated and "
    "uncalibrated curves and the Hill model)."
)
#: What a model must have (:data:`vexatlab.models.contract.CAPABILITIES`).
REQUIRES = frozenset({"activation", "muscle_architecture", "fiber_length", "fiber_velocity",
                      "force_velocity_curve"})  # fmt: skip
N_SPEEDS = 10
QUICK_N_SPEEDS = 4
MAX_SPEED_LO_PER_S = 4.0
LONG_NORM, SHORT_NORM = 1.1, 0.9
RAMP_START_S = 0.1
TAIL_S = 0.1
ISOMETRIC_T_END_S, ISOMETRIC_SAMPLE_S = 2.0, 1.0
#: trial index shown in the time-trace panels (v = 1.78 lo/s with 10 speeds)
TRACE_INDEX = 4
SECTION_COLUMNS = [
    "name", "config", "tendon", "direction", "speed_lo_per_s", "velocity_norm",
    "tendon_force_norm", "fv_embedded_norm", "deviation_norm", "max_abs_deviation_norm",
    "status",
]  # fmt: skip


def speeds_lo_per_s(n: int) -> np.ndarray:
    """CE speeds (ℓ_o/s): ``linspace(0, 1, n) * 4.0``."""
    return np.linspace(0.0, 1.0, int(n)) * MAX_SPEED_LO_PER_S


def trial_specs(
    *,
    models: Sequence[str] = common.MODELS,
    tendons: Sequence[str] = common.TENDONS,
    quick: bool = False,
    n_speeds: int | None = None,
    **_: Any,
) -> list[dict[str, Any]]:
    """One trial per configuration × tendon × direction × speed."""
    n = int(n_speeds or (QUICK_N_SPEEDS if quick else N_SPEEDS))
    specs = []
    for tendon in tendons:
        for config, model, calibrated in configs_for(models):
            if not common.can_run(REQUIRES, model, tendon):
                continue
            for direction in ("shortening", "lengthening"):
                for i in range(n):
                    specs.append({
                        "experiment": NAME,
                        "version": common.PROTOCOL_VERSION,
                        "name": f"fv_{config}_{tendon}_{direction}_{i:02d}",
                        "config": config, "model": model, "calibrated": calibrated,
                        "tendon": tendon, "direction": direction, "index": i, "n_speeds": n,
                    })  # fmt: skip
    return specs


def ramp_protocol(params: Any, elastic: bool, direction: str, speed_lo_per_s: float):
    """Path end points (m), path speed (m/s) and ramp times (s) of one trial."""
    lo_m = common.model_of(params).optimal_fiber_length_m(params)
    start, end = (LONG_NORM, SHORT_NORM) if direction == "shortening" else (SHORT_NORM, LONG_NORM)
    p0 = common.isometric_path_length_m(params, start, elastic)
    p1 = common.isometric_path_length_m(params, end, elastic)
    cos_ao = common.fiber_geometry(params, 1.0)[1]
    path_speed = speed_lo_per_s * lo_m / cos_ao
    duration = abs(p1 - p0) / path_speed
    return p0, p1, path_speed, RAMP_START_S, RAMP_START_S + duration


def run_trial(spec: Mapping[str, Any]) -> TrialResult:
    """Simulate one constant-velocity (or, at v = 0, isometric) trial and read its point."""
    p = common.cat_soleus(spec["model"], spec["tendon"], bool(spec["calibrated"]))
    model = registry.get(spec["model"])
    lo_m = model.optimal_fiber_length_m(p)
    fo_N = model.max_isometric_force_N(p)
    vmax = model.max_contraction_velocity_lo_per_s(p)
    elastic = spec["tendon"] == "elastic"
    speed = float(speeds_lo_per_s(spec["n_speeds"])[spec["index"]])
    settings = common.model_settings(spec["model"], spec["tendon"], NAME)
    # the activation starts at the excitation u(t0) = 1 (simulate's rule): fully active from t = 0
    if speed == 0.0:
        t_end = ISOMETRIC_T_END_S
        time_s = common.time_grid(0.0, t_end, round(1000 * t_end) + 1, [ISOMETRIC_SAMPLE_S])
        path = np.full_like(time_s, common.isometric_path_length_m(p, 1.0, elastic))
        vel = np.zeros_like(time_s)
        t0 = t1 = float("nan")
    else:
        p0, p1, _, t0, t1 = ramp_protocol(p, elastic, spec["direction"], speed)
        t_end = t1 + TAIL_S
        dt = min(1e-3, (t1 - t0) / 200.0)
        time_s = common.time_grid(0.0, t_end, round(t_end / dt) + 1, [t0, t1, 0.5 * (t0 + t1)])
        path, vel = common.ramp(time_s, t0, t1, p0, p1)
    arrays = common.simulate_arrays(spec["model"], p, time_s, path, vel, 1.0,
                                    tendon=spec["tendon"], **settings)  # fmt: skip
    t = arrays["time_s"]
    if speed == 0.0:
        t_event, method = ISOMETRIC_SAMPLE_S, "isometric, t = 1 s"
    elif elastic:
        rising = spec["direction"] == "lengthening"
        window = (t >= t0) & (t <= t1)
        t_event = common.interp_crossing(t[window], arrays["fiber_length_m"][window], lo_m,
                                         rising=rising)  # fmt: skip
        method = "CE length crosses lo"
    else:
        t_event, method = 0.5 * (t0 + t1), "ramp midpoint"
    if not np.isfinite(t_event):
        raise common.SimulationError("the CE length never crossed lo during the ramp")
    row = {
        "speed_lo_per_s": speed,
        "ramp_start_s": t0,
        "ramp_end_s": t1,
        "event_time_s": float(t_event),
        "event": method,
        "fiber_length_norm": float(np.interp(t_event, t, arrays["fiber_length_m"]) / lo_m),
        "velocity_norm": float(
            np.interp(t_event, t, arrays["fiber_velocity_m_per_s"]) / (lo_m * vmax)
        ),  # fmt: skip
        "tendon_force_norm": float(np.interp(t_event, t, arrays["tendon_force_N"]) / fo_N),
    }
    return TrialResult(row=row, arrays=arrays)


def compute_metrics(ctx: common.ExperimentContext) -> pd.DataFrame:
    """Deviation of every point from the embedded f^V and the largest per configuration."""
    rows = [dict(r) for r in ctx.rows]
    for r in rows:
        if r.get("status") == "ok":
            fv = embedded_fv(r["model"], r["tendon"])
            r["fv_embedded_norm"] = float(fv(r["velocity_norm"]))
            r["deviation_norm"] = r["tendon_force_norm"] - r["fv_embedded_norm"]
    df = pd.DataFrame(rows)
    if "deviation_norm" not in df:
        df["deviation_norm"] = np.nan
    df["max_abs_deviation_norm"] = df.groupby(["config", "tendon"])["deviation_norm"].transform(
        lambda s: s.abs().max()
    )
    columns = [
        "name", "config", "model", "tendon", "direction", "index", "speed_lo_per_s",
        "ramp_start_s", "ramp_end_s", "event", "event_time_s", "fiber_length_norm",
        "velocity_norm", "tendon_force_norm", "fv_embedded_norm", "deviation_norm",
        "max_abs_deviation_norm", "status", "error", "wall_s", "trial_id",
    ]  # fmt: skip
    return common.rows_frame(df.to_dict("records"), columns)[columns]


def embedded_fv(model: str, tendon: str):
    """The model's embedded (raw) f^V of its cat soleus: for VEXAT, calibrated or not, the
    raw curve, which is the Hill preset's (:meth:`Model.force_velocity_curve`)."""
    return registry.get(model).force_velocity_curve(common.cat_soleus(model, tendon))


def _styles(ctx: common.ExperimentContext) -> dict[str, dict[str, Any]]:
    return {r["config"]: config_style(r["config"], r["model"], bool(r["calibrated"]))
            for r in ctx.rows if "calibrated" in r and isinstance(r.get("model"), str)}  # fmt: skip


def plot_points(ctx: common.ExperimentContext, metrics: pd.DataFrame):
    """Fig. 11A style: measured points over the embedded f^V, one panel per tendon."""
    plt = common.pyplot()
    tendons = list(dict.fromkeys(metrics["tendon"]))
    fig, axes = plt.subplots(1, len(tendons), figsize=(5.5 * len(tendons), 4.2), squeeze=False)
    styles = _styles(ctx)
    for ax, tendon in zip(axes[0], tendons, strict=True):
        vs = np.linspace(-1.0, 1.0, 400)
        for model in dict.fromkeys(r["model"] for r in ctx.rows if r["tendon"] == tendon):
            fv = embedded_fv(model, tendon)
            color = common.model_style(model, "elastic")["color"]
            ax.plot(vs, fv(vs), "-", color=color, lw=1.0,
                    label=f"{registry.title(model)} embedded $f^V$")  # fmt: skip
            if "curve_calibration" in registry.get(model).capabilities:
                ax.plot(vs, fv(0.95 * vs), "--", color=color, lw=0.8,
                        label=r"$f^V(0.95\,\tilde v)$")  # fmt: skip
        sub = metrics[metrics["tendon"] == tendon]
        for config, grp in sub.groupby("config", sort=False):
            if str(config) in styles:
                ax.plot(grp["velocity_norm"], grp["tendon_force_norm"], ls="none", mfc="none",
                        **styles[str(config)])  # fmt: skip
        ax.set_xlim(-1.0, 1.0)
        ax.set_ylim(-0.05, 1.6)
        ax.set_xlabel(r"CE velocity $\dot\ell^M/(\ell_o v_{max})$ (–)")
        ax.set_ylabel(r"tendon force $f^T/f_o$ (–)")
        ax.set_title(f"{tendon} tendon")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return common.save_figure(fig, ctx.out_dir / "force_velocity.png")


def plot_traces(ctx: common.ExperimentContext):
    """Fig. 11B style: path length, CE length and tendon force vs time of trial
    :data:`TRACE_INDEX` in each direction, every configuration and tendon."""
    plt = common.pyplot()
    styles = _styles(ctx)
    fig, axes = plt.subplots(3, 2, figsize=(10, 7.5), sharex="col", squeeze=False)
    for j, direction in enumerate(("shortening", "lengthening")):
        for r in ctx.ok_rows():
            n = int(r["n_speeds"])
            if r["direction"] != direction or r["index"] != min(TRACE_INDEX, n - 1):
                continue
            arr = ctx.arrays(r)
            p = common.cat_soleus(r["model"], r["tendon"], bool(r["calibrated"]))
            lo_mm = registry.get(r["model"]).optimal_fiber_length_m(p) * 1e3
            st = styles.get(r["config"], {})
            ls = "-" if r["tendon"] == "elastic" else "--"
            label = f"{st.get('label', r['config'])}, {r['tendon']}"
            t = arr["time_s"]
            if "path_length_m" in arr:
                axes[0][j].plot(t, arr["path_length_m"] * 1e3, ls=ls, color=st.get("color"),
                                lw=0.9, label=label)  # fmt: skip
            axes[1][j].plot(t, arr["fiber_length_m"] * 1e3 / lo_mm, ls=ls,
                            color=st.get("color"), lw=0.9, label=label)  # fmt: skip
            axes[2][j].plot(t, arr["tendon_force_N"], ls=ls, color=st.get("color"), lw=0.9,
                            label=label)  # fmt: skip
            axes[2][j].plot([r["event_time_s"]], [np.interp(r["event_time_s"], t,
                            arr["tendon_force_N"])], marker="x", color=st.get("color"))  # fmt: skip
            axes[0][j].set_title(f"{direction}, {r['speed_lo_per_s']:.2f} lo/s")
        axes[0][j].set_ylabel("path length (mm)")
        axes[1][j].set_ylabel(r"CE length $\ell^M/\ell_o$ (–)")
        axes[2][j].set_ylabel("tendon force (N)")
        axes[2][j].set_xlabel("time (s)")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    axes[2][0].legend(fontsize=6)
    fig.tight_layout()
    return common.save_figure(fig, ctx.out_dir / "force_velocity_traces.png")


def finalize(ctx: common.ExperimentContext) -> common.Finalized:
    """Metrics, figures and notes."""
    metrics = compute_metrics(ctx)
    figures, notes, summary = [], [], {}
    if ctx.ok_rows():
        figures.append(
            (
                plot_points(ctx, metrics),
                "Force-velocity points over the embedded f^V (dashed: f^V at 0.95 v).",
            )
        )
        figures.append((plot_traces(ctx), "Time traces of one shortening and one lengthening "
                        "trial (x: measurement)."))  # fmt: skip
    for (config, tendon), grp in metrics.groupby(["config", "tendon"], sort=False):
        value = float(grp["max_abs_deviation_norm"].iloc[0])
        moving = grp[grp["speed_lo_per_s"] > 0]
        short = moving[moving["direction"] == "shortening"]["deviation_norm"].abs().max()
        longer = moving[moving["direction"] == "lengthening"]["deviation_norm"].abs().max()
        summary[f"{config}/{tendon}"] = {
            "max_abs_deviation_norm": value,
            "max_abs_deviation_shortening_norm": float(short),
            "max_abs_deviation_lengthening_norm": float(longer),
        }
        notes.append(
            f"{config}/{tendon}: max |f - f^V| = {value:.4f} fo (shortening {short:.4f}, "
            f"lengthening {longer:.4f})."
        )
    return common.Finalized(metrics=metrics, figures=figures, notes=notes, summary=summary)


def protocol(options: Mapping[str, Any]) -> dict[str, Any]:
    """Protocol settings for the manifest."""
    n = int(options.get("n_speeds") or (QUICK_N_SPEEDS if options.get("quick") else N_SPEEDS))
    return {
        "speeds_lo_per_s": speeds_lo_per_s(n).tolist(),
        "lengths_norm": [LONG_NORM, SHORT_NORM],
        "ramp_start_s": RAMP_START_S,
        "tail_s": TAIL_S,
        "path_speed": "v lo / cos(alpha_o)",
        "excitation": "u = 1 from t = 0, initial activation 1",
        "measurement": "elastic: CE length crosses lo (interpolated); rigid: ramp midpoint; "
        "v = 0: isometric at lo, t = 1 s; no passive subtraction",
        "solver": {
            c: common.model_settings(m, "elastic", NAME)
            for c, m, _ in configs_for(options.get("models", common.MODELS))
        },
        "calibration_semantics": "model.md §7.2: 'vexat' = calibrated f^L with the raw f^V "
        "(the two 0.95 factors cancel); 'vexat-uncalibrated' = raw f^L with f^V(0.95 v)",
        "embedded_curve": "each model's raw f^V (Model.force_velocity_curve; VEXAT's and "
        "Hill's are the same curve)",
    }
