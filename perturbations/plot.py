"""The paper's Fig. 5: perturbation waveforms (A) and their normalised amplitude spectra (B)."""

from __future__ import annotations

from typing import Any

import numpy as np

from perturbations.spectra import amplitude_spectrum
from perturbations.waveforms import WaveformSet


def plot_waveforms(ws: WaveformSet, window_s: float = 0.25, start_index: int = 180) -> Any:
    """Two-panel figure in the spirit of Fig. 5 of Millard, Franklin & Herzog (2023).

    Parameters
    ----------
    ws : WaveformSet
    window_s : float, default 0.25
        Length of the time window of panel A, in s.
    start_index : int, default 180
        First sample of panel A (the reference plots samples 180..266, 0.54-0.80 s).

    Returns
    -------
    matplotlib.figure.Figure
        A: the waveforms of the largest amplitude (1.6 mm by default) in mm; B: their
        amplitude spectra normalised by their maxima, with the -3 dB (1/sqrt 2) line.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    amp = max(w.amplitude_mm for w in ws.waveforms)
    chosen = sorted(
        (w for w in ws.waveforms if np.isclose(w.amplitude_mm, amp)),
        key=lambda w: -w.bandwidth_hz,
    )
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(9.0, 3.4), constrained_layout=True)
    n_win = max(2, int(round(window_s * ws.fs_hz)) + 1)
    sl = slice(start_index, min(start_index + n_win, ws.time_s.size))
    for w in chosen:
        ax_a.plot(ws.time_s[sl], w.length_m[sl] * 1000.0, label=f"{w.bandwidth_hz:g} Hz")
        f, p = amplitude_spectrum(w.length_m, ws.fs_hz)
        ax_b.plot(f, p / p.max(), lw=0.8, label=f"{w.bandwidth_hz:g} Hz")
    ax_a.set_xlabel("Time (s)")
    ax_a.set_ylabel("Length change (mm)")
    ax_a.set_title(f"A. {amp:g} mm perturbations", loc="left")
    ax_a.legend(frameon=False, fontsize=8)
    ax_b.axhline(1.0 / np.sqrt(2.0), color="k", ls="--", lw=0.8, label="-3 dB")
    ax_b.set_xlim(-1.0, max(100.0, 1.1 * max(w.bandwidth_hz for w in chosen)))
    ax_b.set_yticks([0.0, 1.0 / np.sqrt(2.0), 1.0], ["0", "1/√2", "1"])
    ax_b.set_xlabel("Frequency (Hz)")
    ax_b.set_ylabel("Norm. amplitude")
    ax_b.set_title("B. Normalised amplitude spectra", loc="left")
    ax_b.legend(frameon=False, fontsize=8)
    return fig
