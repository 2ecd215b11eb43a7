"""Figures 5, 6/16, 7 and 8 of the Kirsch 1994 study (spec kirsch1994.md §5.4), as PNG.

Figures are drawn on :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot, no GUI,
no global state). Missing inputs never raise: the figure is written with a note saying what is
missing, so that the report always has something to show. The Kirsch et al. (1994) overlays are
parsed by the caller and passed in (:class:`reports.kirsch_data.KirschData`); this module reads
no reference-data file.
"""

from __future__ import annotations

import math
import os
import re
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from reports import paper_values as pv
from reports._io import atomic_savefig
from reports.kirsch_data import KirschData

DPI = 150
MODEL_LABEL: dict[str, str] = {"vexat": "VEXAT", "hill": "Hill", "kirsch": "Kirsch et al."}
MODEL_COLOR: dict[str, str] = {"vexat": "tab:blue", "hill": "tab:red", "kirsch": "0.45"}
#: Colours for models without an entry in MODEL_COLOR (picked by a stable hash of the name).
EXTRA_COLORS: tuple[str, ...] = (
    "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:orange",
)  # fmt: skip
#: Models drawn first, in this order; any other model follows, sorted by name.
MODEL_ORDER: tuple[str, ...] = ("vexat", "hill")


def model_label(model: str) -> str:
    """The label of a model in figures (its name when it has no entry in MODEL_LABEL)."""
    return MODEL_LABEL.get(model, model)


def model_color(model: str, present=()) -> str:
    """The colour of a model in the figures. A model without an entry in MODEL_COLOR gets the
    EXTRA_COLORS entry of its rank among the other such models in ``present`` (the models of
    the study, so two of them never share a colour in one figure up to len(EXTRA_COLORS)),
    else one picked by a stable hash of its name."""
    if model in MODEL_COLOR:
        return MODEL_COLOR[model]
    others = sorted({str(m) for m in present} - set(MODEL_COLOR))
    if model in others:
        return EXTRA_COLORS[others.index(model) % len(EXTRA_COLORS)]
    return EXTRA_COLORS[zlib.crc32(model.encode()) % len(EXTRA_COLORS)]


def ordered_models(models) -> list[str]:
    """The distinct simulated models of ``models`` (no ``kirsch``), in drawing order."""
    present = {str(m) for m in models} - {"kirsch"}
    return [m for m in MODEL_ORDER if m in present] + sorted(present - set(MODEL_ORDER))
TENDON_SHORT: dict[str, str] = {"elastic": "ET", "rigid": "RT"}
FIG_FILES: dict[str, str] = {
    "fig5": "fig5_waveforms.png",
    "fig6": "fig6_frequency_response_elastic.png",
    "fig16": "fig16_frequency_response_rigid.png",
    "fig7": "fig7_stiffness_damping.png",
    "fig8": "fig8_vaf_bars.png",
}
_WAVE_COLUMN = re.compile(r"^length_(?P<amp>[0-9.]+)mm_(?P<bw>[0-9.]+)hz_m$")


def _figure(width_in: float, height_in: float) -> Figure:
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _note(ax: Axes, message: str) -> None:
    ax.text(0.5, 0.5, message, ha="center", va="center", transform=ax.transAxes, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])


def _legend(ax: Axes, loc: str) -> None:
    """A small frameless legend, only if something in ``ax`` is labelled."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(frameon=False, fontsize=6, loc=loc)


def placeholder(out_path: str | os.PathLike[str], title: str, message: str) -> Path:
    """Write a small PNG saying that a figure could not be drawn, and why."""
    fig = _figure(6.0, 2.0)
    ax = fig.subplots()
    ax.set_title(title, loc="left", fontsize=10)
    _note(ax, message)
    return atomic_savefig(out_path, fig, dpi=DPI)


# --------------------------------------------------------------------------------- Fig 5
def amplitude_spectrum(x_m: NDArray, fs_hz: float) -> tuple[NDArray, NDArray]:
    """Single-sided amplitude spectrum ``2 |fft(x)| / N`` over bins ``0 .. N // 2``."""
    n = x_m.size
    p = 2.0 * np.abs(np.fft.rfft(x_m)) / n
    return np.arange(p.size) * fs_hz / n, p


