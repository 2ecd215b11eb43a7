"""Leonard, Joumaa & Herzog (2010): rabbit psoas myofibrils actively stretched to failure
(paper §3.3, Fig. 10, Appendix H).

Protocol (spec experiments.md (b), ``runLeonardJoumaaHerzog2010Simulations*.m``):

* Fibril model, rigid tendon (ℓ_o = 1 mm, f_o = 1 N, α = 0, ℓ_s^T = 0, v_max = 4.5 ℓ_o/s).
* Path ramp 1.0 -> 3.3786 ℓ_o (the mean active failure length) at 0.045455 ℓ_o/s
  (0.1 µm/s per 2.2 µm sarcomere), from 0.1 s to 52.430 s; time span [0, 54.33] s, 5400
  output samples (≈10 ms).
* Active run: u = 1 on [0, 52.330] s (off 0.1 s before the ramp ends); passive run: u = 0.
  Initial activation 0 (the excitation step starts at 1 µs, so that the simulator, which
  starts at a = u(t₀), starts at 0; with τ_A = 10 ms activation is complete long before the
  ramp).
* Solver rtol = atol = 1e-6, max step 1 ms; Hill fibre damping 0.01.

Models (default VEXAT and Hill; any registered model that has what :data:`REQUIRES` names and
a rigid tendon, else "not applicable" with the reason):

* a model with a titin-actin bond (capability ``titin_actin``: VEXAT) runs twice, with linear
  titin (``NAME-linear``: ``tunedRabbitPsoasFibril``, β_A = 975) and WLC titin (``NAME-wlc``:
  ``rabbitPsoasFibrilWLC``, β_A = 65), both with the ECM switched off (``scale_ecm = 0``);
* another model on the MuscleParameters schema (Hill) runs the fibril with its f^PE scaled in
  force so that f^PE(2.86) = 1.31 (the passive failure point; spec (b));
* a model on another schema with ``architecture_scaling`` (De Groote 2016) runs its own cat
  soleus curves rescaled to the fibril's architecture (ℓ_o, f_o, v_max; α = 0).

Metrics (spec (b) annotations):

* titin-actin bond slip-off: the first sample where L̃^A - (ℓ̃^1 + L̃^T12) ≤ 0, taken 10
  samples earlier; its CE length and force;
* WLC titin: the CE length where the titin contour length is reached,
  2(L_C^IgP + L_C^PEVK + L_C^IgD + L̃^T12 + L̃^IgD), and the force there;
* a model without titin (Hill): the longest CE length at which the active force exceeds 1e-2
  (and 1e-3) f_o (columns ``hill_active_end_*``);
* a metric a model cannot give (slip-off without a titin-actin bond) is NaN and its row's
  ``not_applicable`` column says why.

References
----------
Leonard TR, Joumaa V, Herzog W (2010). J Biomech 43:3063-3066.
Millard M, Franklin DW, Herzog W (2023). eLife 12:RP88344, §3.3, Fig. 10, Table 6.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pandas as pd

from vexatlab.experiments import common
from vexatlab.models import registry
from vexatlab.models.contract import not_applicable_reason
from vexatlab.params import MuscleParameters
from vexatlab.refdata.leonard2010 import FailurePoint, ljh2010_envelopes, ljh2010_failure_points
from vexatlab.study import TrialResult

NAME = "leonard-2010"
TITLE = "Leonard, Joumaa & Herzog 2010: myofibril stretched to failure (paper Fig. 10)"
DESCRIPTION = (
    "Rabbit psoas myofibril stretched from 1.0 to 3.38 lo at 0.045 lo/s, active and passive. "
    "The chosen models (default VEXAT with linear titin (beta_A 975) and WLC titin (beta_A 65), "
    "and the Hill model with the refitted passive curve). Forces and lengths normalised by fo "
    "and lo (data: 2.2 um, 200 kPa)."
)
#: What a model must have (:data:`vexatlab.models.contract.CAPABILITIES`), besides a rigid
#: tendon and a fibril parameter set (:func:`not_applicable`).
REQUIRES = frozenset({"activation", "muscle_architecture", "fiber_length", "fiber_force"})
TITIN_TYPES = ("linear", "wlc")
START_NORM = 1.0
END_NORM = 3.3786  # mean active failure length, 7.433 µm / 2.2 µm
SPEED_NORM_PER_S = 0.1 / 2.2  # 0.045455 lo/s
RAMP_START_S = 0.1
STRETCH_S = (END_NORM - START_NORM) / SPEED_NORM_PER_S  # 52.330 s
RAMP_END_S = RAMP_START_S + STRETCH_S
EXCITATION_OFF_S = STRETCH_S
T_END_S = STRETCH_S + 2.0  # 54.33 s
N_POINTS = 5400
QUICK_N_POINTS = 1400
SLIP_OFF_LOOKBACK_SAMPLES = 10
#: A rigid "tendon" of 1e-9 m (1e-6 ℓ_o), used in place of the fibril preset's ℓ_s^T = 0 and
#: added to the path. It is no longer needed. The compiled models divide by ℓ_s^T only with
#: an elastic tendon: the rigid-tendon branches set ℓ̃^T = 1 and ṽ^T = 0 (models/vexat.py,
#: models/hill.py, models/jacobians.py), so ℓ_s^T = 0 runs. Rerunning the quick protocol with
#: 0 gives the same metrics. Only the path and tendon-length outputs change (by 1e-9 m), and
#: one passive VEXAT force trace by ≤ 1e-14 N of rounding. The value is kept so that the
#: outputs stay as they were.
TENDON_SLACK_WORKAROUND_M = 1e-9
#: Hill active force levels (f/f_o) below which the force counts as gone; the rabbit f^L
#: Bézier tail is positive (tiny) up to its end knot 1.6997, so the level matters
HILL_ACTIVE_THRESHOLD_NORM = 1e-2
HILL_ACTIVE_FINE_THRESHOLD_NORM = 1e-3
#: passive failure point used to rescale the Hill f^PE (Leonard et al. 2010, Fig. 2)
PASSIVE_FAILURE = (2.86, 1.31)
#: the paper's values (§3.3 / Fig. 10): slip-off (length, force), contour length, Hill end
PAPER = {
    "vexat-linear": {"slip_off_length_norm": 3.38, "slip_off_force_norm": 5.14},
    "vexat-wlc": {"slip_off_length_norm": 1.99, "contour_length_norm": 2.32},
    "hill": {"hill_active_end_length_norm": 1.62},
}
#: failure points of the data (spec (b), means of the digitised bar ends)
FAILURE_MEANS = {"active": (3.3786, 5.14), "passive": (2.86, 1.31)}
SECTION_COLUMNS = [
    "name", "variant", "kind", "slip_off_length_norm", "paper_slip_off_length_norm",
    "slip_off_force_norm", "paper_slip_off_force_norm", "contour_length_norm",
    "paper_contour_length_norm", "contour_force_norm", "hill_active_end_length_norm",
    "paper_hill_active_end_length_norm", "max_force_norm", "force_at_passive_failure_norm",
    "status",
]  # fmt: skip


def variants_for(models: Sequence[str]) -> list[tuple[str, str, str | None]]:
    """(variant, model, titin curve type or None) of the requested models, in their order: a
    model with ``titin_actin`` gives ``NAME-linear`` and ``NAME-wlc``, any other ``NAME``."""
    out: list[tuple[str, str, str | None]] = []
    for model in dict.fromkeys(models):
        if "titin_actin" in registry.get(model).capabilities:
            out.extend((f"{model}-{titin}", model, titin) for titin in TITIN_TYPES)
        else:
            out.append((model, model, None))
    return out


def variant_of(variant: str) -> tuple[str, str | None]:
    """(model, titin curve type or None) of a variant name (:func:`variants_for`)."""
    for name, model, titin in variants_for(registry.names()):
        if name == variant:
            return model, titin
    raise ValueError(f"variant = {variant!r}; allowed: "
                     f"{', '.join(v for v, _, _ in variants_for(registry.names()))}")  # fmt: skip


def not_applicable(model: str, tendon: str) -> str | None:
    """Why a model cannot run the fibril (None if it can): its capabilities, its rigid tendon,
    and a fibril set (the MuscleParameters schema's rabbit psoas preset, or
    ``architecture_scaling``)."""
    spec = registry.get(model)
    reason = not_applicable_reason(spec, REQUIRES, "rigid")
    if reason is None and not (issubclass(spec.parameter_type, MuscleParameters)
                               or "architecture_scaling" in spec.capabilities):  # fmt: skip
        reason = not_applicable_reason(spec, {"architecture_scaling"})
    return reason


@functools.lru_cache(maxsize=8)
def parameters(variant: str):
    """The parameter set of a variant (see the module docstring)."""
    from vexatlab.presets import rabbit_psoas_fibril

    model, titin = variant_of(variant)
    spec = registry.get(model)
    if not issubclass(spec.parameter_type, MuscleParameters):
        arch = rabbit_psoas_fibril("wlc").architecture
        return spec.with_architecture(
            spec.default_parameters("rigid"),
            optimal_fiber_length_m=arch.optimal_fiber_length_m,
            max_isometric_force_N=arch.max_isometric_force_N,
            tendon_slack_length_m=TENDON_SLACK_WORKAROUND_M,
            pennation_angle_rad=arch.pennation_angle_rad,
            max_contraction_velocity_lo_per_s=arch.max_contraction_velocity_lo_per_s,
        )
    if titin is not None:
        p = rabbit_psoas_fibril(titin).replace(
            scale_ecm=0.0, tendon_slack_length_m=TENDON_SLACK_WORKAROUND_M
        )
        return p if p.model == model else p.replace(model=model)
    base = rabbit_psoas_fibril("wlc").replace(
        model=model, tendon_slack_length_m=TENDON_SLACK_WORKAROUND_M
    )
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
    return HillFibrilParameters(**fields, passive_force_scale=hill_passive_scale())


@dataclasses.dataclass(frozen=True)
class HillFibrilParameters(MuscleParameters):
    """The fibril set for the Hill model, with its f^PE scaled in force (spec (b)).

    No curve setting can express this scale: scaling the f^PE settings would also rescale
    the titin curves, and that construction then fails. So the scale is a field of its own,
    and :attr:`curves` applies it to the built f^PE. Being a field, it survives
    ``replace`` and pickling to a worker process (the curve mapping is not pickled; it is
    rebuilt from the fields).

    Attributes
    ----------
    passive_force_scale : float
        Factor on the f^PE values and slopes (> 0).
    """

    passive_force_scale: float = 1.0

    def __post_init__(self) -> None:
        scale = self.passive_force_scale
        if isinstance(scale, bool) or not (np.isfinite(scale) and scale > 0.0):
            raise ValueError(
                f"HillFibrilParameters.passive_force_scale = {scale!r}; allowed: a finite "
                "number > 0"
            )
        super().__post_init__()

    @functools.cached_property
    def curves(self) -> Mapping[str, Any]:
        """The fibril curves with f^PE scaled in force by :attr:`passive_force_scale`."""
        from vexatlab.curves.bezier import BezierCurve
        from vexatlab.params.curves import build_curves

        curves = dict(build_curves(self))
        fpe, scale = curves["fiber_force_length"], float(self.passive_force_scale)
        cp = np.array(fpe.control_points, dtype=float)
        cp[:, :, 1] *= scale
        curves["fiber_force_length"] = BezierCurve(
            cp,
            name="fiber_force_length",
            x_end=fpe.x_end,
            y_end=tuple(scale * y for y in fpe.y_end),
            dydx_end=tuple(scale * d for d in fpe.dydx_end),
        )
        return MappingProxyType(curves)


def hill_passive_scale() -> float:
    """Force scale applied to the fibril f^PE for the Hill model (Table 6: 0.31)."""
    from vexatlab.presets import rabbit_psoas_fibril

    fpe = rabbit_psoas_fibril("wlc").curves["fiber_force_length"]
    return PASSIVE_FAILURE[1] / float(fpe(PASSIVE_FAILURE[0]))


def trial_specs(
    *,
    models: Sequence[str] = common.MODELS,
    tendons: Sequence[str] = ("rigid",),
    quick: bool = False,
    **_: Any,
) -> list[dict[str, Any]]:
    """Active and passive runs of every variant of the requested models (rigid tendon)."""
    n = QUICK_N_POINTS if quick else N_POINTS
    specs = []
    for variant, model, titin in variants_for(models):
        if not_applicable(model, "rigid") is not None:
            continue
        for kind in ("active", "passive"):
            specs.append({
                "experiment": NAME, "version": common.PROTOCOL_VERSION,
                "name": f"ljh2010_{variant}_{kind}", "variant": variant, "model": model,
                "titin": titin, "tendon": "rigid", "kind": kind, "n_points": n,
            })  # fmt: skip
    return specs


def inputs(lo_m: float, n_points: int):
    """Output grid (s), path length (m) and velocity (m/s) of the stretch."""
    time_s = common.time_grid(0.0, T_END_S, n_points, [RAMP_START_S, RAMP_END_S, EXCITATION_OFF_S])
    path, vel = common.ramp(time_s, RAMP_START_S, RAMP_END_S, START_NORM * lo_m, END_NORM * lo_m)
    return time_s, path + TENDON_SLACK_WORKAROUND_M, vel


def run_trial(spec: Mapping[str, Any]) -> TrialResult:
    """Simulate one stretch and compute its annotations."""
    p = parameters(spec["variant"])
    lo_m = registry.get(spec["model"]).optimal_fiber_length_m(p)
    time_s, path, vel = inputs(lo_m, int(spec["n_points"]))
    exc = common.StepExcitation(1.0, 1e-6, EXCITATION_OFF_S) if spec["kind"] == "active" else 0.0
    settings = common.model_settings(spec["model"], "rigid", NAME)
    arrays = common.simulate_arrays(spec["model"], p, time_s, path, vel, exc,
                                    tendon=spec["tendon"], **settings)  # fmt: skip
    return TrialResult(row=annotations(spec, p, arrays), arrays=arrays)


def slip_off_index(actin_norm: float, t12_norm: float, titin1_norm: np.ndarray,
                   lookback: int = SLIP_OFF_LOOKBACK_SAMPLES) -> int | None:  # fmt: skip
    """Sample of the titin-actin bond slip-off (spec (b)): the first sample where
    L̃^A - (ℓ̃^1 + L̃^T12) ≤ 0, minus ``lookback`` samples; None if it never happens."""
    gap = actin_norm - (np.asarray(titin1_norm, dtype=float) + t12_norm)
    idx = np.nonzero(gap <= 0.0)[0]
    if idx.size == 0:
        return None
    return max(int(idx[0]) - lookback, 0)


def contour_length_norm(p: Any) -> float:
    """CE length (ℓ/ℓ_o) at which titin reaches its contour length:
    2 (L_C^IgP + L_C^PEVK + L_C^IgD + L̃^T12 + L̃^IgD)."""
    s = p.sarcomere
    free = s.igp_contour_length_norm + s.pevk_contour_length_norm + s.igd_free_contour_length_norm
    return 2.0 * (free + s.titin_fixed_length_norm)


def annotations(spec: Mapping[str, Any], p: Any, arrays: Mapping[str, np.ndarray]) -> dict:
    """Per-run metrics (module docstring)."""
    model = registry.get(spec["model"])
    lo_m = model.optimal_fiber_length_m(p)
    fo_N = model.max_isometric_force_N(p)
    lce = np.asarray(arrays["fiber_length_m"], dtype=float) / lo_m
    force = np.asarray(arrays["fiber_force_N"], dtype=float) / fo_N
    nan = float("nan")
    row: dict[str, Any] = {
        "max_force_norm": float(np.max(force)),
        "length_at_max_force_norm": float(lce[int(np.argmax(force))]),
        "force_end_of_ramp_norm": float(np.interp(RAMP_END_S, arrays["time_s"], force)),
        "force_at_passive_failure_norm": float(np.interp(PASSIVE_FAILURE[0], lce, force)),
        "slip_off_length_norm": nan,
        "slip_off_force_norm": nan,
        "contour_length_norm": nan,
        "contour_force_norm": nan,
        "hill_active_end_length_norm": nan,
        "hill_active_end_fine_length_norm": nan,
        "slip_off_time_s": nan,
        "not_applicable": "",
    }
    if "titin_actin" in model.capabilities:
        key = "state_titin1_length_half_m"
        if key not in arrays:
            raise common.SimulationError(f"the simulator table has no {key!r} column")
        l1 = np.asarray(arrays[key], dtype=float) / lo_m
        actin_norm, t12_norm = model.titin_actin_lengths_norm(p)
        i = slip_off_index(actin_norm, t12_norm, l1)
        if i is not None:
            row["slip_off_length_norm"] = float(lce[i])
            row["slip_off_force_norm"] = float(force[i])
            row["slip_off_time_s"] = float(arrays["time_s"][i])
        if spec["titin"] == "wlc":
            lc = contour_length_norm(p)
            row["contour_length_norm"] = lc
            if lce.max() >= lc:
                row["contour_force_norm"] = float(np.interp(lc, lce, force))
        return row
    row["not_applicable"] = (f"slip-off, contour length: not applicable: "
                             f"{not_applicable_reason(model, {'titin_actin'})}")  # fmt: skip
    if spec["kind"] == "active" and "active_fiber_force" in model.capabilities:
        active = np.asarray(arrays["active_force_N"], dtype=float) / fo_N
        for key, level in (
            ("hill_active_end_length_norm", HILL_ACTIVE_THRESHOLD_NORM),
            ("hill_active_end_fine_length_norm", HILL_ACTIVE_FINE_THRESHOLD_NORM),
        ):
            on = np.nonzero(active > level)[0]
            if on.size:
                row[key] = float(lce[int(on[-1])])
    return row


def read_reference(root: Path, specs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The Leonard et al. (2010) Fig. 2 data from the reference-data folder ``root``.

    Parameters
    ----------
    root : Path
        Reference-data folder (:func:`vexatlab.refdata.reference_data_root`).
    specs : sequence of dict
        The trial specs (unused: every run is compared with the same data).

    Returns
    -------
    dict
        ``"failure_points"`` (:func:`~vexatlab.refdata.leonard2010.ljh2010_failure_points`)
        and ``"envelopes"`` (:func:`~vexatlab.refdata.leonard2010.ljh2010_envelopes`).

    Raises
    ------
    vexatlab.refdata.ReferenceDataError
        If a file is missing or malformed (the message names it).
    """
    return {
        "failure_points": ljh2010_failure_points(root),
        "envelopes": ljh2010_envelopes(root),
    }


