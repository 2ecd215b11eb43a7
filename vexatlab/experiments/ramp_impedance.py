"""Impedance along a lengthening ramp, by ensemble identification (``vexatlab experiment
ramp-impedance``).

The paper argues that a Hill model loses (even inverts) its stiffness during active
lengthening, where VEXAT's titin keeps it. This experiment measures that as a time course, the
way a joint-impedance lab measures a movement (ensemble identification; Kearney, Hunter and
co-workers; :func:`sysid.ensemble_impedance`): the Herzog & Leonard (2002) active 9 mm/s
stretch (trial 3, 0 -> 9 mm, maximal stimulation) is repeated ``R`` times, each with its own
small band-limited stochastic length perturbation on top; at every time, K(t) and B(t) are the
least-squares fit across the realisations of the force deviations on the length and velocity
deviations. The model's own linearised stiffness output (mean over the realisations) is drawn
beside it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from vexatlab.experiments import common
from vexatlab.experiments import herzog_leonard_2002 as hl
from vexatlab.study import TrialResult

NAME = "ramp-impedance"
TITLE = "Impedance along an active lengthening ramp (ensemble identification)"
DESCRIPTION = (
    "Herzog &amp; Leonard (2002) active 9 mm/s stretch (0 to 9 mm) repeated with small "
    "stochastic length perturbations; K(t) and B(t) identified across the realisations at "
    "every time (sysid.ensemble_impedance), beside the model's own linearised stiffness."
)
SPEED_MM_PER_S, TRIAL = 9, 3
RATE_HZ = 500.0
T_END_AFTER_RAMP_S = 1.0
PERTURBATION_RMS_MM = 0.05
PERTURBATION_BANDWIDTH_HZ = 35.0
N_REALISATIONS, QUICK_REALISATIONS = 32, 12
#: K, B pooled over +-WINDOW_S (a 40 ms window: smooth, still short against the 1 s ramp)
WINDOW_S = 0.02
#: where the identification is read: after the activation rise, to the end taper
IDENTIFY_FROM_S = 1.9
#: cosine tapers of the perturbation at the record's start and end [s]
TAPER_S = 0.2
#: What a model must have: the Herzog & Leonard (2002) stretch (:data:`hl.REQUIRES`).
REQUIRES = hl.REQUIRES


def trial_specs(
    *, models: Sequence[str] = common.MODELS, tendons: Sequence[str] = common.TENDONS,
    quick: bool = False, realisations: int | None = None, **_: Any,
) -> list[dict[str, Any]]:  # fmt: skip
    """One specification per model × tendon × realisation (``quick``: fewer realisations;
    the tendons are run as given: ``vexatlab experiment ramp-impedance --quick`` passes the
    elastic one unless ``--tendons`` is given)."""
    n = int(realisations or (QUICK_REALISATIONS if quick else N_REALISATIONS))
    if n < 3:
        raise ValueError(f"realisations = {n}; allowed at least 3 (two unknowns per time)")
    tendon_list = list(tendons)
    return [
        {"experiment": NAME, "version": common.PROTOCOL_VERSION, "model": model,
         "tendon": tendon, "realisation": r, "n_realisations": n,
         "name": f"ramp_impedance_{model}_{tendon}_{r:03d}", "rate_hz": RATE_HZ,
         "perturbation_rms_mm": PERTURBATION_RMS_MM,
         "perturbation_bandwidth_hz": PERTURBATION_BANDWIDTH_HZ}
        for tendon in tendon_list for model in models for r in range(n)
        if common.can_run(REQUIRES, model, tendon)
    ]  # fmt: skip


def perturbation(seed: int, n: int, rate_hz: float, rms_mm: float, bandwidth_hz: float):
    """A band-limited Gaussian length perturbation (m) and its exact velocity (m/s).

    White noise through a zero-phase 4th-order Butterworth low-pass, scaled to ``rms_mm``;
    the velocity is the derivative of its cubic spline (consistent with the length the
    simulator interpolates, unlike a finite difference of the samples).
    """
    from scipy.interpolate import CubicSpline
    from scipy.signal import butter, sosfiltfilt

    rng = np.random.default_rng(np.random.SeedSequence([20020, seed]))
    sos = butter(4, bandwidth_hz, fs=rate_hz, output="sos")
    x = sosfiltfilt(sos, rng.standard_normal(n))
    x *= rms_mm * 1e-3 / np.sqrt(np.mean(x**2))
    # taper the first and last TAPER_S so the record starts and ends at rest
    taper = np.ones(n)
    k = int(TAPER_S * rate_hz)
    taper[:k] = taper[-k:][::-1] = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, k))
    x *= taper
    t = np.arange(n) / rate_hz
    return x, CubicSpline(t, x)(t, 1)


def run_trial(spec: Mapping[str, Any]) -> TrialResult:
    """One realisation: the ramp plus this realisation's perturbation."""
    kp = hl.KEY_POINTS[(SPEED_MM_PER_S, TRIAL)]
    p = common.cat_soleus(spec["model"], spec["tendon"])
    rate = float(spec["rate_hz"])
    n = int(round((kp.ramp_end_s + T_END_AFTER_RAMP_S) * rate)) + 1
    time_s = np.arange(n) / rate
    p0 = hl.start_path_length_m(p, kp, spec["tendon"], "reference")
    p1 = p0 + (kp.length_end_mm - kp.length_start_mm) * 1e-3
    path, vel = common.ramp(time_s, kp.ramp_start_s, kp.ramp_end_s, p0, p1)
    dx, dv = perturbation(int(spec["realisation"]), n, rate, float(spec["perturbation_rms_mm"]),
                          float(spec["perturbation_bandwidth_hz"]))  # fmt: skip
    exc = common.StepExcitation(1.0, kp.stim_on_s, kp.stim_off_s)
    settings = common.model_settings(spec["model"], spec["tendon"], hl.NAME)
    arrays = common.simulate_arrays(spec["model"], p, time_s, path + dx, vel + dv, exc,
                                    tendon=spec["tendon"], **settings)  # fmt: skip
    keep = {k: arrays[k] for k in ("time_s", "tendon_force_N") if k in arrays}
    keep["path_length_m"] = path + dx
    keep["path_velocity_m_per_s"] = vel + dv
    if "musculotendon_stiffness_N_per_m" in arrays:
        keep["model_stiffness_N_per_m"] = arrays["musculotendon_stiffness_N_per_m"]
    return TrialResult(row={"n_samples": n}, arrays=keep)