def fig5_waveforms(
    waveforms: pd.DataFrame | None,
    out_path: str | os.PathLike[str],
    window_s: float = 0.25,
    start_index: int = 180,
) -> Path:
    """Fig. 5: A, a ``window_s`` window of the largest-amplitude waveforms (mm); B, their
    amplitude spectra normalised to 1, with the -3 dB (1/sqrt 2) line.

    Parameters
    ----------
    waveforms : pandas.DataFrame or None
        ``waveforms.csv`` (``time_s``, ``length_<A>mm_<bw>hz_m``, ...). None -> a note.
    out_path : path-like
    window_s : float
        Length of panel A's window in s (from sample ``start_index``, 0.54 s in the paper).
    """
    title = "Fig. 5: perturbation waveforms"
    if waveforms is None or "time_s" not in waveforms.columns:
        return placeholder(out_path, title, "no waveforms.csv in the study directory")
    found = []
    for col in waveforms.columns:
        m = _WAVE_COLUMN.match(col)
        if m:
            found.append((float(m["amp"]), float(m["bw"]), col))
    if not found:
        return placeholder(out_path, title, "waveforms.csv has no length_<A>mm_<bw>hz_m column")
    amp = max(a for a, _, _ in found)
    chosen = sorted((f for f in found if f[0] == amp), key=lambda f: -f[1])
    time_s = waveforms["time_s"].to_numpy(dtype=float)
    fs_hz = 1.0 / float(np.median(np.diff(time_s)))
    n_win = max(2, int(round(window_s * fs_hz)) + 1)
    sl = slice(start_index, min(start_index + n_win, time_s.size))
    fig = _figure(9.0, 3.4)
    ax_a, ax_b = fig.subplots(1, 2)
    for _, bw, col in chosen:
        x_m = waveforms[col].to_numpy(dtype=float)
        ax_a.plot(time_s[sl], x_m[sl] * 1000.0, label=f"{bw:g} Hz")
        f_hz, p = amplitude_spectrum(x_m, fs_hz)
        ax_b.plot(f_hz, p / p.max() if p.max() > 0 else p, lw=0.8, label=f"{bw:g} Hz")
    ax_a.set(xlabel="Time (s)", ylabel="Length change (mm)")
    ax_a.set_title(f"A. {amp:g} mm perturbations", loc="left")
    ax_a.legend(frameon=False, fontsize=8)
    ax_b.axhline(1.0 / math.sqrt(2.0), color="k", ls="--", lw=0.8, label="-3 dB (1/\u221a2)")
    ax_b.set_xlim(-1.0, max(100.0, 1.1 * max(bw for _, bw, _ in chosen)))
    ax_b.set_yticks([0.0, 1.0 / math.sqrt(2.0), 1.0], ["0", "1/\u221a2", "1"])
    ax_b.set(xlabel="Frequency (Hz)", ylabel="Norm. amplitude (-)")
    ax_b.set_title("B. Normalised amplitude spectra", loc="left")
    ax_b.legend(frameon=False, fontsize=8)
    return atomic_savefig(out_path, fig, dpi=DPI)


# --------------------------------------------------------------------------- Fig 6 / 16
#: The protocol of Kirsch et al.'s Fig. 3 (the frequency-response example): 1.6 mm at 5 N.
FIG3_AMPLITUDE_MM = 1.6
FIG3_FORCE_N = 5.0


def load_trace(traces_dir: str | os.PathLike[str], trial_id: str) -> dict[str, NDArray] | None:
    """The arrays of ``traces/<trial_id>.npz``, or None if the file is absent or unreadable."""
    path = Path(traces_dir) / f"{trial_id}.npz"
    try:
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, KeyError):
        return None


def _rmse(x: NDArray, y: NDArray, ref: NDArray) -> float:
    """RMSE of ``y(x)`` against the digitised ``ref`` interpolated at ``x`` (inside its range)."""
    inside = (x >= ref[0, 0]) & (x <= ref[-1, 0])
    if not inside.any():
        return math.nan
    ref_y = np.interp(x[inside], ref[:, 0], ref[:, 1])
    return float(np.sqrt(np.mean((y[inside] - ref_y) ** 2)))