def compute_metrics(ctx: common.ExperimentContext) -> pd.DataFrame:
    """One row per run, with the paper's values beside ours (and the data's failure points)."""
    failure: dict[str, FailurePoint] = ctx.reference["failure_points"]
    rows = []
    for r in ctx.rows:
        r = dict(r)
        paper = PAPER.get(r["variant"], {}) if r["kind"] == "active" else {}
        for key in ("slip_off_length_norm", "slip_off_force_norm", "contour_length_norm",
                    "hill_active_end_length_norm"):  # fmt: skip
            r[f"paper_{key}"] = paper.get(key, float("nan"))
        mean = FAILURE_MEANS[r["kind"]]
        r["failure_length_norm"], r["failure_force_norm"] = mean
        fp = failure[r["kind"]]
        r |= {
            "data_failure_length_norm": fp.length_norm,
            "data_failure_length_sd_norm": fp.length_sd_norm,
            "data_failure_force_norm": fp.force_norm,
            "data_failure_force_sd_norm": fp.force_sd_norm,
        }
        rows.append(r)
    columns = [
        "name", "variant", "model", "titin", "kind", "slip_off_length_norm",
        "paper_slip_off_length_norm", "slip_off_force_norm", "paper_slip_off_force_norm",
        "contour_length_norm", "paper_contour_length_norm", "contour_force_norm",
        "hill_active_end_length_norm", "paper_hill_active_end_length_norm",
        "hill_active_end_fine_length_norm", "slip_off_time_s", "max_force_norm",
        "length_at_max_force_norm", "force_end_of_ramp_norm", "force_at_passive_failure_norm",
        "failure_length_norm", "failure_force_norm", "not_applicable", "status", "error",
        "wall_s", "trial_id",
    ]  # fmt: skip
    return common.rows_frame(rows, columns)


