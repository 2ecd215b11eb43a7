"""Time-varying impedance by ensemble identification.

For a system whose impedance changes along a movement, repeat the movement many times with a
small random perturbation superimposed (realisations ``r = 1 .. R``, aligned in time) and
identify, at every time ``t``, a model across the realisations instead of along time (the
ensemble approach of Kearney, Hunter and co-workers; e.g. MacNeil, Kearney & Hunter 1992,
Ludvig & Perreault 2012):

1. deviations from the ensemble mean at each time: ``dx_r(t) = x_r(t) - mean_r x(t)``,
   likewise ``dv_r(t)`` (velocity) and ``dy_r(t)``; the mean trajectory (the movement itself
   and its mean force) drops out, only the response to the perturbation remains;
2. ordinary least squares across realisations of ``dy_r(t) = K(t) dx_r(t) + B(t) dv_r(t) +
   e_r(t)``; with ``window_samples = w > 0`` the samples ``t - w .. t + w`` of every
   realisation are pooled (a smoother estimate that assumes K and B constant over
   ``2 w + 1`` samples; shorter at the ends of the record);
3. ``VAF(t) = 1 - sum e^2 / sum dy^2`` over the pooled samples and standard errors from
   ``s^2 (A'A)^-1`` with ``s^2 = sum e^2 / (n - 2)`` (white residuals across realisations;
   pooled neighbouring samples are correlated, so with ``w > 0`` the errors are approximate).

Velocity: given, or the spectral derivative of each realisation
(:func:`sysid._derivative.spectral_derivative`, the straight line through the end points
removed first so that nothing wraps around), exact at every frequency below Nyquist for the
interior of the record. Central differences (``numpy.gradient``), used before, have the gain
``sin(2 pi f dt) / (2 pi f dt)``, and a perturbation's velocity has much of its power at high
frequency (``f^2`` times the length spectrum): for a 2nd-order Butterworth perturbation with a
40 Hz cut-off at 1 kHz they biased B by +6.7 %, where the spectral derivative is within 0.01 %
in the interior and within 1 % from the 10th sample of either end (3 % at the 3rd;
tests/test_sysid_user_recordings.py). A high-order (8th) central difference still gave +1.2 %.

Units are metadata: K(t) is in (unit of y) / (unit of x), B(t) in (unit of y) s / (unit of x).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from sysid._derivative import spectral_derivative
from sysid._validate import positive
from sysid.errors import SysIdInputError

ENSEMBLE_METHOD = (
    "least squares across realisations of y_r(t) - mean_r y(t) on x_r(t) - mean_r x(t) and "
    "xdot_r(t) - mean_r xdot(t) at every time (pooled over +-window_samples)"
)


@dataclass(frozen=True, eq=False)
class EnsembleImpedance:
    """Time-varying stiffness, damping and VAF from an ensemble of realisations.

    Attributes
    ----------
    time_s : ndarray, shape (N,)
        Sample times in s (``t0 + k / fs``).
    stiffness, damping : ndarray, shape (N,)
        K(t) and B(t) (see ``units``).
    stiffness_se, damping_se : ndarray, shape (N,)
        Their standard errors (the spread of the estimate).
    vaf : ndarray, shape (N,)
        Fraction of the output deviations explained at each time.
    n_realisations : int
    window_samples : int
        Half-width of the pooling window in samples (0: pointwise).
    units : dict
        ``{"stiffness": ..., "damping": ...}`` from the caller's x and y units.
    settings : dict
    """

    time_s: NDArray[np.float64] = field(repr=False)
    stiffness: NDArray[np.float64] = field(repr=False)
    damping: NDArray[np.float64] = field(repr=False)
    stiffness_se: NDArray[np.float64] = field(repr=False)
    damping_se: NDArray[np.float64] = field(repr=False)
    vaf: NDArray[np.float64] = field(repr=False)
    n_realisations: int
    window_samples: int
    units: dict[str, str]
    settings: dict[str, Any] = field(repr=False)

    def to_dataframe(self) -> pd.DataFrame:
        """``time_s, stiffness, damping, vaf, stiffness_se, damping_se``."""
        return pd.DataFrame(
            {
                "time_s": self.time_s,
                "stiffness": self.stiffness,
                "damping": self.damping,
                "vaf": self.vaf,
                "stiffness_se": self.stiffness_se,
                "damping_se": self.damping_se,
            }
        )

    def plot(self, axes: Any = None, label: str = "ensemble estimate") -> Any:
        """K(t), B(t) with +-1.96 se bands and VAF(t); returns the matplotlib Figure."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        if axes is None:
            fig, axes = plt.subplots(3, 1, figsize=(6.0, 7.0), sharex=True, constrained_layout=True)
        else:
            fig = axes[0].figure
        t = self.time_s
        for ax, v, se, name, unit in (
            (axes[0], self.stiffness, self.stiffness_se, "Stiffness", self.units["stiffness"]),
            (axes[1], self.damping, self.damping_se, "Damping", self.units["damping"]),
        ):
            ax.fill_between(t, v - 1.96 * se, v + 1.96 * se, color="C0", alpha=0.25, lw=0,
                            label="95 % band (±1.96 se)")  # fmt: skip
            ax.plot(t, v, "C0", lw=1.0, label=label)
            ax.set_ylabel(f"{name} ({unit})")
            ax.legend(frameon=False, fontsize=7)
        axes[2].plot(t, self.vaf, "C0", lw=1.0, label="VAF")
        axes[2].set_ylim(min(0.0, float(np.nanmin(self.vaf))), 1.05)
        axes[2].set_ylabel("VAF (fraction)")
        axes[2].set_xlabel("Time (s)")
        axes[2].legend(frameon=False, fontsize=7)
        return fig