def _frequency_panels(
    axes: list[Axes],
    trial: pd.Series,
    trace: dict[str, NDArray] | None,
    fig3: Mapping[str, Mapping[float, NDArray]] | None,
) -> None:
    ax_t, ax_g, ax_p = axes
    bw = float(trial["bandwidth_hz"])
    name = f"{model_label(trial['model'])} {bw:g} Hz"
    if trace is None:
        for ax in axes:
            _note(ax, f"{name}: no trace")
        return
    t = trace["time_s"]
    win = (t >= 0.30) & (t <= 0.80)
    ax_t.plot(t[win], trace["force_N"][win], color="k", lw=1.0, label="model")
    ax_t.plot(t[win], trace["force_fit_N"][win], color="tab:orange", lw=0.8, label="K-B fit")
    k_n_per_mm = float(trial["stiffness_N_per_m"]) / 1000.0
    b_ns_per_mm = float(trial["damping_Ns_per_m"]) / 1000.0
    ax_t.text(
        0.02, 0.97,
        f"K {k_n_per_mm:1.1f} N/mm\n\u03b2 {b_ns_per_mm:1.3f} N s/mm\n"
        f"VAF {100 * float(trial['vaf']):1.0f}%",
        transform=ax_t.transAxes, va="top", fontsize=7,
    )  # fmt: skip
    ax_t.set(xlabel="Time (s)", ylabel="Force (N)")
    ax_t.set_title(name, loc="left", fontsize=9)
    ax_t.legend(frameon=False, fontsize=6, loc="lower right")
    lo, hi = (int(i) for i in trace["band_index"])
    f_hz = trace["freq_hz"][lo : hi + 1]
    gain = trace["gain_N_per_m"][lo : hi + 1] / 1000.0
    phase = np.degrees(trace["phase_rad"][lo : hi + 1])
    color = model_color(trial["model"])
    ax_g.plot(f_hz, gain, color=color, label="model")
    ax_p.plot(f_hz, phase, color=color, label="model")
    # the fitted spring-damper's own response, K + j 2 pi f beta, over the model's (paper Fig. 6)
    omega = 2.0 * np.pi * f_hz
    ax_g.plot(f_hz, np.hypot(k_n_per_mm, omega * b_ns_per_mm), color=color, ls=":", lw=1.2,
              label="K-B fit")  # fmt: skip
    ax_p.plot(f_hz, np.degrees(np.arctan2(omega * b_ns_per_mm, k_n_per_mm)), color=color,
              ls=":", lw=1.2, label="K-B fit")  # fmt: skip
    if fig3 is not None:
        for ax, kind, y, unit, fmt in (
            (ax_g, "gain", gain, "N/mm", "%1.2f"),
            (ax_p, "phase", phase, "\u00b0", "%1.1f"),
        ):
            ref = fig3.get(kind, {}).get(bw)
            if ref is None:
                continue
            shown = ref[(ref[:, 0] >= pv.KIRSCH_BAND_LO_HZ) & (ref[:, 0] <= bw)]
            ax.plot(shown[:, 0], shown[:, 1], color="0.5", ls="--", label="Kirsch Fig. 3")
            rmse = _rmse(f_hz, y, ref)
            ax.text(
                0.98, 0.03, f"RMSE {fmt % rmse} {unit}", transform=ax.transAxes,
                ha="right", fontsize=7,
            )  # fmt: skip
    ax_g.set(xlabel="Frequency (Hz)", ylabel="Gain (N/mm)")
    ax_g.set_ylim(0.0, max(8.0, 1.1 * float(np.nanmax(gain, initial=0.0))))
    ax_p.set(xlabel="Frequency (Hz)", ylabel="Phase (deg)")
    ax_p.set_ylim(min(0.0, float(np.nanmin(phase, initial=0.0))), 90.0)
    ax_g.legend(frameon=False, fontsize=6, loc="upper left")


