"""Bode-style plot of a frequency response: gain (N/mm), phase (deg), coherence^2."""

from __future__ import annotations

from typing import Any

import numpy as np


def plot_frf(
    frf: Any,
    axes: Any = None,
    band: Any = None,
    fit: Any = None,
    threshold: float = 0.67,
    max_freq_hz: float | None = None,
) -> Any:
    """Plot gain (N/mm, with confidence bounds), phase (deg) and coherence squared.

    Parameters
    ----------
    frf : FrequencyResponse
        H in N/m (plotted in N/mm).
    axes : sequence of 3 Axes, optional
        Target axes (gain, phase, coherence); a new 3x1 figure otherwise.
    band : Band, optional
        Shaded on all panels.
    fit : ImpedanceFit, optional
        Model response drawn over the band.
    threshold : float, default 0.67
        Coherence-squared threshold line.
    max_freq_hz : float, optional
        Upper x limit; default ``1.5 x`` the band's upper edge, or Nyquist.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(3, 1, figsize=(6.0, 7.0), sharex=True, constrained_layout=True)
    else:
        fig = axes[0].figure
    ax_g, ax_p, ax_c = axes
    f = frf.freq_hz
    ax_g.fill_between(
        f,
        frf.bounds.gain_lo / 1000.0,
        frf.bounds.gain_hi / 1000.0,
        color="C0",
        alpha=0.2,
        lw=0,
        label=f"{frf.bounds.level:.0%} bounds",
    )
    ax_g.plot(f, frf.gain / 1000.0, "C0", lw=1.0, label="H1")
    ax_p.plot(f, frf.phase_deg, "C0", lw=1.0)
    ax_c.plot(f, frf.coherence_sq, "C0", lw=1.0)
    ax_c.axhline(threshold, color="k", ls="--", lw=0.8, label=f"threshold {threshold:g}")
    ok_band = band is not None and getattr(band, "n_bins", 0) > 0
    if ok_band:
        for ax in axes:
            ax.axvspan(band.lo_hz, band.hi_hz, color="0.85", zorder=0)
    if fit is not None and ok_band:
        fb = np.linspace(band.lo_hz, band.hi_hz, 200)
        label = (
            f"K={fit.stiffness_N_per_m / 1000:.3g} N/mm, B={fit.damping_Ns_per_m / 1000:.3g} Ns/mm"
        )
        ax_g.plot(fb, fit.gain_N_per_m(fb) / 1000.0, "C3", lw=1.2, label=label)
        ax_p.plot(fb, np.degrees(fit.phase_rad(fb)), "C3", lw=1.2)
    hi = max_freq_hz
    if hi is None:
        hi = min(float(f[-1]), 1.5 * band.hi_hz) if ok_band else float(f[-1])
    ax_c.set_xlim(0.0, hi)
    sel = f <= hi
    if np.any(np.isfinite(frf.gain[sel])):
        ax_g.set_ylim(
            0.0,
            1.2
            * float(
                np.nanmax(
                    frf.bounds.gain_hi[sel]
                    if np.all(np.isfinite(frf.bounds.gain_hi[sel]))
                    else frf.gain[sel]
                )
            )
            / 1000.0
            + 1e-12,
        )
    ax_g.set_ylabel("Gain (N/mm)")
    ax_p.set_ylabel("Phase (deg)")
    ax_c.set_ylabel("Coherence²")
    ax_c.set_ylim(0.0, 1.05)
    ax_c.set_xlabel("Frequency (Hz)")
    ax_g.legend(frameon=False, fontsize=7)
    ax_c.legend(frameon=False, fontsize=7, loc="lower left")
    return fig
