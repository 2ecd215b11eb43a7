"""Variance accounted for (VAF), paper Eq. 25 (Millard et al. 2023; Kirsch et al. 1994).

``VAF = (var(y) - var(y - y_model)) / var(y)``: 1 for a perfect model, 0 for a model that
explains nothing, negative for a model worse than the mean. Offsets do not matter (the
variance removes the mean) and the ``N - 1`` normalisation cancels.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sysid._validate import as_signal
from sysid.errors import SysIdInputError


def vaf(y: ArrayLike, y_model: ArrayLike) -> float:
    """``(var(y) - var(y - y_model)) / var(y)`` (fraction; Eq. 25).

    Parameters
    ----------
    y : array_like
        Measured signal (e.g. force in N), finite, not constant.
    y_model : array_like
        Model prediction, same shape and unit.
    """
    ya = as_signal("y", y)
    ym = as_signal("y_model", y_model)
    if ya.shape != ym.shape:
        raise SysIdInputError(f"y_model: has {ym.size} samples, y has {ya.size}; must match")
    v = float(np.var(ya))
    if v == 0.0:
        raise SysIdInputError("y: constant signal (variance 0); VAF is undefined")
    return (v - float(np.var(ya - ym))) / v


def vaf_time(
    y: ArrayLike, x: ArrayLike, xdot: ArrayLike, fit: Any, xddot: ArrayLike | None = None
) -> float:
    """Time-domain VAF between ``y`` (N) and the fitted model driven by ``x`` (m), ``xdot`` (m/s).

    The reference (spec kirsch1994 §4.3) uses all samples and the same spectral ``xdot``
    that drove the simulation; ``y`` may carry any offset.

    Parameters
    ----------
    y : array_like
        Measured force in N.
    x, xdot : array_like
        Length change (m) and its derivative (m/s), same length as ``y``.
    fit : ImpedanceFit
    xddot : array_like, optional
        Acceleration (m/s^2), required when ``fit.mass_kg`` is not None.
    """
    return vaf(y, fit.time_response(x, xdot, xddot))


def vaf_gain(frf: Any, band: Any, fit: Any) -> float:
    """VAF of the model gain against the measured gain over the band bins (reference
    ``vafGain``; not used by the paper's tables)."""
    idx = np.asarray(band.indices if hasattr(band, "indices") else band, dtype=np.intp)
    f = np.asarray(frf.freq_hz)[idx]
    return vaf(np.abs(np.asarray(frf.H)[idx]), fit.gain_N_per_m(f))


def vaf_phase(frf: Any, band: Any, fit: Any) -> float:
    """VAF of the model phase against the measured phase (rad) over the band bins
    (reference ``vafPhase``)."""
    idx = np.asarray(band.indices if hasattr(band, "indices") else band, dtype=np.intp)
    f = np.asarray(frf.freq_hz)[idx]
    return vaf(np.angle(np.asarray(frf.H)[idx]), fit.phase_rad(f))