_COLORS = ("tab:blue", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:olive")


def _styles(rows: Sequence[Mapping[str, Any]]) -> dict[str, tuple[str, str]]:
    """variant -> (colour, label), in the order of the rows (the paper's colours for the
    default variants: VEXAT linear blue, VEXAT WLC green, Hill red)."""
    out = {}
    for r in rows:
        v = r["variant"]
        if v not in out and isinstance(r.get("titin", None) or "", str):
            titin = r.get("titin")
            title = registry.title(r["model"])
            label = f"{title} {'WLC' if titin == 'wlc' else 'linear'} titin" \
                if isinstance(titin, str) and titin else title  # fmt: skip
            out[v] = (_COLORS[len(out) % len(_COLORS)], label)
    return out


def plot(ctx: common.ExperimentContext, metrics: pd.DataFrame):
    """Fig. 10: force vs length with failure points and annotations; titin segment lengths."""
    plt = common.pyplot()
    fig, (ax, axt) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [3, 2]})
    styles = _styles(ctx.rows)
    limit = None
    env = ctx.reference["envelopes"]
    for kind, color in (("active", "0.6"), ("passive", "0.8")):
        lo_, hi_ = env[f"{kind}_lower"], env[f"{kind}_upper"]
        x = np.linspace(max(lo_[0, 0], hi_[0, 0]), min(lo_[-1, 0], hi_[-1, 0]), 200)
        ax.fill_between(x, np.interp(x, lo_[:, 0], lo_[:, 1]),
                        np.interp(x, hi_[:, 0], hi_[:, 1]), color=color, alpha=0.5,
                        lw=0, label=f"data {kind} ±SD (inset)")  # fmt: skip
    for kind, fp in ctx.reference["failure_points"].items():
        ax.errorbar([fp.length_norm], [fp.force_norm], xerr=[fp.length_sd_norm],
                    yerr=[fp.force_sd_norm], color="k", capsize=3, lw=1,
                    marker="+" if kind == "active" else "x", ms=9,
                    label=f"data {kind} failure (mean ± SD)")  # fmt: skip
    for r in ctx.ok_rows():
        arr = ctx.arrays(r)
        p = parameters(r["variant"])
        model = registry.get(r["model"])
        color, label = styles[r["variant"]]
        lo_m = model.optimal_fiber_length_m(p)
        fo_N = model.max_isometric_force_N(p)
        x = arr["fiber_length_m"] / lo_m
        y = arr["fiber_force_N"] / fo_N
        ls = "-" if r["kind"] == "active" else "--"
        ax.plot(x, y, ls=ls, color=color, lw=1.1, label=f"{label} ({r['kind']})")
        if np.isfinite(r.get("slip_off_length_norm", np.nan)) and r["kind"] == "active":
            ax.plot([r["slip_off_length_norm"]], [r["slip_off_force_norm"]], "*",
                    color=color, ms=12, mec="k")  # fmt: skip
            ax.annotate(f"slip-off {r['slip_off_length_norm']:.2f} lo",
                        (r["slip_off_length_norm"], r["slip_off_force_norm"]),
                        textcoords="offset points", xytext=(-70, 8), fontsize=7)  # fmt: skip
        if np.isfinite(r.get("contour_force_norm", np.nan)) and r["kind"] == "active":
            ax.plot([r["contour_length_norm"]], [r["contour_force_norm"]], "o",
                    color=color, mfc="none", ms=9)  # fmt: skip
            ax.annotate(f"contour length {r['contour_length_norm']:.2f} lo",
                        (r["contour_length_norm"], r["contour_force_norm"]),
                        textcoords="offset points", xytext=(5, -12), fontsize=7)  # fmt: skip
        if np.isfinite(r.get("hill_active_end_length_norm", np.nan)):
            ax.axvline(r["hill_active_end_length_norm"], color=color, lw=0.6, ls=":")
            ax.annotate(f"{label} f^L = 0 beyond {r['hill_active_end_length_norm']:.2f} lo",
                        (r["hill_active_end_length_norm"], 4.0), fontsize=7,
                        color=color)  # fmt: skip
        if "titin_actin" in model.capabilities and r["kind"] == "active":
            l1 = arr["state_titin1_length_half_m"] / lo_m
            l2 = 0.5 * x - l1 - p.sarcomere.titin_fixed_length_norm
            axt.plot(x, l1, color=color, lw=1.1,
                     label=f"{label}: " + r"$\ell^1$ (Z-line to PEVK bond)")  # fmt: skip
            axt.plot(x, l2, color=color, lw=1.1, ls="--",
                     label=f"{label}: " + r"$\ell^2$ (bond to IgD)")  # fmt: skip
            actin_norm, t12_norm = model.titin_actin_lengths_norm(p)
            limit = actin_norm - t12_norm
    if limit is not None:
        axt.axhline(limit, color="k", lw=0.7, ls=":", label=r"$L^A - L^{T12}$ (actin end)")
    ax.set_xlabel(r"CE length $\ell^M/\ell_o$ (–)  [data: SL / 2.2 µm]")
    ax.set_ylabel(r"CE force $f/f_o$ (–)  [data: stress / 200 kPa]")
    ax.set_xlim(0.9, 3.6)
    ax.set_ylim(-0.1, 7.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="upper left")
    axt.set_xlabel(r"CE length $\ell^M/\ell_o$ (–)")
    axt.set_ylabel(r"titin segment length (half sarcomere) $/\ell_o$ (–)")
    axt.set_title("active runs: titin segment lengths", fontsize=9)
    axt.grid(alpha=0.3)
    if limit is not None:  # a model with titin drew its segment lengths
        axt.legend(fontsize=6)
    fig.tight_layout()
    return common.save_figure(fig, ctx.out_dir / "leonard_2010.png")


