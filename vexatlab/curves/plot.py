"""The curves figure (in the spirit of the paper's Figs 2 and 3)."""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import numpy as np

from vexatlab.curves.tabulate import CURVE_AXES, curve_domain, passive_decomposition

if TYPE_CHECKING:
    from vexatlab.params.muscle import MuscleParameters


def curves_figure_png(p: MuscleParameters, dpi: int = 120) -> bytes:
    """PNG bytes of a 2 × 3 panel figure of the curves of ``p`` (matplotlib "Agg").

    Panels: (a) active f^L (raw and Δ^L-calibrated) with passive f^PE; (b) f^V (raw and
    s^V-calibrated); (c) passive decomposition f^PE ≈ titin + ECM; (d) titin segments f1, f2;
    (e) tendon f^T with the stiffness curve k̂^T; (f) compressive element f^KE.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    if getattr(p, "opensim", None) is not None:
        return _opensim_figure_png(p, dpi)
    c = p.curves
    fig = Figure(figsize=(13.0, 7.6), layout="constrained")
    ax = fig.subplots(2, 3)
    fig.suptitle(f"{p.name}: curves")

    a = ax[0, 0]
    x = np.linspace(0.4, 1.8, 600)
    a.plot(x, c["active_force_length"](x), label="f^L")
    a.plot(x, c["active_force_length_calibrated"](x), "--", label="f^L calibrated (Δ^L)")
    a.plot(x, c["fiber_force_length"](x), label="f^PE passive")
    a.set_xlabel(CURVE_AXES["active_force_length"][0])
    a.set_ylabel("force [f_o^M]")
    a.set_ylim(-0.05, 1.6)
    a.set_title("(a) force-length")

    a = ax[0, 1]
    v = np.linspace(-1.1, 1.1, 600)
    a.plot(v, c["force_velocity"](v), label="f^V")
    a.plot(v, c["force_velocity_calibrated"](v), "--", label="f^V calibrated (s^V)")
    a.axvline(0.0, color="0.8", lw=0.8)
    a.set_xlabel(CURVE_AXES["force_velocity"][0])
    a.set_ylabel("force-velocity multiplier f^V [-]")
    a.set_title("(b) force-velocity")

    a = ax[0, 2]
    d = passive_decomposition(p)
    a.plot(d.fiber_length_norm, d.fiber_force_length_norm, lw=2.5, color="0.7", label="f^PE")
    a.plot(d.fiber_length_norm, d.total_force_norm, "k--", label="titin + ECM")
    a.plot(d.fiber_length_norm, d.titin_force_norm, label="titin (f^1 = f^2)")
    a.plot(d.fiber_length_norm, d.ecm_force_norm, label="ECM f^ECM(ℓ^M/2)")
    a.set_xlabel(CURVE_AXES["fiber_force_length"][0])
    a.set_ylabel("passive force [f_o^M]")
    a.set_title("(c) passive force: titin + ECM")

    a = ax[1, 0]
    for name, label in (("titin_proximal", "f^1 proximal (IgP + PEVK)"),
                        ("titin_distal", "f^2 distal (PEVK + IgD)")):
        xs = curve_domain(c[name].x_end, 400)
        a.plot(xs, c[name](xs), label=label)
    a.set_xlabel("titin segment length ℓ^1, ℓ^2 [ℓ_o^M]")
    a.set_ylabel("titin force [f_o^M]")
    a.set_title("(d) titin segments" + (" (WLC)" if p.use_wlc_titin else ""))

    a = ax[1, 1]
    xs = curve_domain(c["tendon_force_length"].x_end, 400, margin=0.3)
    a.plot(xs, c["tendon_force_length"](xs), label="f^T")
    a.set_xlabel(CURVE_AXES["tendon_force_length"][0])
    a.set_ylabel("tendon force f^T [f_o^M]")
    b = a.twinx()
    b.plot(xs, c["tendon_stiffness"](xs), "C1--", label="k̂^T (damping curve)")
    b.plot(xs, c["tendon_force_length"](xs, der=1), "C2:", label="df^T/dℓ̃^T")
    b.set_ylabel("tendon stiffness [f_o^M/ℓ_s^T]")
    b.legend(loc="lower right", fontsize=8, frameon=False)
    a.set_title("(e) tendon" + (" (unused: rigid tendon)" if p.tendon == "rigid" else ""))

    a = ax[1, 2]
    xs = curve_domain(c["compressive"].x_end, 400)
    a.plot(xs, c["compressive"](xs), label="f^KE")
    a.set_xlabel(CURVE_AXES["compressive"][0])
    a.set_ylabel(CURVE_AXES["compressive"][1])
    a.set_title("(f) compressive element")

    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(loc="upper left", fontsize=8, frameon=False)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def _opensim_figure_png(p: MuscleParameters, dpi: int) -> bytes:
    """The three panels of an OpenSim Millard muscle: f^L with f^PE, f^V, f^T with its slope."""
    from matplotlib.figure import Figure

    c = p.curves
    fig = Figure(figsize=(13.0, 3.9), layout="constrained")
    ax = fig.subplots(1, 3)
    fig.suptitle(f"{p.name}: OpenSim Millard 2012 curves (as run, after OpenSim's updates)")
    x = np.linspace(0.3, 1.9, 600)
    ax[0].plot(x, c["active_force_length"](x), label="f^L (ActiveForceLengthCurve)")
    ax[0].plot(x, c["fiber_force_length"](x), label="f^PE (FiberForceLengthCurve)")
    ax[0].set_xlabel(CURVE_AXES["active_force_length"][0])
    ax[0].set_ylabel("force [f_o^M]")
    ax[0].set_ylim(-0.05, 1.6)
    ax[0].set_title("(a) force-length")
    v = np.linspace(-1.1, 1.1, 600)
    ax[1].plot(v, c["force_velocity"](v), label="f^V (ForceVelocityCurve)")
    ax[1].axvline(0.0, color="0.8", lw=0.8)
    ax[1].set_xlabel(CURVE_AXES["force_velocity"][0])
    ax[1].set_ylabel("force-velocity multiplier f^V [-]")
    ax[1].set_title("(b) force-velocity")
    xs = curve_domain(c["tendon_force_length"].x_end, 400, margin=0.3)
    ax[2].plot(xs, c["tendon_force_length"](xs), label="f^T (TendonForceLengthCurve)")
    ax[2].set_xlabel(CURVE_AXES["tendon_force_length"][0])
    ax[2].set_ylabel("tendon force f^T [f_o^M]")
    b = ax[2].twinx()
    b.plot(xs, c["tendon_force_length"](xs, der=1), "C2:", label="df^T/dℓ̃^T")
    b.set_ylabel("tendon stiffness [f_o^M/ℓ_s^T]")
    b.legend(loc="lower right", fontsize=8, frameon=False)
    ax[2].set_title("(c) tendon" + (" (unused: rigid tendon)" if p.tendon == "rigid" else ""))
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper left", fontsize=8, frameon=False)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def curve_functions_figure_png(title: str, functions, table, dpi: int = 120) -> bytes:
    """PNG bytes of one panel per closed-form curve (``Model.curve_functions``), drawn from
    ``table`` (columns curve, x, value), with each curve's domain shaded."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.2 * len(functions), 3.0), layout="constrained")
    axes = fig.subplots(1, len(functions))
    for ax, fn in zip(np.atleast_1d(axes), functions, strict=True):
        part = table[table["curve"] == fn.name]
        ax.plot(part["x"], part["value"], color="C0", label=fn.name.replace("_", " "))
        ax.axvspan(*fn.domain, color="0.93", zorder=0, label="domain")
        ax.set_xlabel(fn.x_label)
        ax.set_ylabel(fn.value_label)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"{title}: normalised curves")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
