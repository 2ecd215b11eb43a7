"""The spectral (FFT) time derivative used inside sysid.

:mod:`sysid` imports numpy, scipy and control only (ARCHITECTURE.md), so it cannot use
:func:`perturbations.spectral_derivative`; this is the one copy in sysid, the "correct"
variant of that function (bin ``m`` times ``j 2 pi m fs / N``, the Nyquist bin of an even
``N`` zeroed). It is exact for a periodic band-limited signal; for a record that does not start
and end at the same value, :func:`spectral_derivative` can first remove the straight line
through its end points (whose derivative, its slope, is added back), so that no jump wraps
around and rings.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def spectral_derivative(
    v: ArrayLike, fs_hz: float, *, axis: int = -1, end_line: bool = False
) -> NDArray[np.float64]:
    """Time derivative of real, uniformly sampled signals by ``j omega`` in the FFT domain.

    Parameters
    ----------
    v : array_like
        Signals (any unit ``u``), sampled along ``axis``.
    fs_hz : float
        Sample rate in Hz (> 0; not validated here, callers validate).
    axis : int, default -1
        Time axis.
    end_line : bool, default False
        Remove the straight line through the first and last sample before the FFT and add
        its slope back afterwards (for records that are not one period of a signal).

    Returns
    -------
    ndarray
        Derivative in ``u / s``, the shape of ``v``.
    """
    a = np.moveaxis(np.asarray(v, dtype=float), axis, -1)
    n = a.shape[-1]
    slope = np.zeros(a.shape[:-1] + (1,))
    if end_line and n > 1:
        slope = (a[..., -1:] - a[..., :1]) / ((n - 1) / fs_hz)
        a = a - a[..., :1] - slope * (np.arange(n) / fs_hz)
    spec = np.fft.rfft(a, axis=-1)
    s = 1j * 2.0 * np.pi * np.arange(spec.shape[-1]) * fs_hz / n
    if n % 2 == 0:
        s[-1] = 0.0
    d = np.fft.irfft(spec * s, n=n, axis=-1) + slope
    return np.moveaxis(d, -1, axis)


def spectral_delay(v: ArrayLike, fs_hz: float, delay_s: float) -> NDArray[np.float64]:
    """``v(t - delay_s)`` by the phase shift ``exp(-j omega delay)`` in the FFT domain.

    Parameters
    ----------
    v : array_like, shape (N,)
        Uniformly sampled real signal (treated as one period).
    fs_hz : float
        Sample rate in Hz.
    delay_s : float
        Delay in s (negative: an advance); any real value (fractions of a sample included).

    Returns
    -------
    ndarray, shape (N,)
    """
    a = np.asarray(v, dtype=float)
    n = a.size
    spec = np.fft.rfft(a)
    w = 2.0 * np.pi * np.arange(spec.size) * fs_hz / n
    shift = np.exp(-1j * w * delay_s)
    if n % 2 == 0:
        shift[-1] = np.cos(w[-1] * delay_s)  # a real Nyquist bin stays real
    return np.fft.irfft(spec * shift, n=n)