def fig_frequency_response(
    trials: pd.DataFrame,
    traces_dir: str | os.PathLike[str],
    tendon: str,
    out_path: str | os.PathLike[str],
    fig3: Mapping[str, Mapping[float, NDArray]] | None = None,
) -> Path:
    """Fig. 6 (elastic) / Fig. 16 (rigid): the Fig.-3-fitted runs (1.6 mm, 5 N, 15 and 90 Hz).

    One row per model (VEXAT, Hill); for 15 and 90 Hz: force vs time (0.30-0.80 s) with the
    spring-damper fit and its K, beta, VAF; gain (N/mm) and phase (deg) over the analysis band,
    with Kirsch's Fig. 3 (4 Hz to bw) and the RMSE against it when ``fig3`` is given.

    Parameters
    ----------
    trials : pandas.DataFrame
        ``trials.csv``; the ``fit == "fig3"``, ``status == "ok"`` rows of ``tendon`` are used.
    traces_dir : path-like
        ``DIR/traces``.
    tendon : {"elastic", "rigid"}
    out_path : path-like
    fig3 : dict, optional
        :attr:`reports.kirsch_data.KirschData.fig3`.
    """
    number = 6 if tendon == "elastic" else 16
    title = f"Fig. {number}: frequency response, {tendon} tendon"
    ok = trials[(trials["tendon"] == tendon) & (trials["status"] == "ok")]
    sel = ok[ok["fit"] == "fig3"]
    # a model outside the paper's (which have Fig.-3 fits: VEXAT, Hill), e.g. the
    # spring-damper or a user's model, shows its 1.6 mm Fig.-12 trials at the force nearest
    # the Fig.-3 protocol's 5 N
    paper_models = {"vexat", "hill"}
    others = ok[(ok["fit"] == "fig12") & ~ok["model"].isin(set(sel["model"]) | paper_models)
                & np.isclose(ok["amplitude_mm"].astype(float), FIG3_AMPLITUDE_MM)]  # fmt: skip
    extra = []
    for _, group in others.groupby("model", sort=True):
        gap = (group["target_force_N"].astype(float) - FIG3_FORCE_N).abs()
        extra.append(group[np.isclose(gap, gap.min())])
    if extra:
        sel = pd.concat([sel, *extra], ignore_index=True)
        if not sel[sel["fit"] == "fig3"].empty:
            sel = sel[sel["bandwidth_hz"].astype(float).isin(
                set(sel.loc[sel["fit"] == "fig3", "bandwidth_hz"].astype(float)))]  # fmt: skip
    if sel.empty:
        return placeholder(out_path, title, f"no successful fig3 trials for the {tendon} tendon")
    models = ordered_models(sel["model"])
    bandwidths = sorted(set(sel["bandwidth_hz"].astype(float)))[:2]
    fig = _figure(15.0, 2.9 * len(models))
    axes = np.atleast_2d(fig.subplots(len(models), 3 * len(bandwidths)))
    nearest = "" if (sel["fit"] == "fig3").all() else (
        "; models without a Fig.-3 fit: their Fig.-12 trial at the force nearest 5 N")
    fig.suptitle(title + f" (1.6 mm, 5 N{nearest}; dotted: the fitted K-B response)",
                 fontsize=10)  # fmt: skip
    for i, model in enumerate(models):
        for j, bw in enumerate(bandwidths):
            panels = list(axes[i, 3 * j : 3 * j + 3])
            rows = sel[(sel["model"] == model) & np.isclose(sel["bandwidth_hz"], bw)]
            if rows.empty:
                for ax in panels:
                    _note(ax, f"{model_label(model)} {bw:g} Hz: no trial")
                continue
            trial = rows.sort_values("trial_id").iloc[0]
            trace = load_trace(traces_dir, str(trial["trial_id"]))
            _frequency_panels(panels, trial, trace, fig3)
            if trial["fit"] != "fig3" and trace is not None:
                panels[0].set_title(f"{model_label(model)} {bw:g} Hz, "
                                    f"{float(trial['target_force_N']):g} N", loc="left",
                                    fontsize=9)  # fmt: skip
    return atomic_savefig(out_path, fig, dpi=DPI)


