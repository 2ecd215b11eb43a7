"""The whole Kirsch-protocol analysis of one trial (spec kirsch1994 §3-§4) as one object."""

from __future__ import annotations

import functools
import importlib.metadata
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from sysid._validate import as_signal, check_not_constant, choice, positive
from sysid.band import (
    BAND_RULES,
    DEFAULT_POWER_FRACTION,
    INPUT_BANDWIDTH_RULE,
    Band,
    select_band,
)
from sysid.errors import SysIdInputError
from sysid.fit import MODELS, OBJECTIVES, ImpedanceFit, fit_spring_damper
from sysid.frf import FrequencyResponse, frequency_response, unit_slug
from sysid.intervals import INTERVAL_METHOD, ParameterIntervals, fit_intervals
from sysid.vaf import vaf, vaf_gain, vaf_phase


def _versions() -> dict[str, str]:
    """Versions of the libraries behind an analysis (a fresh dict each call)."""
    return dict(_installed_versions())


@functools.lru_cache(maxsize=1)
def _installed_versions() -> tuple[tuple[str, str], ...]:
    # importlib.metadata parses the installed METADATA files on every call (~9 ms for two
    # packages, 20 % of an analysis): read them once per process
    out = {"numpy": np.__version__}
    for pkg in ("scipy", "vexatlab"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover
            out[pkg] = "unknown"
    return tuple(out.items())


def _fft_derivative(v: np.ndarray, fs_hz: float) -> np.ndarray:
    """Spectral derivative (correct form) used for the mass model's acceleration."""
    n = v.size
    spec = np.fft.rfft(v)
    s = 1j * 2.0 * np.pi * np.arange(spec.size) * fs_hz / n
    if n % 2 == 0:
        s[-1] = 0.0
    return np.fft.irfft(spec * s, n=n)


@dataclass(frozen=True, eq=False)
class Analysis:
    """FRF, band, fit and VAF of one trial.

    Attributes
    ----------
    frf : FrequencyResponse
    band : Band
    fit : ImpedanceFit or None
        None when ``ok`` is False.
    vaf_time : float
        Time-domain VAF (Eq. 25), NaN without a fit.
    vaf_gain, vaf_phase : float
        VAF of gain and phase over the band, NaN without a fit.
    ok : bool
        False when no usable coherent band was found (or the fit failed).
    reason : str
        Why ``ok`` is False ("" otherwise).
    y_offset_N : float
        The value subtracted from y (``y[reference_index]``, or 0).
    settings : dict
        Every option (band rule, objective, model, Welch settings, versions, ...).
    intervals : ParameterIntervals or None
        Confidence intervals of K, B (and M) (:func:`sysid.fit_intervals`), when requested
        with ``intervals=True`` and a fit exists.
    """

    frf: FrequencyResponse
    band: Band
    fit: ImpedanceFit | None
    vaf_time: float
    vaf_gain: float
    vaf_phase: float
    ok: bool
    reason: str
    y_offset_N: float
    settings: dict[str, Any] = field(repr=False)
    intervals: ParameterIntervals | None = field(default=None, repr=False)

    @property
    def stiffness_N_per_m(self) -> float:
        """K (N/m), NaN without a fit."""
        return self.fit.stiffness_N_per_m if self.fit else float("nan")

    @property
    def damping_Ns_per_m(self) -> float:
        """B (N s/m), NaN without a fit."""
        return self.fit.damping_Ns_per_m if self.fit else float("nan")

    def to_dataframe(self) -> pd.DataFrame:
        """The FRF table (``frf.csv``) with an ``in_band`` column and, with a fit, the model
        gain and phase (``gain_model_<unit>``, ``phase_model_deg``; unit as in
        :meth:`FrequencyResponse.to_dataframe`)."""
        df = self.frf.to_dataframe()
        df["in_band"] = self.band.mask(df.shape[0])
        if self.fit is not None:
            df[f"gain_model_{unit_slug(self.frf.units['gain'])}"] = self.fit.gain_N_per_m(
                self.frf.freq_hz
            )
            df["phase_model_deg"] = np.degrees(self.fit.phase_rad(self.frf.freq_hz))
        return df

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the ``fit.json`` layout; NaN becomes None)."""

        def clean(v: Any) -> Any:
            if isinstance(v, float) and not np.isfinite(v):
                return None
            return v

        fit = self.fit
        d: dict[str, Any] = {
            "ok": self.ok,
            "reason": self.reason,
            "stiffness_N_per_m": clean(fit.stiffness_N_per_m) if fit else None,
            "damping_Ns_per_m": clean(fit.damping_Ns_per_m) if fit else None,
        }
        if self.settings["model"] == "spring-damper-mass":
            d["mass_kg"] = clean(fit.mass_kg) if fit else None
        d["stiffness_N_per_m_stderr"] = clean(fit.stiffness_stderr_N_per_m) if fit else None
        d["damping_Ns_per_m_stderr"] = clean(fit.damping_stderr_Ns_per_m) if fit else None
        if self.settings["model"] == "spring-damper-mass":
            d["mass_kg_stderr"] = clean(fit.mass_stderr_kg) if fit else None
        if self.settings.get("intervals"):
            if self.intervals is not None:
                d.update(self.intervals.to_dict())
            else:
                d.update(stiffness_ci95_N_per_m=None, damping_ci95_Ns_per_m=None)
        d.update(
            vaf=clean(self.vaf_time),
            vaf_gain=clean(self.vaf_gain),
            vaf_phase=clean(self.vaf_phase),
            band_hz=[clean(self.band.lo_hz), clean(self.band.hi_hz)],
            band_upper_limit_source=self.band.hi_source,
            input_bandwidth_hz=clean(self.band.input_bandwidth_hz),
            band_warning=self.band.warning,
            band_indices=[self.band.lo_index, self.band.hi_index],
            n_band_bins=self.band.n_bins,
            n_segments=self.frf.n_segments,
            y_offset_N=self.y_offset_N,
            optimizer=(
                {
                    "success": fit.success,
                    "message": fit.message,
                    "nfev": fit.nfev,
                    "initial": fit.initial,
                }
                if fit
                else None
            ),
            settings=self.settings,
        )
        return d

    def plot(self, ax: Any = None) -> Any:
        """Bode-style figure with band shading and the fitted model."""
        return self.frf.plot(
            ax=ax, band=self.band, fit=self.fit, threshold=self.settings["threshold"]
        )


def analyse(
    x: ArrayLike,
    y: ArrayLike,
    xdot: ArrayLike,
    fs_hz: float,
    bandwidth_hz: float | str | None,
    *,
    lo_hz: float = 4.0,
    band_rule: str = "reference",
    threshold: float = 0.67,
    objective: str = "reference",
    model: str = "spring-damper",
    reference_index: int | None = 99,
    xddot: ArrayLike | None = None,
    margin_hz: float = 1.0,
    power_fraction: float = DEFAULT_POWER_FRACTION,
    intervals: bool = False,
    **welch_settings: Any,
) -> Analysis:
    """The reference's per-trial analysis: FRF, band, spring-damper fit and VAF.

    Steps (spec kirsch1994 §3-§4): ``y <- y - y[reference_index]`` (MATLAB's
    ``tendonForce(100)``), H1 and coherence with MATLAB-parity Welch settings, band
    selection, fit, time-domain VAF over all samples with the given ``xdot``.

    Parameters
    ----------
    x : array_like
        Length change in m (the full record, paddings included).
    y : array_like
        Force in N.
    xdot : array_like
        Velocity in m/s used by the VAF model (the reference uses the same spectral
        derivative that drove the simulation).
    fs_hz : float
        Sample rate in Hz (the reference uses the nominal 333 Hz).
    bandwidth_hz : float, "nyquist" or None
        Upper band limit in Hz (the perturbation bandwidth); "nyquist": the highest bin;
        None: the input's power bandwidth, :func:`sysid.input_bandwidth` (the lowest
        frequency below which ``power_fraction`` of the input power at ``f >= lo_hz`` lies;
        see :mod:`sysid.band`). Without it the band would end only where the coherence
        drops, which on a low-noise recording is far above the input's bandwidth.
    lo_hz : float, default 4.0
        Lower band limit in Hz.
    band_rule : {"reference", "paper"}, default "reference"
    threshold : float, default 0.67
        Coherence-squared threshold.
    objective : {"reference", "least-squares"}, default "reference"
    model : {"spring-damper", "spring-damper-mass"}, default "spring-damper"
    reference_index : int or None, default 99
        0-based sample subtracted from y (99 = MATLAB sample 100 = ``round(padding / 2)``);
        None subtracts nothing.
    xddot : array_like, optional
        Acceleration (m/s^2) for the mass model's VAF; default the spectral derivative of
        ``xdot``.
    margin_hz : float, default 1.0
        Widening of the band limits by the reference rule.
    power_fraction : float, default 0.9
        Input-power fraction of the default upper band limit.
    intervals : bool, default False
        Also compute 95 % confidence intervals of the fitted parameters by the
        overlap-corrected segment jackknife of :func:`sysid.fit_intervals` (a few ms; None
        with fewer than 3 Welch segments).
    **welch_settings
        Passed to :func:`sysid.frequency_response` (window, nperseg, noverlap, nfft, detrend,
        symmetric_window, confidence_level).

    Returns
    -------
    Analysis
        ``ok = False`` with a ``reason`` when no usable coherent band exists (not an error).

    Raises
    ------
    SysIdInputError
        Bad signals or settings (see :func:`sysid.frequency_response`).
    """
    fs = positive("fs_hz", fs_hz)
    choice("band_rule", band_rule, BAND_RULES)
    choice("objective", objective, OBJECTIVES)
    choice("model", model, MODELS)
    xa = as_signal("x", x)
    ya = as_signal("y", y)
    va = as_signal("xdot", xdot)
    if not (xa.size == ya.size == va.size):
        raise SysIdInputError(
            f"x, y, xdot: lengths {xa.size}, {ya.size}, {va.size} differ; must be equal"
        )
    check_not_constant("y", ya)
    y_off = 0.0
    if reference_index is not None:
        ri = int(reference_index)
        if not (-ya.size <= ri < ya.size):
            raise SysIdInputError(
                f"reference_index: got {reference_index}, must be in [0, {ya.size - 1}]"
            )
        y_off = float(ya[ri])
        ya = ya - y_off
    frf = frequency_response(xa, ya, fs, **welch_settings)
    n_par = 3 if model == "spring-damper-mass" else 2
    band = select_band(
        frf,
        lo_hz,
        bandwidth_hz,
        band_rule,
        threshold,
        margin_hz=margin_hz,
        min_bins=n_par,
        power_fraction=power_fraction,
    )
    settings: dict[str, Any] = {
        "band_rule": band_rule,
        "threshold": float(threshold),
        "lo_hz": float(lo_hz),
        "hi_hz": bandwidth_hz
        if bandwidth_hz is None or isinstance(bandwidth_hz, str)
        else float(bandwidth_hz),
        "hi_hz_source": band.hi_source,
        "hi_hz_used": band.hi_limit_hz,
        "input_bandwidth_hz": band.settings["input_bandwidth_hz"],
        "input_bandwidth_rule": INPUT_BANDWIDTH_RULE,
        "power_fraction": float(power_fraction),
        "margin_hz": float(margin_hz),
        "objective": objective,
        "model": model,
        "reference_index": reference_index,
        "vaf": "time domain, all samples, y vs K x + B xdot (+ M xddot)",
        "intervals": INTERVAL_METHOD if intervals else None,
        "welch": frf.settings,
        "versions": _versions(),
    }
    nan = float("nan")
    if not band.ok:
        return Analysis(frf, band, None, nan, nan, nan, False, band.reason, y_off, settings)
    fit = fit_spring_damper(frf, band, objective=objective, model=model)
    if not (np.isfinite(fit.stiffness_N_per_m) and np.isfinite(fit.damping_Ns_per_m)):
        return Analysis(
            frf, band, None, nan, nan, nan, False, f"fit failed: {fit.message}", y_off, settings
        )
    acc = None
    if model == "spring-damper-mass":
        acc = _fft_derivative(va, fs) if xddot is None else as_signal("xddot", xddot)
        if acc.size != xa.size:
            raise SysIdInputError(f"xddot: has {acc.size} samples, x has {xa.size}")
    v_t = vaf(ya, fit.time_response(xa, va, acc))
    try:
        v_p = vaf_phase(frf, band, fit)
    except SysIdInputError:  # constant phase over the band
        v_p = nan
    try:
        v_g = vaf_gain(frf, band, fit)
    except SysIdInputError:
        v_g = nan
    ci = fit_intervals(xa, ya, frf, band, fit, 0.95) if intervals and frf.n_segments >= 3 else None
    return Analysis(frf, band, fit, v_t, v_g, v_p, True, "", y_off, settings, ci)
