"""Herzog & Leonard (2002): active lengthening of cat soleus on the descending limb
(paper §3.2, Fig. 9 = 9 mm/s trial 3; Appendix G, Figs 17 and 18 = 3 and 27 mm/s trial 3).

Protocol (spec experiments.md (a), ``runHerzogLeonard2002Simulations*.m``):

* Nine trials: nominal speeds 3, 9, 27 mm/s × stretches 3, 6, 9 mm (trials 1, 2, 3), all
  ending at +9 mm. Timing and length key points (stimulation on/off, ramp start/end, start
  and end lengths, nominal force, record length) are the spec's table, reproduced from the
  data by the reference's filtering rules: :data:`KEY_POINTS` (facts; no data file needed).
  The simulated ramp runs from L0 to L1 over [t0, t1], i.e. at (L1 - L0)/(t1 - t0), not at the
  nominal speed.
* CE length at 0 mm: ℓ^M = 0.9607448 ℓ_o (the authors' hand-set value). The path at the ramp
  start is ℓ^M_AT(0.9607 ℓ_o) + L0 + ℓ̃^T(F_nom/f_o) ℓ_s^T: the tendon is pre-stretched to
  the nominal force. For the rigid tendon the reference adds the same stretch (spec
  Discrepancy 1); ``rt_prestretch = "none"`` uses ℓ_s^T instead.
* Per model and tendon three runs: active (ramp, u = 1 on [t_on, t_off]), static (path held
  at the ramp-start length, same u) and passive (ramp, u = 0). Initial activation 0.
* Solver: VEXAT ET rtol 1e-5 / atol 1e-6, VEXAT RT 1e-6 / 1e-7, Hill 1e-6 / 1e-6, max step
  1 ms; Hill fibre damping 0.1 (both tendons). Output every 5 ms (the reference: 1 ms).

Metrics per run: force before the ramp (t0 - 0.05 s), at the ramp end, peak, at the end of
the record; for active runs the passive force at the end and the residual enhancement
F_active(t_end) - F_passive(t_end); minimum stiffness during the ramp (the Hill model's
negative stiffness), stiffness and damping at the ramp end; the force RMSE against the
experimental trace over the ramp [t0, t1] and over the recovery [t1, t_off]. The experimental
numbers are given beside ours, computed from the recordings (the bundled reference data, or
``--reference-data DIR``; :data:`EXPERIMENT_TRIAL3` is the spec's table of them for trial 3).

References
----------
Herzog W, Leonard TR (2002). J Exp Biol 205:1275-1283.
Millard M, Franklin DW, Herzog W (2023). eLife 12:RP88344, §3.2, Figs 9, 17, 18.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vexatlab.experiments import common
from vexatlab.refdata.herzog_leonard2002 import HL2002Traces, hl2002_traces
from vexatlab.study import TrialResult

NAME = "herzog-leonard-2002"
TITLE = "Herzog & Leonard 2002: active lengthening on the descending limb (paper Figs 9, 17, 18)"
DESCRIPTION = (
    "Cat soleus stretched by 3, 6 or 9 mm to +9 mm at 3, 9 and 27 mm/s while maximally "
    "stimulated (active), held at the ramp-start length (static) or unstimulated (passive). "
    "The chosen models (default VEXAT and Hill), elastic and rigid tendon; stiffness and "
    "damping are the models' linearised outputs."
)
#: What a model must have (:data:`vexatlab.models.contract.CAPABILITIES`): a stimulated
#: muscle whose path starts from its fibre geometry and tendon at the nominal force.
REQUIRES = frozenset({"activation", "muscle_architecture", "tendon_force", "impedance"})
SPEEDS_MM_PER_S = (3, 9, 27)
TRIALS = (1, 2, 3)
KINDS = ("active", "static", "passive")
START_LENGTH_NORM = 0.9607448010823296  # simulationParametersHerzogLeonard2002.csv
OUTPUT_RATE_HZ = 200.0
#: Sample rate of the Herzog & Leonard (2002) recordings (the reference-data README).
EXPERIMENT_RATE_HZ = 100.0
BEFORE_RAMP_S = 0.05
RT_PRESTRETCH = ("reference", "none")
#: the paper's figure per speed (trial 3)
FIGURE_OF_SPEED = {3: "Fig. 17", 9: "Fig. 9", 27: "Fig. 18"}


@dataclass(frozen=True)
class KeyPoints:
    """Timing and length key points of one trial (spec experiments.md (a) table).

    Attributes
    ----------
    stim_on_s, stim_off_s : float
        Stimulation window (s).
    ramp_start_s, ramp_end_s : float
        Ramp start and end (s).
    length_start_mm, length_end_mm : float
        Length change at the ramp start and end (mm, relative to the 0 mm position).
    nominal_force_N : float
        Ramp-trial force one sample before the ramp start (N).
    t_end_s : float
        End of the record (s); the record starts at 0 s.
    """

    stim_on_s: float
    stim_off_s: float
    ramp_start_s: float
    ramp_end_s: float
    length_start_mm: float
    length_end_mm: float
    nominal_force_N: float
    t_end_s: float

    @property
    def slope_mm_per_s(self) -> float:
        """Simulated ramp speed (L1 - L0)/(t1 - t0) (mm/s)."""
        return (self.length_end_mm - self.length_start_mm) / (self.ramp_end_s - self.ramp_start_s)


#: (nominal speed mm/s, trial) -> key points (spec table; reproduced from the data)
KEY_POINTS: dict[tuple[int, int], KeyPoints] = {
    (3, 1): KeyPoints(0.97, 10.15, 4.25, 5.21, 6.053, 9.024, 22.88, 14.99),
    (3, 2): KeyPoints(0.96, 10.10, 3.28, 5.20, 3.013, 9.011, 22.28, 14.99),
    (3, 3): KeyPoints(0.96, 10.07, 2.30, 5.18, 0.057, 9.015, 21.99, 14.99),
    (9, 1): KeyPoints(0.99, 8.41, 3.04, 3.37, 6.051, 9.016, 22.34, 13.49),
    (9, 2): KeyPoints(0.98, 8.47, 2.72, 3.38, 3.049, 8.994, 22.10, 13.49),
    (9, 3): KeyPoints(0.99, 8.52, 2.39, 3.39, 0.021, 9.077, 21.72, 13.49),
    (27, 1): KeyPoints(0.96, 7.65, 2.59, 2.73, 6.054, 9.035, 21.60, 12.79),
    (27, 2): KeyPoints(0.99, 7.64, 2.48, 2.70, 3.136, 8.914, 22.16, 12.79),
    (27, 3): KeyPoints(0.96, 7.69, 2.39, 2.73, 0.081, 8.999, 21.07, 12.79),
}
#: experimental reference numbers of trial 3 (spec, reproduced from the data; N):
#: force before the ramp (t0 - 0.05 s), at the ramp end, peak, at the end, passive at the end
EXPERIMENT_TRIAL3: dict[int, dict[str, float]] = {
    9: dict(force_before_ramp_N=21.54, force_ramp_end_N=35.75, force_peak_N=36.59,
            force_end_N=9.77, passive_force_end_N=5.87),
    3: dict(force_before_ramp_N=22.03, force_ramp_end_N=34.24, force_peak_N=34.58,
            force_end_N=9.89, passive_force_end_N=6.45),
    27: dict(force_before_ramp_N=21.03, force_ramp_end_N=34.72, force_peak_N=37.40,
             force_end_N=8.89, passive_force_end_N=6.04),
}  # fmt: skip
SECTION_COLUMNS = [
    "name", "kind", "force_before_ramp_N", "exp_force_before_ramp_N", "force_ramp_end_N",
    "exp_force_ramp_end_N", "force_peak_N", "exp_force_peak_N", "force_end_N", "exp_force_end_N",
    "passive_force_end_N", "exp_passive_force_end_N", "min_stiffness_ramp_N_per_mm",
    "rmse_ramp_N", "rmse_recovery_N", "status",
]  # fmt: skip


def trial_specs(
    *,
    models: Sequence[str] = common.MODELS,
    tendons: Sequence[str] = common.TENDONS,
    speeds: Sequence[int] | None = None,
    trials: Sequence[int] | None = None,
    rt_prestretch: str = "reference",
    quick: bool = False,
    **_: Any,
) -> list[dict[str, Any]]:
    """Every speed × trial × model × tendon × {active, static, passive} run.

    ``quick`` (unless speeds/trials are given) runs only 9 mm/s trial 3 (Fig. 9).
    """
    if rt_prestretch not in RT_PRESTRETCH:
        raise ValueError(f"rt_prestretch = {rt_prestretch!r}; allowed {', '.join(RT_PRESTRETCH)}")
    speeds = list(speeds or ((9,) if quick else SPEEDS_MM_PER_S))
    trials = list(trials or ((3,) if quick else TRIALS))
    specs = []
    for speed in speeds:
        for trial in trials:
            for tendon in tendons:
                for model in models:
                    if not common.can_run(REQUIRES, model, tendon):
                        continue
                    for kind in KINDS:
                        spec = {
                            "experiment": NAME, "version": common.PROTOCOL_VERSION,
                            "name": f"hl2002_{speed}mms_trial{trial}_{model}_{tendon}_{kind}",
                            "speed_mm_per_s": int(speed), "trial": int(trial), "model": model,
                            "tendon": tendon, "kind": kind, "output_rate_hz": OUTPUT_RATE_HZ,
                        }  # fmt: skip
                        if tendon == "rigid":
                            spec["rt_prestretch"] = rt_prestretch
                        specs.append(spec)
    return specs


def start_path_length_m(params: Any, kp: KeyPoints, tendon: str, rt_prestretch: str) -> float:
    """Path length at the ramp start (m): ℓ^M_AT(0.9607 ℓ_o) + L0 + tendon length.

    The tendon length is ℓ̃^T(F_nom/f_o) ℓ_s^T (pre-stretched to the nominal force) for the
    elastic tendon, and for the rigid tendon when ``rt_prestretch = "reference"``; else ℓ_s^T.
    """
    lat_nom_m = common.fiber_geometry(params, START_LENGTH_NORM)[0]
    f_norm = kp.nominal_force_N / common.model_of(params).max_isometric_force_N(params)
    stretched = tendon == "elastic" or rt_prestretch == "reference"
    return lat_nom_m + kp.length_start_mm * 1e-3 + common.tendon_length_m(params, f_norm, stretched)


def inputs(params: Any, spec: Mapping[str, Any]):
    """Time grid (s), path length (m), path velocity (m/s) and excitation of one run."""
    kp = KEY_POINTS[(int(spec["speed_mm_per_s"]), int(spec["trial"]))]
    n = round(kp.t_end_s * float(spec["output_rate_hz"])) + 1
    keys = [kp.ramp_start_s, kp.ramp_end_s, kp.stim_on_s, kp.stim_off_s,
            kp.ramp_start_s - BEFORE_RAMP_S]  # fmt: skip
    time_s = common.time_grid(0.0, kp.t_end_s, n, keys)
    p0 = start_path_length_m(params, kp, spec["tendon"], spec.get("rt_prestretch", "reference"))
    if spec["kind"] == "static":
        path, vel = np.full_like(time_s, p0), np.zeros_like(time_s)
    else:
        p1 = p0 + (kp.length_end_mm - kp.length_start_mm) * 1e-3
        path, vel = common.ramp(time_s, kp.ramp_start_s, kp.ramp_end_s, p0, p1)
    if spec["kind"] == "passive":
        exc: Any = 0.0
    else:
        exc = common.StepExcitation(1.0, kp.stim_on_s, kp.stim_off_s)
    return kp, time_s, path, vel, exc


def run_trial(spec: Mapping[str, Any]) -> TrialResult:
    """Simulate one run and compute its data-independent metrics."""
    p = common.cat_soleus(spec["model"], spec["tendon"])
    kp, time_s, path, vel, exc = inputs(p, spec)
    settings = common.model_settings(spec["model"], spec["tendon"], NAME)
    arrays = common.simulate_arrays(spec["model"], p, time_s, path, vel, exc,
                                    tendon=spec["tendon"], **settings)  # fmt: skip
    return TrialResult(row=trace_metrics(arrays, kp), arrays=arrays)


def trace_metrics(arrays: Mapping[str, np.ndarray], kp: KeyPoints) -> dict[str, float]:
    """Forces (N), stiffness (N/mm) and damping (N/(mm/s)) at the key points of one run."""
    t = np.asarray(arrays["time_s"], dtype=float)
    f = np.asarray(arrays["tendon_force_N"], dtype=float)
    k = np.asarray(arrays.get("musculotendon_stiffness_N_per_m", np.full_like(t, np.nan)))
    d = np.asarray(arrays.get("musculotendon_damping_Ns_per_m", np.full_like(t, np.nan)))
    ramp = (t >= kp.ramp_start_s) & (t <= kp.ramp_end_s)
    i_peak = int(np.argmax(f))
    i_kmin = int(np.flatnonzero(ramp)[np.argmin(k[ramp])]) if ramp.any() else 0
    return {
        "ramp_start_s": kp.ramp_start_s,
        "ramp_end_s": kp.ramp_end_s,
        "ramp_speed_mm_per_s": kp.slope_mm_per_s,
        "force_before_ramp_N": float(np.interp(kp.ramp_start_s - BEFORE_RAMP_S, t, f)),
        "force_ramp_end_N": float(np.interp(kp.ramp_end_s, t, f)),
        "force_peak_N": float(f[i_peak]),
        "time_peak_s": float(t[i_peak]),
        "force_end_N": float(f[-1]),
        "force_before_stim_off_N": float(np.interp(kp.stim_off_s - BEFORE_RAMP_S, t, f)),
        "min_stiffness_ramp_N_per_mm": float(k[i_kmin] / 1000.0),
        "time_min_stiffness_s": float(t[i_kmin]),
        "stiffness_ramp_start_N_per_mm": float(np.interp(kp.ramp_start_s, t, k) / 1000.0),
        "stiffness_ramp_end_N_per_mm": float(np.interp(kp.ramp_end_s, t, k) / 1000.0),
        "damping_ramp_start_Ns_per_mm": float(np.interp(kp.ramp_start_s, t, d) / 1000.0),
        "damping_ramp_end_Ns_per_mm": float(np.interp(kp.ramp_end_s, t, d) / 1000.0),
    }


def experiment_metrics(traces: Any, kp: KeyPoints, kind: str) -> dict[str, float]:
    """The same force key points computed on the experimental traces (N)."""
    t = traces.time_s
    f = {"active": traces.active_force_N, "static": traces.static_force_N,
         "passive": traces.passive_force_N}[kind]  # fmt: skip
    return {
        "exp_force_before_ramp_N": float(np.interp(kp.ramp_start_s - BEFORE_RAMP_S, t, f)),
        "exp_force_ramp_end_N": float(np.interp(kp.ramp_end_s, t, f)),
        "exp_force_peak_N": float(np.max(f)),
        "exp_force_end_N": float(f[-1]),
        "exp_force_before_stim_off_N": float(np.interp(kp.stim_off_s - BEFORE_RAMP_S, t, f)),
        "exp_passive_force_end_N": float(traces.passive_force_N[-1]),
    }


def rmse_N(t_model: np.ndarray, f_model: np.ndarray, t_exp: np.ndarray, f_exp: np.ndarray,
           t0: float, t1: float) -> float:  # fmt: skip
    """Root-mean-square difference (N) of the model force (interpolated at the experimental
    sample times) and the experimental force over [t0, t1]."""
    m = (t_exp >= t0) & (t_exp <= t1)
    if m.sum() < 2:
        return float("nan")
    diff = np.interp(t_exp[m], t_model, f_model) - f_exp[m]
    return float(np.sqrt(np.mean(diff**2)))


def read_reference(
    root: Path, specs: Sequence[Mapping[str, Any]]
) -> dict[tuple[int, int], HL2002Traces]:
    """The experimental traces of every (speed, trial) in ``specs``, from the folder ``root``.

    Parameters
    ----------
    root : Path
        Reference-data folder (:func:`vexatlab.refdata.reference_data_root`).
    specs : sequence of dict
        The trial specs (:func:`trial_specs`).

    Returns
    -------
    dict
        ``(speed_mm_per_s, trial) -> HL2002Traces``.

    Raises
    ------
    vexatlab.refdata.ReferenceDataError
        If a recording is missing or malformed (the message names the file).
    """
    keys = sorted({(int(s["speed_mm_per_s"]), int(s["trial"])) for s in specs})
    traces = {(speed, trial): hl2002_traces(speed, trial, root) for speed, trial in keys}
    for (speed, trial), tr in traces.items():
        # the comparison reads the trace at the record's start, its ramp, the stimulation end
        # and its last sample (the end force): a shorter trace would compare other instants
        kp = KEY_POINTS[(speed, trial)]
        half_sample = 0.5 / EXPERIMENT_RATE_HZ
        if tr.time_s[0] > half_sample or tr.time_s[-1] < kp.t_end_s - half_sample:
            from vexatlab.refdata import ReferenceDataError
            from vexatlab.refdata.herzog_leonard2002 import FILES, FOLDER

            raise ReferenceDataError(
                f"{root / FOLDER / FILES[speed]}: trial {speed} mm/s #{trial} covers "
                f"{tr.time_s[0]:g}-{tr.time_s[-1]:g} s; the protocol needs 0-{kp.t_end_s:g} s "
                "(a truncated trace)"
            )
    return traces


def compute_metrics(ctx: common.ExperimentContext, traces: Mapping) -> pd.DataFrame:
    """One row per run: our key numbers beside the experiment's, RMSE with reference data."""
    rows = [dict(r) for r in ctx.rows]
    by_key = {(r["speed_mm_per_s"], r["trial"], r["model"], r["tendon"], r["kind"]): r
              for r in rows}  # fmt: skip
    for r in rows:
        speed, trial = int(r["speed_mm_per_s"]), int(r["trial"])
        kp = KEY_POINTS[(speed, trial)]
        passive = by_key.get((speed, trial, r["model"], r["tendon"], "passive"), {})
        r["passive_force_end_N"] = passive.get("force_end_N", np.nan)
        static = by_key.get((speed, trial, r["model"], r["tendon"], "static"), {})
        r["enhancement_vs_static_N"] = (
            r.get("force_before_stim_off_N", np.nan) - static.get("force_before_stim_off_N", np.nan)
            if r["kind"] == "active" else np.nan
        )  # fmt: skip
        r["force_enhancement_end_N"] = (
            r.get("force_end_N", np.nan) - r["passive_force_end_N"]
            if r["kind"] == "active" else np.nan
        )  # fmt: skip
        exp: dict[str, float] = {}
        if (speed, trial) in traces:
            like_for_like = r["kind"] == "active" or trial == 3
            if like_for_like:
                exp = experiment_metrics(traces[(speed, trial)], kp, r["kind"])
        r |= exp
        if "exp_force_end_N" in exp and r["kind"] == "active":
            r["exp_force_enhancement_end_N"] = exp["exp_force_end_N"] - exp[
                "exp_passive_force_end_N"]  # fmt: skip
        arr = ctx.arrays(r) if (speed, trial) in traces else None
        if arr is not None and (r["kind"] == "active" or trial == 3):
            tr = traces[(speed, trial)]
            f_exp = {"active": tr.active_force_N, "static": tr.static_force_N,
                     "passive": tr.passive_force_N}[r["kind"]]  # fmt: skip
            r["rmse_ramp_N"] = rmse_N(arr["time_s"], arr["tendon_force_N"], tr.time_s, f_exp,
                                      kp.ramp_start_s, kp.ramp_end_s)  # fmt: skip
            r["rmse_recovery_N"] = rmse_N(arr["time_s"], arr["tendon_force_N"], tr.time_s,
                                          f_exp, kp.ramp_end_s, kp.stim_off_s)  # fmt: skip
    columns = [
        "name", "speed_mm_per_s", "trial", "model", "tendon", "kind", "rt_prestretch",
        "ramp_start_s", "ramp_end_s", "ramp_speed_mm_per_s",
        "force_before_ramp_N", "exp_force_before_ramp_N", "force_ramp_end_N",
        "exp_force_ramp_end_N", "force_peak_N", "exp_force_peak_N", "time_peak_s",
        "force_end_N", "exp_force_end_N", "passive_force_end_N", "exp_passive_force_end_N",
        "force_enhancement_end_N", "exp_force_enhancement_end_N", "force_before_stim_off_N",
        "exp_force_before_stim_off_N", "enhancement_vs_static_N",
        "min_stiffness_ramp_N_per_mm", "time_min_stiffness_s", "stiffness_ramp_start_N_per_mm",
        "stiffness_ramp_end_N_per_mm", "damping_ramp_start_Ns_per_mm",
        "damping_ramp_end_Ns_per_mm", "rmse_ramp_N", "rmse_recovery_N",
        "status", "error", "wall_s", "trial_id",
    ]  # fmt: skip
    return common.rows_frame(rows, columns)[columns]