# --------------------------------------------------------------------------------- Fig 7
def fig7_stiffness_damping(
    trials: pd.DataFrame,
    out_path: str | os.PathLike[str],
    fig12: Mapping[str, Mapping[str, NDArray]] | None = None,
    amplitude_mm: float = 0.8,
    bandwidth_hz: float = 35.0,
) -> Path:
    """Fig. 7: K (N/mm) and B (N s/mm) vs F_end (N) for ET (A, B) and RT (C, D).

    VEXAT and Hill fig12 trials at ``amplitude_mm``/``bandwidth_hz``; Kirsch Fig. 12 soleus
    and MG in grey when ``fig12`` (:attr:`reports.kirsch_data.KirschData.fig12`) is given. Each
    panel states the VAF range (min-max over forces) of each model. When ``trials`` holds
    several waveform seeds (a ``seed`` column), each model is drawn as its mean over the seeds
    at every force and a shaded 2.5-97.5 % band over the seeds (:func:`_spread_vs_force`),
    labelled as such in the legend.
    """
    title = f"Fig. 7: stiffness and damping vs force ({amplitude_mm:g} mm, {bandwidth_hz:g} Hz)"
    sel = trials[
        (trials["fit"] == "fig12")
        & (trials["status"] == "ok")
        & np.isclose(trials["amplitude_mm"].astype(float), amplitude_mm)
        & np.isclose(trials["bandwidth_hz"].astype(float), bandwidth_hz)
    ]
    if sel.empty:
        return placeholder(out_path, title, "no successful fig12 trials at this waveform")
    seeds = int(sel["seed"].nunique()) if "seed" in sel else 1
    if seeds > 1:
        title += f"; {seeds} waveform seeds: mean, 2.5-97.5 % band"
    fig = _figure(9.0, 6.5)
    axes = fig.subplots(2, 2)
    fig.suptitle(title, fontsize=10)
    letters = iter("ABCD")
    for i, tendon in enumerate(pv.TENDONS):
        for j, (column, kind, scale, ylabel) in enumerate(
            (
                ("stiffness_N_per_m", "K", 1e-3, "Stiffness K (N/mm)"),
                ("damping_Ns_per_m", "D", 1e-3, "Damping B (N s/mm)"),
            )
        ):
            ax = axes[i, j]
            if fig12 is not None:
                for muscle, marker in (("soleus", "o"), ("mg", "s")):
                    pts = fig12.get(kind, {}).get(muscle)
                    if pts is not None:
                        ax.scatter(
                            pts[:, 0], pts[:, 1], s=12, marker=marker, facecolor="none",
                            edgecolor="0.6", label=f"Kirsch Fig. 12 {muscle}",
                        )  # fmt: skip
            notes = []
            for model in ordered_models(sel["model"]):
                rows = sel[(sel["tendon"] == tendon) & (sel["model"] == model)]
                if rows.empty:
                    continue
                color = model_color(model, sel["model"])
                if seeds > 1:
                    _spread_vs_force(ax, rows, column, scale, color, model_label(model), seeds)
                else:
                    ax.scatter(
                        rows["nominal_force_N"], rows[column].astype(float) * scale, s=16,
                        color=color, label=model_label(model),
                    )  # fmt: skip
                vaf = 100.0 * rows["vaf"].astype(float)
                notes.append(f"{model_label(model)} VAF {vaf.min():.0f}-{vaf.max():.0f}%")
            if not notes:
                notes.append(f"no {tendon}-tendon model trials")
            ax.text(0.02, 0.97, "\n".join(notes), transform=ax.transAxes, va="top", fontsize=7)
            ax.set(xlabel="Force F_end (N)", ylabel=ylabel, xlim=(0.0, 12.5))
            ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
            ax.set_title(f"{next(letters)}. {tendon} tendon", loc="left", fontsize=9)
            _legend(ax, loc="lower right")
    return atomic_savefig(out_path, fig, dpi=DPI)


def force_spread(rows: pd.DataFrame, column: str, scale: float = 1.0) -> pd.DataFrame:
    """Per target force of one model's trials: the mean force (``force_N``) and, over the
    seeds, the mean, 2.5 % and 97.5 % quantiles (linear interpolation) and count of
    ``column * scale`` (columns ``force_N, mean, q025, q975, n_seeds``), sorted by force."""
    out = []
    for _, g in rows.groupby("target_force_N", sort=True):
        v = g[column].to_numpy(dtype=float) * scale
        v = v[np.isfinite(v)]
        if not v.size:
            continue
        lo, hi = np.quantile(v, [0.025, 0.975])
        out.append({"force_N": float(g["nominal_force_N"].astype(float).mean()),
                    "mean": float(v.mean()), "q025": float(lo), "q975": float(hi),
                    "n_seeds": int(v.size)})  # fmt: skip
    cols = ["force_N", "mean", "q025", "q975", "n_seeds"]
    return pd.DataFrame(out, columns=cols).sort_values("force_N", kind="mergesort")


