"""Confidence bounds of Welch frequency-response and coherence estimates.

Random-error formulas of Bendat & Piersol, *Random Data: Analysis and Measurement
Procedures*, 4th ed. (Wiley, 2010), ch. 9 (statistical errors of coherence and
frequency-response function estimates), for ``n_d`` averaged segments:

- normalised random error of the gain: ``eps[|H|] = sqrt(1 - g2) / (|g| sqrt(2 n_d))``;
- standard deviation of the phase (rad): ``sigma[phi] = sqrt(1 - g2) / (|g| sqrt(2 n_d))``;
- normalised random error of the coherence: ``eps[g2] = sqrt(2) (1 - g2) / (|g| sqrt(n_d))``;
- joint (1 - alpha) confidence circle of the complex ``H`` of radius
  ``r = |H| sqrt( 2 / (2 n_d - 2) * F(2, 2 n_d - 2; 1 - alpha) * (1 - g2) / g2 )``
  (Goodman's F-distribution result, as given by Bendat & Piersol), giving gain bounds
  ``|H| -+ r`` and phase bounds ``phi -+ arcsin(r / |H|)``;
- coherence bounds from Fisher's z-transform: ``atanh(|g|)`` is approximately normal with
  bias ``1 / (2 (n_d - 1))`` and variance ``1 / (2 (n_d - 1))`` (Benignus 1969;
  Bendat & Piersol §9.2).

Here ``g2`` is the estimated coherence squared. Overlapping segments are not independent,
so taking ``n_d`` = number of segments is the usual approximation; pass another ``n_d``
(e.g. an effective number of averages) where that matters. Bias errors (leakage,
resolution) are not included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from sysid.errors import SysIdInputError


@dataclass(frozen=True, eq=False)
class ConfidenceBounds:
    """Confidence bounds at ``level`` for ``n_d`` averages (arrays over frequency bins).

    Attributes
    ----------
    level : float
        Confidence level (e.g. 0.95).
    n_d : float
        Number of averages used.
    gain_lo, gain_hi : ndarray
        Gain bounds in the unit of ``|H|`` (``gain_lo`` clipped at 0).
    phase_lo_rad, phase_hi_rad : ndarray
        Phase bounds in rad (``+-pi`` where the circle contains the origin).
    coherence_sq_lo, coherence_sq_hi : ndarray
        Coherence-squared bounds in [0, 1].
    gain_rel_error : ndarray
        Normalised random error of the gain (1 sigma, fraction).
    phase_std_rad : ndarray
        Standard deviation of the phase (1 sigma, rad).
    coherence_sq_rel_error : ndarray
        Normalised random error of the coherence squared (1 sigma, fraction).
    """

    level: float
    n_d: float
    gain_lo: NDArray[np.float64]
    gain_hi: NDArray[np.float64]
    phase_lo_rad: NDArray[np.float64]
    phase_hi_rad: NDArray[np.float64]
    coherence_sq_lo: NDArray[np.float64]
    coherence_sq_hi: NDArray[np.float64]
    gain_rel_error: NDArray[np.float64]
    phase_std_rad: NDArray[np.float64]
    coherence_sq_rel_error: NDArray[np.float64]


def frf_confidence(
    H: ArrayLike, coherence_sq: ArrayLike, n_d: float, level: float = 0.95
) -> ConfidenceBounds:
    """Confidence bounds of gain, phase and coherence squared.

    Parameters
    ----------
    H : array_like of complex
        Frequency-response estimate (any unit).
    coherence_sq : array_like
        Estimated coherence squared, in [0, 1].
    n_d : float
        Number of averaged segments (>= 1). With ``n_d < 2`` all bounds are NaN (a single
        segment gives a coherence of exactly 1 and no error estimate).
    level : float, default 0.95
        Confidence level, in (0, 1).

    Returns
    -------
    ConfidenceBounds
    """
    if not (0.0 < level < 1.0):
        raise SysIdInputError(f"confidence_level: got {level!r}, must be in (0, 1)")
    if not (np.isfinite(n_d) and n_d >= 1):
        raise SysIdInputError(f"n_d: got {n_d!r}, must be >= 1")
    h = np.asarray(H, dtype=complex)
    g2 = np.clip(np.asarray(coherence_sq, dtype=float), 0.0, 1.0)
    gain = np.abs(h)
    phase = np.angle(h)
    nan = np.full(gain.shape, np.nan)
    if n_d < 2:
        return ConfidenceBounds(level, float(n_d), *([nan] * 9))
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.sqrt(g2)
        rel = np.sqrt(1.0 - g2) / (g * np.sqrt(2.0 * n_d))
        coh_rel = np.sqrt(2.0) * (1.0 - g2) / (g * np.sqrt(n_d))
        dof = 2.0 * n_d - 2.0
        f_crit = stats.f.ppf(level, 2.0, dof)
        radius = gain * np.sqrt(2.0 / dof * f_crit * (1.0 - g2) / g2)
        gain_lo = np.maximum(gain - radius, 0.0)
        gain_hi = gain + radius
        ratio = radius / gain
        dphi = np.where(ratio < 1.0, np.arcsin(np.clip(ratio, 0.0, 1.0)), np.pi)
        phase_lo = np.where(ratio < 1.0, phase - dphi, -np.pi)
        phase_hi = np.where(ratio < 1.0, phase + dphi, np.pi)
        z = stats.norm.ppf(0.5 + level / 2.0)
        sd = 1.0 / np.sqrt(2.0 * (n_d - 1.0))
        zc = np.arctanh(np.clip(g, 0.0, 1.0 - 1e-15)) - sd**2
        coh_lo = np.tanh(np.maximum(zc - z * sd, 0.0)) ** 2
        coh_hi = np.tanh(np.maximum(zc + z * sd, 0.0)) ** 2
    return ConfidenceBounds(
        level=float(level),
        n_d=float(n_d),
        gain_lo=gain_lo,
        gain_hi=gain_hi,
        phase_lo_rad=phase_lo,
        phase_hi_rad=phase_hi,
        coherence_sq_lo=coh_lo,
        coherence_sq_hi=coh_hi,
        gain_rel_error=rel,
        phase_std_rad=rel,
        coherence_sq_rel_error=coh_rel,
    )
