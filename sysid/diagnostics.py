"""Checks of a user's recording that the reference's analysis does not make.

Small pure functions used by :func:`sysid.analyse_recording`; each returns plain data (and
the warning text, if any) and never raises on a bad recording, only on bad arguments.

- :func:`detrend_record` -- remove the record's mean or least-squares line (an absolute
  length, as a transducer reports it, carries an offset that leaks into the lowest Welch bins
  and into the VAF);
- :func:`clipping` -- samples stuck at the record's extreme (a saturated force transducer or
  position sensor): at least :data:`CLIP_MIN_FRACTION` of the samples, in at least
  :data:`CLIP_MIN_RUNS` separate runs, within :data:`CLIP_RTOL` of the range of the maximum or
  the minimum;
- :func:`segment_stationarity` -- whether the input's power is spread alike over the Welch
  segments (the segment jackknife of :func:`sysid.fit_intervals` assumes it is; a swept sine
  puts each frequency in one or two segments).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sysid._validate import choice
from sysid.errors import SysIdInputError

DETRENDS = ("none", "mean", "linear")

#: Welch per-segment detrending that goes with each record-level detrend
WELCH_DETREND = {"none": False, "mean": "constant", "linear": "linear"}

#: clipping: samples within CLIP_RTOL * (max - min) of an extreme count as "at the extreme"
CLIP_RTOL = 1e-6
#: clipping is reported when at least this fraction of the samples sits at one extreme ...
CLIP_MIN_FRACTION = 1e-3
#: ... in at least this many separate runs (a smooth signal's single peak is one run)
CLIP_MIN_RUNS = 2

#: stationarity: the median over band bins of mean_i(S_i^2) / mean_i(S_i)^2 over Welch
#: segments i. For a stationary Gaussian input each segment's periodogram is exponential and
#: the ratio is about 2 n / (n + 1) (1.75 for 7 segments; overlap raises it a little); a
#: deterministic stationary input (sines) gives about 1; a swept sine, whose power at a bin
#: lies in 1-2 of n segments, about n / 2 (3.5 for 7 segments, 10 for 20). Above this
#: value the input is called non-stationary.
STATIONARITY_MAX_RATIO = 2.6
#: fewest Welch segments for the stationarity check (fewer: not assessed)
STATIONARITY_MIN_SEGMENTS = 5


def detrend_record(
    v: ArrayLike, kind: str = "mean", fs_hz: float = 1.0
) -> tuple[NDArray[np.float64], dict[str, float]]:
    """Remove a record's mean or its least-squares straight line.

    Parameters
    ----------
    v : array_like, shape (N,)
        The signal (any unit ``u``).
    kind : {"none", "mean", "linear"}, default "mean"
        What to remove.
    fs_hz : float, default 1.0
        Sample rate in Hz, only to express the removed slope in ``u / s``.

    Returns
    -------
    detrended : ndarray, shape (N,)
    removed : dict
        ``{"mean": ...}`` (``u``) and, for "linear", ``"slope_per_s"`` (``u / s``; the line
        is ``mean + slope (t - t_mid)``); empty for "none".
    """
    choice("detrend", kind, DETRENDS)
    a = np.asarray(v, dtype=float)
    if kind == "none":
        return a.copy(), {}
    mean = float(a.mean())
    if kind == "mean":
        return a - mean, {"mean": mean}
    t = (np.arange(a.size) - (a.size - 1) / 2.0) / float(fs_hz)
    slope = float(t @ (a - mean) / (t @ t)) if a.size > 1 else 0.0
    return a - mean - slope * t, {"mean": mean, "slope_per_s": slope}


def _runs(mask: NDArray[np.bool_]) -> int:
    """Number of separate runs of True."""
    m = mask.astype(np.int8)
    return int(np.sum(np.diff(np.concatenate([[0], m])) == 1))


def clipping(name: str, v: ArrayLike) -> dict[str, Any] | None:
    """Samples stuck at the record's maximum or minimum (saturation), or None.

    Parameters
    ----------
    name : str
        The signal's name, used in the warning (e.g. ``"column 'force_N'"``).
    v : array_like, shape (N,)
        The signal as recorded.

    Returns
    -------
    dict or None
        ``{"signal", "side", "value", "fraction", "runs", "warning"}`` for the worse side
        when at least :data:`CLIP_MIN_FRACTION` of the samples (and at least 3) lie within
        :data:`CLIP_RTOL` of the range of one extreme in at least :data:`CLIP_MIN_RUNS`
        runs; None otherwise.
    """
    a = np.asarray(v, dtype=float)
    lo, hi = float(a.min()), float(a.max())
    tol = CLIP_RTOL * (hi - lo)
    if not hi > lo:
        return None
    worst = None
    for side, value, mask in (("maximum", hi, a >= hi - tol), ("minimum", lo, a <= lo + tol)):
        count = int(mask.sum())
        frac = count / a.size
        runs = _runs(mask)
        if count >= 3 and frac >= CLIP_MIN_FRACTION and runs >= CLIP_MIN_RUNS:
            if worst is None or frac > worst["fraction"]:
                worst = {"signal": name, "side": side, "value": value, "fraction": frac,
                         "runs": runs}  # fmt: skip
    if worst is not None:
        worst["warning"] = (
            f"{name}: {worst['fraction']:.2%} of the samples ({worst['runs']} separate runs) "
            f"sit at the record's {worst['side']} {worst['value']:.6g}: the signal looks "
            "clipped (a saturated sensor or amplifier); K and B from a clipped record are "
            "biased: re-record within the sensor's range or cut the clipped stretches"
        )
    return worst


def segment_stationarity(S_xx: ArrayLike) -> dict[str, Any]:
    """Whether the input's power at each band bin is spread alike over the Welch segments.

    Parameters
    ----------
    S_xx : array_like, shape (n_segments, n_bins)
        Per-segment input periodograms on the band bins
        (:func:`sysid.intervals.segment_periodograms`).

    Returns
    -------
    dict
        ``ratio`` (median over bins of ``mean_i S_i^2 / (mean_i S_i)^2``), ``max_ratio``
        (:data:`STATIONARITY_MAX_RATIO`), ``stationary`` (bool, or None with fewer than
        :data:`STATIONARITY_MIN_SEGMENTS` segments), ``n_segments``.
    """
    S = np.asarray(S_xx, dtype=float)
    if S.ndim != 2:
        raise SysIdInputError(f"S_xx: expected shape (segments, bins), got {S.shape}")
    n_seg = S.shape[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.mean(S**2, axis=0) / np.mean(S, axis=0) ** 2
    r = r[np.isfinite(r)]
    ratio = float(np.median(r)) if r.size else float("nan")
    stationary = None
    if n_seg >= STATIONARITY_MIN_SEGMENTS and np.isfinite(ratio):
        stationary = bool(ratio <= STATIONARITY_MAX_RATIO)
    return {"ratio": ratio, "max_ratio": STATIONARITY_MAX_RATIO, "stationary": stationary,
            "n_segments": int(n_seg)}  # fmt: skip