def _spread_vs_force(
    ax: Axes, rows: pd.DataFrame, column: str, scale: float, color: str, label: str, seeds: int
) -> None:
    """A model's seed ensemble in Fig. 7: the mean over the seeds at each force (markers
    and line) and the 2.5-97.5 % band over the seeds (shaded)."""
    st = force_spread(rows, column, scale)
    ax.fill_between(st["force_N"], st["q025"], st["q975"], color=color, alpha=0.25, lw=0,
                    label=f"{label} 2.5-97.5 % over {seeds} seeds")  # fmt: skip
    ax.plot(st["force_N"], st["mean"], "o-", ms=3, lw=0.8, color=color,
            label=f"{label} mean over seeds")  # fmt: skip


# --------------------------------------------------------------------------------- Fig 8
#: The paper's bars; any other model of the summary adds its own (one per tendon it has).
BAR_SERIES: tuple[tuple[str, str], ...] = (
    ("kirsch", "elastic"),
    ("vexat", "elastic"),
    ("vexat", "rigid"),
    ("hill", "elastic"),
    ("hill", "rigid"),
)


def bar_series(summary: pd.DataFrame) -> list[tuple[str, str]]:
    """:data:`BAR_SERIES` plus a (model, tendon) bar for every other model in ``summary``."""
    series = list(BAR_SERIES)
    for model in ordered_models(summary["model"]):
        for tendon in pv.TENDONS:
            has = ((summary["model"] == model) & (summary["tendon"] == tendon)).any()
            if (model, tendon) not in series and has:
                series.append((model, tendon))
    return series
BAR_ROWS: tuple[tuple[str, str], ...] = (
    ("norm_stiffness_per_mm", "Norm. stiffness K/F (1/mm)"),
    ("norm_damping_s_per_mm", "Norm. damping \u03b2/F (s/mm)"),
    ("vaf_percent", "VAF (%)"),
)


def _bar_label(model: str, tendon: str) -> str:
    if model == "kirsch":
        return model_label(model)
    return f"{model_label(model)} {TENDON_SHORT[tendon]}"


