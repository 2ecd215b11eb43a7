"""Boundary validation helpers (raise :class:`sysid.SysIdInputError`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sysid.errors import SysIdInputError


def as_signal(name: str, values: ArrayLike, min_samples: int = 2) -> NDArray[np.float64]:
    """A finite 1-D float array of at least ``min_samples`` samples."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SysIdInputError(f"{name}: not numeric; expected a 1-D array of numbers") from None
    if arr.ndim != 1:
        raise SysIdInputError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    if arr.size < min_samples:
        raise SysIdInputError(f"{name}: has {arr.size} samples, at least {min_samples} needed")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = int(np.argmax(bad))
        raise SysIdInputError(
            f"{name}: {int(bad.sum())} NaN/inf sample(s) (first at index {first}, value "
            f"{arr[first]!r}); all samples must be finite"
        )
    return arr


def check_not_constant(name: str, arr: NDArray[np.float64]) -> None:
    """Reject zero-variance signals (their spectra and coherence are undefined)."""
    scale = max(float(np.max(np.abs(arr))), np.finfo(float).tiny)
    if float(np.std(arr)) <= 1e-12 * scale:
        raise SysIdInputError(
            f"{name}: constant signal (value {arr[0]!r}, variance 0); a varying signal is needed"
        )


def positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SysIdInputError(f"{name}: got {value!r}, must be a number > 0") from None
    if not (np.isfinite(v) and v > 0):
        raise SysIdInputError(f"{name}: got {value!r}, must be a finite number > 0")
    return v


def choice(name: str, value: str, allowed: Sequence[str]) -> str:
    if value not in allowed:
        raise SysIdInputError(f"{name}: got {value!r}, allowed values are {', '.join(allowed)}")
    return value


def fs_from_time(time_s: ArrayLike, rtol: float = 1e-3) -> float:
    """Sample rate (Hz) of a uniformly sampled, strictly increasing time vector.

    Parameters
    ----------
    time_s : array_like
        Sample times in s (>= 2 samples, finite).
    rtol : float, default 1e-3
        Largest allowed relative deviation of any step from the mean step.

    Returns
    -------
    float
        ``(N - 1) / (t[-1] - t[0])`` in Hz.
    """
    t = as_signal("time", time_s)
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise SysIdInputError(
            f"time: not strictly increasing at index {i + 1} ({t[i]!r} -> {t[i + 1]!r} s)"
        )
    mean_dt = (t[-1] - t[0]) / (t.size - 1)
    dev = np.abs(dt - mean_dt) / mean_dt
    if np.any(dev > rtol):
        i = int(np.argmax(dev))
        raise SysIdInputError(
            f"time: non-uniform sampling (step {dt[i]!r} s at index {i + 1} deviates "
            f"{dev[i]:.2%} from the mean step {mean_dt!r} s; allowed {rtol:.2%})"
        )
    return float(1.0 / mean_dt)