def plot_trial(ctx: common.ExperimentContext, speed: int, trial: int, traces: Mapping):
    """Figs 9/17/18: length, force, stiffness and damping vs time of one trial."""
    plt = common.pyplot()
    kp = KEY_POINTS[(speed, trial)]
    fig, axes = plt.subplots(4, 1, figsize=(8, 11), sharex=True,
                             gridspec_kw={"height_ratios": [1, 2, 1.4, 1.4]})  # fmt: skip
    ax_l, ax_f, ax_k, ax_d = axes
    tr = traces.get((speed, trial))
    if tr is not None:
        ax_l.plot(tr.time_s, tr.active_length_mm, color="0.5", lw=1.5, label="experiment")
        ax_f.plot(tr.time_s, tr.active_force_N, color="0.35", lw=2.0, label="experiment: active")
        ax_f.plot(tr.time_s, tr.static_force_N, color="0.6", lw=1.5,
                  label="experiment: static (0 mm)")  # fmt: skip
        ax_f.plot(tr.time_s, tr.passive_force_N, color="0.8", lw=1.5,
                  label="experiment: passive (0→9 mm)")  # fmt: skip
    kmin = None
    path_drawn = False
    for r in ctx.ok_rows():
        if int(r["speed_mm_per_s"]) != speed or int(r["trial"]) != trial:
            continue
        arr = ctx.arrays(r)
        st = common.model_style(r["model"], r["tendon"])
        t = arr["time_s"]
        if r["kind"] == "active":
            ax_f.plot(t, arr["tendon_force_N"], color=st["color"], ls=st["ls"], lw=1.1,
                      label=f"{st['label']} active")  # fmt: skip
            ax_k.plot(t, arr["musculotendon_stiffness_N_per_m"] / 1000.0, color=st["color"],
                      ls=st["ls"], lw=1.1, label=st["label"])  # fmt: skip
            ax_d.plot(t, arr["musculotendon_damping_Ns_per_m"] / 1000.0, color=st["color"],
                      ls=st["ls"], lw=1.1, label=st["label"])  # fmt: skip
            path = arr.get("path_length_m")
            if path is not None and r["tendon"] == "elastic" and not path_drawn:
                # the path's length change is the same for every model: drawn once
                ax_l.plot(t, (path - path[0]) * 1e3 + kp.length_start_mm, color="k",
                          lw=0.8, ls=":", label="simulated path")  # fmt: skip
                path_drawn = True
            if kmin is None or r["min_stiffness_ramp_N_per_mm"] < kmin[1]:
                kmin = (r["time_min_stiffness_s"], r["min_stiffness_ramp_N_per_mm"])
        elif r["kind"] == "passive":
            ax_f.plot(t, arr["tendon_force_N"], color=st["color"], ls=st["ls"], lw=0.7,
                      alpha=0.7, label=f"{st['label']} passive")  # fmt: skip
    if kmin is not None and kmin[1] < 0:
        ax_k.annotate("Negative stiffness!", kmin, xytext=(kmin[0] + 0.8, kmin[1]),
                      arrowprops=dict(arrowstyle="->"), fontsize=8)  # fmt: skip
    for ax in axes:
        ax.axvspan(kp.ramp_start_s, kp.ramp_end_s, color="yellow", alpha=0.15, lw=0)
        ax.grid(alpha=0.3)
    ax_l.set_ylabel("length change (mm)")
    ax_f.set_ylabel("tendon force (N)")
    ax_k.set_ylabel("stiffness (N/mm)")
    ax_d.set_ylabel("damping (N/(mm/s))")
    ax_d.set_xlabel("time (s)")
    ax_k.axhline(0.0, color="k", lw=0.5)
    ax_l.legend(fontsize=7)
    ax_f.legend(fontsize=6, ncol=2)
    ax_k.legend(fontsize=6, ncol=2)
    ax_d.legend(fontsize=6, ncol=2)
    fig_name = FIGURE_OF_SPEED[speed] if trial == 3 else "no paper figure"
    ax_l.set_title(
        f"Herzog & Leonard 2002, {speed} mm/s, trial {trial} "
        f"({kp.length_start_mm:.1f}→{kp.length_end_mm:.1f} mm; {fig_name})"
    )
    fig.tight_layout()
    return common.save_figure(fig, ctx.out_dir / f"hl2002_{speed}mms_trial{trial}.png")


