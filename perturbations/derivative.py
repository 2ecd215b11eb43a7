"""Spectral (FFT) derivative of a sampled signal.

The Kirsch-protocol path velocity is the spectral derivative of the length waveform
(Millard, Franklin & Herzog 2023, reference code ``getPerturbationWaveforms.m``). The
reference implementation multiplies FFT bin ``m`` (0-based) by ``j 2 pi (m + 1) fs / N``
instead of ``j 2 pi m fs / N``, so its derivative is evaluated one bin (``fs / N``) too high
in frequency: the relative error is ``1 / m`` (about 4 % at 4 Hz, 1.1 % at 15 Hz for
``fs = 333 Hz``, ``N = 2048``). Both forms are available here; the correct one is the default.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perturbations.errors import PerturbationInputError

DerivativeVariant = Literal["correct", "reference"]
DERIVATIVE_VARIANTS: tuple[str, ...] = ("correct", "reference")


def spectral_derivative(
    x: ArrayLike,
    fs_hz: float,
    variant: DerivativeVariant = "correct",
) -> NDArray[np.float64]:
    """Time derivative of a real signal by multiplication with ``j omega`` in the FFT domain.

    Parameters
    ----------
    x : array_like, shape (N,)
        Uniformly sampled real signal (any unit ``u``), ``N >= 2``. The signal is treated as
        one period of a periodic signal, so it should start and end near the same value (the
        Kirsch waveforms start and end with zero padding).
    fs_hz : float
        Sample rate in Hz, ``> 0``. The reference uses the nominal ``fs = 333 Hz`` even though
        its time grid step is ``(N / fs) / (N - 1)``.
    variant : {"correct", "reference"}, default "correct"
        ``"correct"``: bin ``m`` is multiplied by ``j 2 pi m fs / N``, the Nyquist bin (even
        ``N``) is zeroed. ``"reference"``: the reference code's one-bin-shifted multiplier
        ``j 2 pi (m + 1) fs / N`` followed by MATLAB's ``ifft(..., 'symmetric')`` (which
        discards the upper half and the imaginary parts of the DC and Nyquist bins) and
        ``xdot(1) = 0``.

    Returns
    -------
    ndarray, shape (N,)
        Derivative in ``u / s``.

    Notes
    -----
    Python equivalent of the reference (spec kirsch1994 §1.4):
    ``irfft(rfft(x) * 1j * 2 * pi * (m + 1) * fs / N, n=N)``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(512) / 512.0
    >>> xdot = spectral_derivative(np.sin(2 * np.pi * 4 * t), 512.0)
    >>> bool(np.allclose(xdot, 2 * np.pi * 4 * np.cos(2 * np.pi * 4 * t)))
    True
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise PerturbationInputError(
            f"x: expected a 1-D signal with at least 2 samples, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise PerturbationInputError("x: contains NaN or inf samples; all samples must be finite")
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise PerturbationInputError(f"fs_hz: got {fs_hz!r}, must be a finite number > 0")
    if variant not in DERIVATIVE_VARIANTS:
        raise PerturbationInputError(
            f"variant: got {variant!r}, allowed values are {', '.join(DERIVATIVE_VARIANTS)}"
        )
    n = arr.size
    spectrum = np.fft.rfft(arr)
    m = np.arange(spectrum.size, dtype=float)
    if variant == "correct":
        s = 1j * 2.0 * np.pi * m * fs_hz / n
        if n % 2 == 0:
            s[-1] = 0.0  # the Nyquist component has no well-defined derivative
        return np.fft.irfft(spectrum * s, n=n)
    s = 1j * 2.0 * np.pi * (m + 1.0) * fs_hz / n
    xdot = np.fft.irfft(spectrum * s, n=n)
    xdot[0] = 0.0
    return xdot