def fig8_vaf_bars(
    summary: pd.DataFrame,
    out_path: str | os.PathLike[str],
    kirsch_points: pd.DataFrame | None = None,
    spread: pd.DataFrame | None = None,
) -> Path:
    """Fig. 8: bars of norm. stiffness, norm. damping and VAF (rows) at 15/35/90 Hz (columns).

    One group per amplitude; bars Kirsch, VEXAT ET, VEXAT RT, Hill ET, Hill RT (mean over
    forces) with min-max whiskers; the Kirsch VAF range 78-99 % is shaded. Kirsch K/F and
    beta/F whiskers come from ``kirsch_points`` (:attr:`reports.kirsch_data.KirschData.
    normalised`) when given; missing bars are left out.

    ``spread`` (a seed ensemble's :func:`reports.ensemble.ensemble_summary`): the model
    whiskers are instead the 2.5-97.5 % range over the seeds of the per-seed cell, and the
    legend says so (the bars stay the pooled means of ``summary``; Kirsch keeps min-max).
    """
    fig = _figure(12.0, 8.0)
    axes = fig.subplots(3, 3)
    seeds = int(spread["n_seeds"].max()) if spread is not None and len(spread) else 0
    if seeds > 1:
        fig.suptitle(f"Fig. 8: stiffness, damping and VAF (mean over {seeds} waveform seeds "
                     "and the forces; model whiskers 2.5-97.5 % over the seeds, Kirsch "
                     "min-max)", fontsize=10)  # fmt: skip
    else:
        fig.suptitle("Fig. 8: stiffness, damping and VAF (mean over forces, min-max)",
                     fontsize=10)  # fmt: skip
    series = bar_series(summary)
    width = 0.8 / len(series)
    x_amp = np.arange(len(pv.AMPLITUDES_MM), dtype=float)
    for i, (quantity, ylabel) in enumerate(BAR_ROWS):
        for j, bw in enumerate(pv.BANDWIDTHS_HZ):
            ax = axes[i, j]
            if quantity == "vaf_percent":
                lo, hi = pv.KIRSCH_VAF_RANGE_PERCENT
                ax.axhspan(lo, hi, color="0.9", zorder=0, label="Kirsch VAF 78-99%")
            for k, (model, tendon) in enumerate(series):
                mean, low, high = _bar_values(summary, kirsch_points, model, tendon, quantity, bw)
                if not np.isfinite(mean).any():
                    continue
                if seeds > 1 and model != "kirsch":
                    low, high = _seed_range(spread, model, tendon, quantity, bw)
                xs = x_amp + (k - (len(series) - 1) / 2) * width
                err = np.clip(np.nan_to_num(np.vstack([mean - low, high - mean])), 0.0, None)
                color = model_color(model, summary["model"])
                ax.bar(
                    xs, mean, width, yerr=err, capsize=2,
                    color=color, alpha=1.0 if tendon == "elastic" else 0.5,
                    label=_bar_label(model, tendon), error_kw={"lw": 0.7},
                )  # fmt: skip
            ax.set_xticks(x_amp, [f"{a:g} mm" for a in pv.AMPLITUDES_MM])
            ax.set_ylabel(ylabel)
            ax.set_xlabel("Amplitude")
            if quantity == "vaf_percent":
                ax.set_ylim(0.0, 100.0)
            if i == 0:
                ax.set_title(f"{'ABC'[j]}. {bw:g} Hz", loc="left", fontsize=9)
    if seeds > 1:
        from matplotlib.lines import Line2D

        ax = axes[2, 2]
        handles, labels = ax.get_legend_handles_labels()
        handles.append(Line2D([], [], color="k", marker="|", ms=8, lw=0))
        labels.append(f"whiskers: 2.5-97.5 % over {seeds} seeds (Kirsch: min-max)")
        ax.legend(handles, labels, frameon=False, fontsize=6, loc="lower right")
    else:
        _legend(axes[2, 2], loc="lower right")
    return atomic_savefig(out_path, fig, dpi=DPI)


def _seed_range(
    spread: pd.DataFrame, model: str, tendon: str, quantity: str, bw: float
) -> tuple[NDArray, NDArray]:
    """The 2.5 % and 97.5 % quantiles over the seeds of one bar series' cells, per
    amplitude (NaN where the ensemble has no such cell)."""
    low, high = (np.full(len(pv.AMPLITUDES_MM), np.nan) for _ in range(2))
    sel = spread[(spread["model"] == model) & (spread["tendon"] == tendon)
                 & (spread["quantity"] == quantity)
                 & np.isclose(spread["bandwidth_hz"].astype(float), bw)]  # fmt: skip
    for a, amp in enumerate(pv.AMPLITUDES_MM):
        rows = sel[np.isclose(sel["amplitude_mm"].astype(float), amp)]
        if not rows.empty:
            low[a], high[a] = float(rows.iloc[0]["q025"]), float(rows.iloc[0]["q975"])
    return low, high


def _bar_values(
    summary: pd.DataFrame,
    kirsch_points: pd.DataFrame | None,
    model: str,
    tendon: str,
    quantity: str,
    bw: float,
) -> tuple[NDArray, NDArray, NDArray]:
    mean, low, high = (np.full(len(pv.AMPLITUDES_MM), np.nan) for _ in range(3))
    for a, amp in enumerate(pv.AMPLITUDES_MM):
        rows = summary[
            (summary["model"] == model)
            & (summary["tendon"] == tendon)
            & np.isclose(summary["amplitude_mm"].astype(float), amp)
            & np.isclose(summary["bandwidth_hz"].astype(float), bw)
        ]
        if rows.empty:
            continue
        row = rows.iloc[0]
        mean[a] = row[quantity]
        low[a] = row[f"min_{quantity}"]
        high[a] = row[f"max_{quantity}"]
        if model == "kirsch" and kirsch_points is not None and quantity != "vaf_percent":
            pts = kirsch_points[
                (kirsch_points["quantity"] == quantity)
                & np.isclose(kirsch_points["amplitude_mm"], amp)
                & np.isclose(kirsch_points["bandwidth_hz"], bw)
            ]
            if not pts.empty:
                low[a], high[a] = pts.iloc[0]["min"], pts.iloc[0]["max"]
    return mean, low, high