def finalize(ctx: common.ExperimentContext) -> common.Finalized:
    """Metrics, one figure per speed (trial 3, or the longest stretch run) and notes."""
    traces: dict[tuple[int, int], HL2002Traces] = ctx.reference
    metrics = compute_metrics(ctx, traces)
    figures, notes, summary = [], [], {}
    speeds = sorted({int(r["speed_mm_per_s"]) for r in ctx.rows})
    for speed in speeds:
        trial = max(int(r["trial"]) for r in ctx.rows if int(r["speed_mm_per_s"]) == speed)
        if any(int(r["speed_mm_per_s"]) == speed and int(r["trial"]) == trial
               for r in ctx.ok_rows()):  # fmt: skip
            path = plot_trial(ctx, speed, trial, traces)
            caption = (
                f"{speed} mm/s, trial {trial}: length, force, stiffness and damping vs time "
                f"({FIGURE_OF_SPEED[speed]} for trial 3)."
            )
            figures.append((path, caption))
    act = metrics[(metrics["kind"] == "active") & (metrics["status"] == "ok")]
    for _, r in act.iterrows():
        if int(r["trial"]) != 3:
            continue
        key = f"{int(r['speed_mm_per_s'])}mms/{r['model']}/{r['tendon']}"
        summary[key] = {
            c: float(r[c]) for c in ("force_ramp_end_N", "force_peak_N", "force_end_N",
                                     "force_enhancement_end_N", "enhancement_vs_static_N",
                                     "min_stiffness_ramp_N_per_mm",
                                     "rmse_ramp_N", "rmse_recovery_N")
        }  # fmt: skip
        notes.append(
            f"{key}: F ramp end {r['force_ramp_end_N']:.2f} N (exp {r['exp_force_ramp_end_N']:.2f})"
            f", F end {r['force_end_N']:.2f} N (exp {r['exp_force_end_N']:.2f}), enhancement "
            f"{r['force_enhancement_end_N']:.2f} N (exp {r['exp_force_enhancement_end_N']:.2f}),"
            f" active - static before stim off {r['enhancement_vs_static_N']:.2f} N,"
            f" min ramp stiffness {r['min_stiffness_ramp_N_per_mm']:.2f} N/mm"
            + (f", RMSE ramp/recovery {r['rmse_ramp_N']:.2f}/{r['rmse_recovery_N']:.2f} N"
               if np.isfinite(r["rmse_ramp_N"]) else "")
        )  # fmt: skip
    return common.Finalized(metrics=metrics, figures=figures, notes=notes, summary=summary)