def identify(ctx: common.ExperimentContext) -> dict[tuple[str, str], pd.DataFrame]:
    """(model, tendon) -> the time course: identified K, B, VAF with their standard errors,
    the mean force and the model's own stiffness (mean over the realisations)."""
    import sysid

    groups: dict[tuple[str, str], list[dict]] = {}
    for r in ctx.ok_rows():
        groups.setdefault((r["model"], r["tendon"]), []).append(r)
    out = {}
    for key, rows in sorted(groups.items()):
        arrays = [ctx.arrays(r) for r in sorted(rows, key=lambda r: r["realisation"])]
        arrays = [a for a in arrays if a is not None]
        if len(arrays) < 3:
            continue
        x = np.stack([a["path_length_m"] for a in arrays])
        v = np.stack([a["path_velocity_m_per_s"] for a in arrays])
        y = np.stack([a["tendon_force_N"] for a in arrays])
        rate = float(rows[0]["rate_hz"])
        est = sysid.ensemble_impedance(x, y, rate, xdot=v,
                                       window_samples=int(round(WINDOW_S * rate)))  # fmt: skip
        df = pd.DataFrame({
            "time_s": arrays[0]["time_s"],
            "stiffness_N_per_m": est.stiffness, "stiffness_se_N_per_m": est.stiffness_se,
            "damping_Ns_per_m": est.damping, "damping_se_Ns_per_m": est.damping_se,
            "vaf": est.vaf, "mean_force_N": y.mean(axis=0),
            "n_realisations": len(arrays),
        })  # fmt: skip
        if all("model_stiffness_N_per_m" in a for a in arrays):
            df["model_stiffness_N_per_m"] = np.mean(
                [a["model_stiffness_N_per_m"] for a in arrays], axis=0)  # fmt: skip
        out[key] = df
    return out


def _at(df: pd.DataFrame, column: str, t: float) -> float:
    return float(np.interp(t, df["time_s"], df[column])) if column in df else math.nan