def _as_ensemble(name: str, values: ArrayLike) -> NDArray[np.float64]:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SysIdInputError(
            f"{name}: not numeric; expected a (realisations, samples) array"
        ) from None
    if arr.ndim != 2:
        raise SysIdInputError(f"{name}: expected shape (realisations, samples), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SysIdInputError(f"{name}: NaN/inf values; all samples must be finite")
    return arr


def _moving_sum(a: NDArray[np.float64], w: int) -> NDArray[np.float64]:
    """Sum over ``t - w .. t + w`` (truncated at the ends) along the last axis."""
    if w == 0:
        return a
    c = np.concatenate([np.zeros(a.shape[:-1] + (1,)), np.cumsum(a, axis=-1)], axis=-1)
    n = a.shape[-1]
    hi = np.minimum(np.arange(n) + w + 1, n)
    lo = np.maximum(np.arange(n) - w, 0)
    return c[..., hi] - c[..., lo]


def ensemble_impedance(
    x: ArrayLike,
    y: ArrayLike,
    fs_hz: float,
    *,
    xdot: ArrayLike | None = None,
    window_samples: int = 0,
    t0_s: float = 0.0,
    x_unit: str = "m",
    y_unit: str = "N",
) -> EnsembleImpedance:
    """K(t), B(t) and VAF(t) of an ensemble of aligned realisations.

    Parameters
    ----------
    x : array_like, shape (R, N)
        Input of each realisation (e.g. length in m), aligned in time.
    y : array_like, shape (R, N)
        Output (e.g. force in N).
    fs_hz : float
        Sample rate in Hz.
    xdot : array_like, shape (R, N), optional
        Velocity (unit of x per s); default the spectral derivative of each realisation (see
        the module docstring).
    window_samples : int, default 0
        Half-width of the pooling window in samples (0: each time on its own).
    t0_s : float, default 0.0
        Time of the first sample (s).
    x_unit, y_unit : str, default "m", "N"
        Units of x and y, used only to label the result (K in y_unit/x_unit, B in
        y_unit s/x_unit).

    Returns
    -------
    EnsembleImpedance

    Raises
    ------
    SysIdInputError
        Shapes differ, fewer than 3 realisations per estimate, non-finite values.

    Examples
    --------
    >>> import numpy as np, sysid
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal((50, 100))
    >>> v = rng.standard_normal((50, 100))
    >>> k = np.linspace(100.0, 200.0, 100)
    >>> r = sysid.ensemble_impedance(x, k * x + 2.0 * v, 1000.0, xdot=v)
    >>> bool(np.allclose(r.stiffness, k)), bool(np.allclose(r.damping, 2.0))
    (True, True)
    """
    fs = positive("fs_hz", fs_hz)
    xa = _as_ensemble("x", x)
    ya = _as_ensemble("y", y)
    if ya.shape != xa.shape:
        raise SysIdInputError(f"y: shape {ya.shape} differs from x's {xa.shape}")
    n_r, n = xa.shape
    if n < 3:
        raise SysIdInputError(f"x: {n} samples per realisation, at least 3 needed")
    w = int(window_samples)
    if not (0 <= w < n):
        raise SysIdInputError(f"window_samples: got {window_samples!r}, must be in [0, {n - 1}]")
    if n_r * (2 * w + 1) < 3 or n_r < 2:
        raise SysIdInputError(
            f"x: {n_r} realisation(s); at least 3 (pooled) samples per time are needed"
        )
    if xdot is None:
        va = spectral_derivative(xa, fs, axis=1, end_line=True)
        velocity = "spectral derivative per realisation (end-point line removed)"
    else:
        va = _as_ensemble("xdot", xdot)
        if va.shape != xa.shape:
            raise SysIdInputError(f"xdot: shape {va.shape} differs from x's {xa.shape}")
        velocity = "given"
    dx = xa - xa.mean(axis=0)
    dv = va - va.mean(axis=0)
    dy = ya - ya.mean(axis=0)
    sxx = _moving_sum(np.sum(dx * dx, axis=0), w)
    svv = _moving_sum(np.sum(dv * dv, axis=0), w)
    sxv = _moving_sum(np.sum(dx * dv, axis=0), w)
    sxy = _moving_sum(np.sum(dx * dy, axis=0), w)
    svy = _moving_sum(np.sum(dv * dy, axis=0), w)
    syy = _moving_sum(np.sum(dy * dy, axis=0), w)
    n_times = _moving_sum(np.ones(n), w)  # each pooled time removed its ensemble mean
    n_pool = n_r * n_times
    det = sxx * svv - sxv**2
    tiny = np.finfo(float).eps * np.maximum(sxx * svv, np.finfo(float).tiny)
    singular = det <= tiny
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(singular, np.nan, (svv * sxy - sxv * svy) / det)
        b = np.where(singular, np.nan, (sxx * svy - sxv * sxy) / det)
        rss = np.maximum(syy - k * sxy - b * svy, 0.0)
        dof = np.maximum(n_pool - n_times - 2.0, 1.0)  # 2 parameters + the ensemble means
        s2 = rss / dof
        k_se = np.sqrt(s2 * svv / det)
        b_se = np.sqrt(s2 * sxx / det)
        vaf = np.where(syy > 0, 1.0 - rss / syy, np.nan)
    settings = {
        "method": ENSEMBLE_METHOD,
        "velocity": velocity,
        "window_samples": w,
        "n_realisations": n_r,
        "n_samples": n,
        "fs_hz": fs,
        "stderr": "s^2 (A'A)^-1, s^2 = RSS / (pooled samples - pooled times - 2); approximate "
        "with a window",
        "singular_times": int(singular.sum()),
    }
    return EnsembleImpedance(
        time_s=float(t0_s) + np.arange(n) / fs,
        stiffness=k,
        damping=b,
        stiffness_se=k_se,
        damping_se=b_se,
        vaf=vaf,
        n_realisations=n_r,
        window_samples=w,
        units={"stiffness": f"{y_unit}/{x_unit}", "damping": f"{y_unit} s/{x_unit}"},
        settings=settings,
    )
