"""Closed-form ground truth for the sysid tests: y = K x + B xdot (+ M xddot), optionally delayed.

The input is one period of a band-limited random signal built in the frequency domain (random
phases, a Butterworth magnitude shape), so its derivatives, the output and any delay are
exact (multiplication by ``j omega``, ``exp(-j omega tau)`` bin by bin); nothing of
vexatlab or sysid is used to make the data.
"""

from __future__ import annotations

import numpy as np


def butterworth_input(
    n: int, fs_hz: float, cutoff_hz: float, rms: float, *, order: int = 2, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Spectrum ``X`` (rfft bins of a length-``n`` record) and the frequency axis (Hz).

    Bin magnitudes follow ``1 / sqrt(1 + (f / cutoff)^(2 order))`` times a Rayleigh draw,
    phases are uniform, DC and the Nyquist bin are zero; scaled so that ``irfft(X)`` has the
    given rms.
    """
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    shape = 1.0 / np.sqrt(1.0 + (f / cutoff_hz) ** (2 * order))
    X = shape * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    X[0] = 0.0
    if n % 2 == 0:
        X[-1] = 0.0
    x = np.fft.irfft(X, n)
    return X * (rms / np.std(x)), f


def system_output(
    X: np.ndarray,
    f_hz: np.ndarray,
    n: int,
    K: float,
    B: float,
    M: float = 0.0,
    delay_s: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x``, ``xdot`` and ``y = (K x + B xdot + M xddot)(t - delay)``, all exact."""
    s = 2j * np.pi * f_hz
    if n % 2 == 0:
        s[-1] = 0.0
    x = np.fft.irfft(X, n)
    xdot = np.fft.irfft(s * X, n)
    Y = (K + B * s + M * s**2) * np.exp(-s * delay_s) * X
    return x, xdot, np.fft.irfft(Y, n)


def record(
    K: float,
    B: float,
    M: float = 0.0,
    *,
    n: int = 8192,
    fs_hz: float = 1000.0,
    cutoff_hz: float = 40.0,
    rms_m: float = 1e-3,
    delay_s: float = 0.0,
    noise_rel: float = 0.0,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """A synthetic recording: ``time_s``, ``x_m``, ``xdot_m_per_s``, ``y_N`` (white output
    noise of ``noise_rel`` times the rms of the noise-free output)."""
    X, f = butterworth_input(n, fs_hz, cutoff_hz, rms_m, seed=seed)
    x, xdot, y = system_output(X, f, n, K, B, M, delay_s)
    if noise_rel:
        rng = np.random.default_rng(seed + 10_000)
        y = y + noise_rel * np.std(y) * rng.standard_normal(n)
    return {"time_s": np.arange(n) / fs_hz, "x_m": x, "xdot_m_per_s": xdot, "y_N": y}
