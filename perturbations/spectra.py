"""Amplitude spectra of perturbation waveforms (paper Fig. 5B)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perturbations.errors import PerturbationInputError

FrequencyAxis = Literal["correct", "reference"]


def amplitude_spectrum(
    x: ArrayLike, fs_hz: float, frequency_axis: FrequencyAxis = "correct"
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Single-sided amplitude spectrum ``p = 2 |fft(x) / N|`` over bins ``0 .. N // 2``.

    Parameters
    ----------
    x : array_like, shape (N,)
        Signal (unit ``u``).
    fs_hz : float
        Sample rate in Hz (> 0).
    frequency_axis : {"correct", "reference"}, default "correct"
        ``"correct"``: ``f_m = m fs / N``. ``"reference"``: ``f_m = (m + 1) fs / N``, the
        one-bin-shifted axis against which the reference plots Fig. 5B (spec §1.5).

    Returns
    -------
    freq_hz : ndarray, shape (N // 2 + 1,)
    amplitude : ndarray, shape (N // 2 + 1,)
        In ``u``. The reference labels ``amplitude / max(amplitude)`` "Norm. Power".
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise PerturbationInputError(f"x: expected a 1-D signal of >= 2 samples, got {arr.shape}")
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise PerturbationInputError(f"fs_hz: got {fs_hz!r}, must be a finite number > 0")
    if frequency_axis not in ("correct", "reference"):
        raise PerturbationInputError(
            f"frequency_axis: got {frequency_axis!r}, allowed values are correct, reference"
        )
    n = arr.size
    amp = 2.0 * np.abs(np.fft.rfft(arr) / n)
    m = np.arange(amp.size, dtype=float)
    if frequency_axis == "reference":
        m = m + 1.0
    return m * fs_hz / n, amp


def minus_3db_frequency(freq_hz: ArrayLike, amplitude: ArrayLike, smooth_bins: int = 1) -> float:
    """Highest frequency (Hz) at which the (optionally smoothed) normalised amplitude is still
    ``>= 1/sqrt(2)`` of its maximum.

    Parameters
    ----------
    freq_hz, amplitude : array_like
        As returned by :func:`amplitude_spectrum`.
    smooth_bins : int, default 1
        Width of a moving-average applied to the amplitude before the search (1 = none);
        a single random realisation is ragged, so ~ 25 bins give a usable estimate.
    """
    f = np.asarray(freq_hz, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    if smooth_bins > 1:
        a = np.convolve(a, np.ones(smooth_bins) / smooth_bins, mode="same")
    a = a / np.max(a)
    above = np.nonzero(a >= 1.0 / np.sqrt(2.0))[0]
    return float(f[above[-1]])