def finalize(ctx: common.ExperimentContext) -> common.Finalized:
    """Metrics, the figure and the acceptance notes."""
    metrics = compute_metrics(ctx)
    figures = []
    if ctx.ok_rows():
        figures.append((plot(ctx, metrics), "Normalised CE force vs length (solid: active, "
                        "dashed: passive; *: bond slip-off, o: WLC contour length) and the "
                        "titin segment lengths of the active runs."))  # fmt: skip
    notes, summary = [], {}
    styles = _styles(ctx.rows)
    act = metrics[(metrics["kind"] == "active") & (metrics["status"] == "ok")]
    for _, r in act.iterrows():
        variant, label = r["variant"], styles[r["variant"]][1]
        paper = PAPER.get(variant, {})
        if isinstance(r["titin"], str) and r["titin"] == "linear":
            summary[variant] = {"slip_off": [float(r.slip_off_length_norm),
                                             float(r.slip_off_force_norm)]}  # fmt: skip
            cite = (f" (paper {paper['slip_off_length_norm']} lo, {paper['slip_off_force_norm']} "
                    "fo") if paper else " ("  # fmt: skip
            notes.append(
                f"{label}: bond slip-off at {r.slip_off_length_norm:.3f} lo "
                f"with {r.slip_off_force_norm:.3f} fo at t = {r.slip_off_time_s:.2f} s{cite}; "
                f"excitation off at {EXCITATION_OFF_S:.2f} s)."
            )
        elif isinstance(r["titin"], str) and r["titin"] == "wlc":
            summary[variant] = {"slip_off_length_norm": float(r.slip_off_length_norm),
                                "contour_length_norm": float(r.contour_length_norm)}  # fmt: skip
            cite = [f" (paper {paper[k]})" if k in paper else ""
                    for k in ("slip_off_length_norm", "contour_length_norm")]  # fmt: skip
            notes.append(f"{label}: bond slip-off at {r.slip_off_length_norm:.3f} lo{cite[0]}, "
                         f"contour length at {r.contour_length_norm:.3f} lo{cite[1]}.")  # fmt: skip
        else:
            summary[variant] = {"active_end_length_norm": float(r.hill_active_end_length_norm)}
            cite = (f"paper {paper['hill_active_end_length_norm']}; the f^L Bezier tail is "
                    "positive up to its end knot 1.700 lo" if paper else "")  # fmt: skip
            notes.append(
                f"{label}: no active force (> {HILL_ACTIVE_THRESHOLD_NORM:g} fo) beyond "
                f"{r.hill_active_end_length_norm:.3f} lo (> {HILL_ACTIVE_FINE_THRESHOLD_NORM:g} "
                f"fo: {r.hill_active_end_fine_length_norm:.3f} lo{'; ' if cite else ''}{cite}); "
                f"{r['not_applicable']}."
            )
    return common.Finalized(metrics=metrics, figures=figures, notes=notes, summary=summary)