def finalize(ctx: common.ExperimentContext) -> common.Finalized:
    """time_varying_<model>_<tendon>.csv, the K(t)/B(t) figure, metrics at the ramp's start,
    middle and end, and the notes."""
    kp = hl.KEY_POINTS[(SPEED_MM_PER_S, TRIAL)]
    courses = identify(ctx)
    instants = {"start": kp.ramp_start_s, "middle": 0.5 * (kp.ramp_start_s + kp.ramp_end_s),
                "end": kp.ramp_end_s}  # fmt: skip
    metrics, notes, summary = [], [], {}
    for (model, tendon), df in courses.items():
        common.write_csv(df, ctx.out_dir / f"time_varying_{model}_{tendon}.csv")
        row: dict[str, Any] = {"model": model, "tendon": tendon,
                               "n_realisations": int(df["n_realisations"].iloc[0])}  # fmt: skip
        for label, t in instants.items():
            row[f"K_{label}_N_per_mm"] = _at(df, "stiffness_N_per_m", t) / 1000.0
            row[f"B_{label}_Ns_per_mm"] = _at(df, "damping_Ns_per_m", t) / 1000.0
            row[f"model_K_{label}_N_per_mm"] = _at(df, "model_stiffness_N_per_m", t) / 1000.0
            row[f"vaf_{label}"] = _at(df, "vaf", t)
        metrics.append(row)
        summary[f"{model}_{tendon}"] = {k: v for k, v in row.items() if k.startswith("K_")}
        notes.append(
            f"{model} ({tendon} tendon): identified K at the ramp's start / middle / end "
            f"{row['K_start_N_per_mm']:.2f} / {row['K_middle_N_per_mm']:.2f} / "
            f"{row['K_end_N_per_mm']:.2f} N/mm (the model's own linearised K "
            f"{row['model_K_start_N_per_mm']:.2f} / {row['model_K_middle_N_per_mm']:.2f} / "
            f"{row['model_K_end_N_per_mm']:.2f}); VAF {row['vaf_middle']:.2f} mid-ramp."
        )
    figures = [(_plot(ctx, courses, kp), (
        "Force (top), identified stiffness K(t) and damping B(t) with 95 % bands (±1.96 se), "
        "and VAF(t) along the 9 mm/s active stretch (grey: the ramp); dashed: the model's own "
        "linearised stiffness. Look for: whether K falls (or turns negative) during the "
        "lengthening, and whether the ensemble estimate follows the model's own K."))] \
        if courses else []  # fmt: skip
    return common.Finalized(metrics=pd.DataFrame(metrics), figures=figures, notes=notes,
                            summary=summary)  # fmt: skip


def _plot(ctx, courses, kp):
    from vexatlab.models import registry

    plt = common.pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 9.0), sharex=True, layout="constrained")
    for i, ((model, tendon), df) in enumerate(courses.items()):
        color = f"C{i}"
        label = f"{registry.title(model)} ({tendon})"
        # from the settled activation to the start of the perturbation's end taper
        m = (df["time_s"] >= IDENTIFY_FROM_S) & (df["time_s"] <= df["time_s"].iloc[-1] - TAPER_S)
        t = df["time_s"][m]
        axes[0].plot(t, df["mean_force_N"][m], color=color, label=label)
        for ax, col, se in ((axes[1], "stiffness_N_per_m", "stiffness_se_N_per_m"),
                            (axes[2], "damping_Ns_per_m", "damping_se_Ns_per_m")):  # fmt: skip
            v, s = df[col][m] / 1000.0, df[se][m] / 1000.0
            ax.fill_between(t, v - 1.96 * s, v + 1.96 * s, color=color, alpha=0.2, lw=0)
            ax.plot(t, v, color=color, lw=1.0, label=label)
        if "model_stiffness_N_per_m" in df:
            axes[1].plot(t, df["model_stiffness_N_per_m"][m] / 1000.0, color=color, ls="--",
                         lw=0.9, label=f"{label}: model's own K")  # fmt: skip
        axes[3].plot(t, df["vaf"][m], color=color, lw=1.0, label=label)
    for ax in axes:
        ax.axvspan(kp.ramp_start_s, kp.ramp_end_s, color="0.9", zorder=0)
    axes[0].set_ylabel("Mean force (N)")
    axes[1].set_ylabel("Stiffness K (N/mm)")
    axes[1].axhline(0.0, color="0.5", lw=0.6)
    axes[2].set_ylabel("Damping B (N s/mm)")
    axes[3].set_ylabel("VAF (fraction)")
    axes[3].set_xlabel("Time (s)")
    axes[0].legend(frameon=False, fontsize=7)
    axes[1].legend(frameon=False, fontsize=6, ncol=2)
    fig.suptitle("Impedance along the Herzog & Leonard (2002) 9 mm/s active stretch",
                 fontsize=10)  # fmt: skip
    return common.save_figure(fig, ctx.out_dir / "ramp_impedance.png")


def protocol(options: Mapping[str, Any]) -> dict[str, Any]:
    """Protocol settings for the manifest."""
    kp = hl.KEY_POINTS[(SPEED_MM_PER_S, TRIAL)]
    return {
        "ramp": f"Herzog & Leonard 2002 {SPEED_MM_PER_S} mm/s trial {TRIAL}: "
                f"{kp.length_start_mm:g} -> {kp.length_end_mm:g} mm over "
                f"[{kp.ramp_start_s:g}, {kp.ramp_end_s:g}] s, stimulation "
                f"[{kp.stim_on_s:g}, {kp.stim_off_s:g}] s",
        "record_s": [0.0, kp.ramp_end_s + T_END_AFTER_RAMP_S], "rate_hz": RATE_HZ,
        "perturbation": f"Butterworth(4) low-passed Gaussian noise, {PERTURBATION_BANDWIDTH_HZ:g}"
                        f" Hz, {PERTURBATION_RMS_MM:g} mm RMS, 0.2 s cosine tapers",
        "identification": f"sysid.ensemble_impedance, window ±{WINDOW_S:g} s",
        "realisations": options.get("realisations")
        or (QUICK_REALISATIONS if options.get("quick") else N_REALISATIONS),
    }  # fmt: skip