# ------------------------------------------------------------------------------ all figures
def write_kirsch_figures(
    study_dir: str | os.PathLike[str],
    summary: pd.DataFrame,
    trials: pd.DataFrame,
    kirsch: KirschData | None = None,
    out_dir: str | os.PathLike[str] | None = None,
    workers: int | None = None,
    spread: pd.DataFrame | None = None,
) -> list[Path]:
    """Write Figs. 5, 6, 16, 7 and 8 for a study directory.

    Parameters
    ----------
    study_dir : path-like
        Holds ``waveforms.csv`` and ``traces/``.
    summary, trials : pandas.DataFrame
        ``summary.csv`` and ``trials.csv`` contents.
    kirsch : KirschData, optional
        Kirsch et al. (1994) digitised data, parsed by the caller: overlays Kirsch's Figs. 3
        and 12 and the Fig. 9/10 whiskers. None: the figures have no Kirsch overlay.
    out_dir : path-like, optional
        Where the PNGs go (default ``study_dir``).
    workers : int, optional
        Processes that draw the figures in parallel (default: the CPU count; 1: in this
        process).
    spread : pandas.DataFrame, optional
        A seed ensemble's :func:`reports.ensemble.ensemble_summary`: Fig. 8's model whiskers
        show the spread over the seeds (Fig. 7 finds the seeds in ``trials``).

    Returns
    -------
    list of Path
        The files written, in :data:`FIG_FILES` order.
    """
    study = Path(study_dir)
    out = Path(out_dir) if out_dir is not None else study
    out.mkdir(parents=True, exist_ok=True)
    fig3 = kirsch.fig3 if kirsch is not None else None
    fig12 = kirsch.fig12 if kirsch is not None else None
    points = kirsch.normalised if kirsch is not None else None
    wave_path = study / "waveforms.csv"
    waveforms = pd.read_csv(wave_path) if wave_path.is_file() else None
    traces = study / "traces"
    jobs = [
        (fig5_waveforms, (waveforms, out / FIG_FILES["fig5"])),
        (fig_frequency_response, (trials, traces, "elastic", out / FIG_FILES["fig6"], fig3)),
        (fig_frequency_response, (trials, traces, "rigid", out / FIG_FILES["fig16"], fig3)),
        (fig7_stiffness_damping, (trials, out / FIG_FILES["fig7"], fig12)),
        (
            fig8_vaf_bars,
            (summary, out / FIG_FILES["fig8"], points) + ((spread,) if spread is not None else ()),
        ),
    ]
    return _draw_all(jobs, workers)


def _draw_all(jobs, workers: int | None) -> list[Path]:
    """Run the figure functions, on ``workers`` processes when more than one (each figure
    is independent, and drawing is most of a report's time); results in ``jobs`` order.

    The figures are the same bytes either way: each is drawn by the same code from the same
    data, and Agg's PNG output carries no time stamp.
    """
    import multiprocessing

    if workers is None:
        workers = DEFAULT_WORKERS if DEFAULT_WORKERS is not None else (os.cpu_count() or 1)
    n = min(len(jobs), workers)
    if n <= 1 or multiprocessing.get_start_method(allow_none=True) not in (None, "fork"):
        return [f(*args) for f, args in jobs]
    from concurrent.futures import ProcessPoolExecutor

    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=n, mp_context=context) as pool:
        # the slowest first (Fig. 8's many panels, then Figs 6/16), so the workers finish
        # together
        order = sorted(range(len(jobs)), key=lambda i: _COST.get(jobs[i][0].__name__, 0),
                       reverse=True)  # fmt: skip
        futures = {i: pool.submit(jobs[i][0], *jobs[i][1]) for i in order}
        return [futures[i].result() for i in range(len(jobs))]


#: processes that draw a study's figures when the caller does not say (None: the CPU count)
DEFAULT_WORKERS: int | None = None

#: relative drawing time of the figure functions (measured on a full study)
_COST = {"fig8_vaf_bars": 5, "fig_frequency_response": 4, "fig7_stiffness_damping": 2,
         "fig5_waveforms": 1}  # fmt: skip