def protocol(options: Mapping[str, Any]) -> dict[str, Any]:
    """Protocol settings for the manifest."""
    return {
        "key_points": {
            f"{s}mms_trial{t}": vars(kp) | {"slope_mm_per_s": kp.slope_mm_per_s}
            for (s, t), kp in KEY_POINTS.items()
        },  # fmt: skip
        "start_length_norm": START_LENGTH_NORM,
        "path_start": "l_AT(0.9607 lo) + L0 + lT(F_nom/fo) lsT",
        "rt_prestretch": options.get("rt_prestretch", "reference"),
        "rt_prestretch_meaning": "reference: the RT path includes the ET tendon stretch at "
        "F_nom (+~0.033 lo of CE); none: lsT",
        "output_rate_hz": OUTPUT_RATE_HZ,
        "solver": {
            f"{m}/{t}": common.model_settings(m, t, NAME)
            for m in options.get("models", common.MODELS)
            for t in common.TENDONS
            if common.can_run(REQUIRES, m, t)
        },  # fmt: skip
        "force_before_ramp": f"F(t0 - {BEFORE_RAMP_S} s)",
        "static_comparison": "the experimental static trace (F43/F51/F59) is at 0 mm; the "
        "simulated static run is at the trial's ramp-start length (spec Discrepancy 2): "
        "like-for-like only for trial 3",
        "enhancement_vs_static": f"active - static force at t_off - {BEFORE_RAMP_S} s",
        "rmse_windows": "ramp [t0, t1]; recovery [t1, t_off]; model interpolated at the 100 Hz "
        "experimental samples; static/passive only for trial 3 (like-for-like lengths)",
    }