def protocol(options: Mapping[str, Any]) -> dict[str, Any]:
    """Protocol settings for the manifest."""
    return {
        "ramp": {
            "start_norm": START_NORM,
            "end_norm": END_NORM,
            "speed_lo_per_s": SPEED_NORM_PER_S,
            "t_start_s": RAMP_START_S,
            "t_end_s": RAMP_END_S,
        },  # fmt: skip
        "excitation_active": f"1 on [1e-6, {EXCITATION_OFF_S:.3f}] s (initial activation 0)",
        "t_end_s": T_END_S,
        "n_points": QUICK_N_POINTS if options.get("quick") else N_POINTS,
        "solver": {
            v: common.model_settings(m, "rigid", NAME)
            for v, m, _ in variants_for(options.get("models", common.MODELS))
        },
        "titin_actin_models": "rabbit_psoas_fibril(titin).replace(scale_ecm=0.0)",
        "other_muscle_parameters_models": f"rabbit_psoas_fibril('wlc'), f^PE x "
        f"{hill_passive_scale():.6f} (f^PE(2.86) = 1.31)",
        "other_schemas": "the model's cat soleus with_architecture(the fibril's lo, fo, vmax; "
        f"alpha = 0; tendon slack {TENDON_SLACK_WORKAROUND_M} m)",
        "slip_off_rule": "first sample with L^A - (l^1 + L^T12) <= 0, minus 10 samples",
        "hill_active_threshold_norm": [HILL_ACTIVE_THRESHOLD_NORM, HILL_ACTIVE_FINE_THRESHOLD_NORM],
    }
