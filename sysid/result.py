"""The whole Kirsch-protocol analysis of one trial (spec kirsch1994 §3-§4) as one object."""

from __future__ import annotations

import functools
import importlib.metadata
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from sysid._derivative import spectral_delay, spectral_derivative
from sysid._validate import as_signal, check_not_constant, choice, positive
from sysid.band import (
    BAND_RULES,
    DEFAULT_POWER_FRACTION,
    INPUT_BANDWIDTH_RULE,
    Band,
    select_band,
)
from sysid.diagnostics import DETRENDS, WELCH_DETREND, detrend_record, segment_stationarity
from sysid.errors import SysIdInputError
from sysid.fit import (
    MODELS,
    OBJECTIVES,
    STDERR_NOTE,
    ImpedanceFit,
    delay_profile,
    fit_delayed,
    fit_spring_damper,
)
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
    intervals_reason : str
        Why requested intervals are None ("" otherwise).
    diagnostics : dict
        What the analysis found about the recording (detrending, delay, stationarity,
        clipping, bins dropped); empty for the reference's path.
    warnings : tuple of str
        Findings a user must see (clipping, a delay, negative damping, a non-stationary
        input, ...).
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
    intervals_reason: str = ""
    diagnostics: dict[str, Any] = field(default_factory=dict, repr=False)
    warnings: tuple[str, ...] = ()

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
        if fit is not None and fit.delay_s is not None:
            d["delay_s"] = fit.delay_s
        d["stiffness_N_per_m_stderr_nominal"] = clean(fit.stiffness_stderr_N_per_m) if fit else None
        d["damping_Ns_per_m_stderr_nominal"] = clean(fit.damping_stderr_Ns_per_m) if fit else None
        if self.settings["model"] == "spring-damper-mass":
            d["mass_kg_stderr_nominal"] = clean(fit.mass_stderr_kg) if fit else None
        d["stderr_nominal_note"] = STDERR_NOTE
        if self.settings.get("intervals"):
            if self.intervals is not None:
                d.update(self.intervals.to_dict())
            else:
                d.update(stiffness_ci95_N_per_m=None, damping_ci95_Ns_per_m=None)
                if self.settings["model"] == "spring-damper-mass":
                    d["mass_ci95_kg"] = None
                d["intervals_unavailable"] = self.intervals_reason or "no fit"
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
        if self.diagnostics:
            d["diagnostics"] = self.diagnostics
        d["warnings"] = list(self.warnings)
        return d

    def plot(self, ax: Any = None) -> Any:
        """Bode-style figure with band shading and the fitted model."""
        return self.frf.plot(
            ax=ax, band=self.band, fit=self.fit, threshold=self.settings["threshold"]
        )


FIT_BINS = ("band", "coherent")
DELAYS = ("none", "estimate", "test")

#: a delay is kept in the fit when the delay model lowers the residual significantly: an
#: F-test of one extra parameter on 2 n residuals at this p-value (Welch bins are correlated,
#: so the test is nominal; noise-free data give p ~ 0)
DELAY_P_VALUE = 1e-6


def _choose_delay(frf: Any, idx: Any, fit: ImpedanceFit, model: str) -> tuple[ImpedanceFit, dict]:
    """Fit the delay model next to the delay-free one; keep it when the F-test says so."""
    from scipy import stats

    f = np.asarray(frf.freq_hz)[idx]
    H = np.asarray(frf.H)[idx]
    n_par = fit.params.size
    if idx.size < n_par + 2:
        return fit, {"estimated": False, "reason": f"{idx.size} bins: too few for a delay"}
    d = fit_delayed(frf, idx, model)
    # both misfits on the same scale: complex least-squares residuals, the delay-free one of
    # the least-squares fit whatever the objective (a reference-objective fit's larger complex
    # residual would otherwise count as evidence for a delay)
    rss0 = float(delay_profile(2.0 * np.pi * f, H, np.zeros(1), n_par)[1][0])
    rss1 = float(np.sum(np.abs(d.response(f) - H) ** 2))
    dof = max(2 * idx.size - n_par - 1, 1)
    F = (rss0 - rss1) / max(rss1 / dof, np.finfo(float).tiny * max(rss0, 1.0))
    p_val = float(stats.f.sf(F, 1, dof)) if np.isfinite(F) and F > 0 else 1.0
    used = p_val < DELAY_P_VALUE
    info = {
        "significant": bool(used),
        "estimated": True,
        "delay_s": d.delay_s,
        "delay_stderr_s_nominal": d.initial["delay_stderr_s_nominal"],
        "F": float(F),
        "p_value": p_val,
        "p_value_threshold": DELAY_P_VALUE,
        "used_in_fit": bool(used),
        "fit_without_delay": {
            "objective": fit.objective,
            "stiffness_N_per_m": fit.stiffness_N_per_m,
            "damping_Ns_per_m": fit.damping_Ns_per_m,
            **({"mass_kg": fit.mass_kg} if fit.mass_kg is not None else {}),
        },
        "rule": "least squares of (K + j w B (- w^2 M)) exp(-j w tau) with tau searched over "
        "+-half a cycle at the top band bin; kept when the F-test of the extra parameter has "
        f"p < {DELAY_P_VALUE:g}",
    }
    return (d if used else fit), info


def _intervals(xa, ya, frf, idx, fit, settings) -> tuple[Any, str, dict]:
    """Jackknife intervals, or None with the reason (never raises on the data)."""
    if frf.n_segments < 3:
        return None, f"{frf.n_segments} Welch segment(s); the jackknife needs at least 3", {}
    extra: dict[str, Any] = {}
    if settings.get("stationarity_check"):
        from sysid.intervals import segment_periodograms

        _, S_xx = segment_periodograms(xa, ya, frf, idx)
        st = segment_stationarity(S_xx)
        extra["stationarity"] = st
        if st["stationary"] is False:
            return (
                None,
                (
                    f"the input is not stationary over the Welch segments (segment power ratio "
                    f"{st['ratio']:.3g} > {st['max_ratio']:g}; a swept or stepped sine?): the "
                    "segment jackknife assumes segments alike and its interval would be "
                    "meaningless"
                ),
                extra,
            )
    try:
        return fit_intervals(xa, ya, frf, idx, fit, 0.95), "", extra
    except (np.linalg.LinAlgError, SysIdInputError) as exc:
        return None, f"the jackknife refit failed ({exc}); the point fit stands", extra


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
    detrend: str = "none",
    fit_bins: str = "band",
    delay: str = "none",
    stationarity_check: bool = False,
    **welch_settings: Any,
) -> Analysis:
    """The reference's per-trial analysis: FRF, band, spring-damper fit and VAF.

    Steps (spec kirsch1994 §3-§4): ``y <- y - y[reference_index]`` (MATLAB's
    ``tendonForce(100)``), H1 and coherence with MATLAB-parity Welch settings, band
    selection, fit, time-domain VAF over all samples with the given ``xdot``.

    The defaults are the reference's (the Kirsch study's parity path). For a user's own
    recording use :func:`sysid.analyse_recording`, whose defaults remove the mean, fit by
    least squares on the coherent bins, estimate a delay and check the recording.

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
        with fewer than 3 Welch segments, or when the refit fails: ``intervals_reason``
        says why).
    detrend : {"none", "mean", "linear"}, default "none"
        Removed from x, y and xdot over the whole record (:func:`sysid.diagnostics.
        detrend_record`) and, per Welch segment, the same kind (``"constant"`` /
        ``"linear"``) unless ``welch_settings`` sets ``detrend``. "none" is the reference's.
    fit_bins : {"band", "coherent"}, default "band"
        "band": every bin of the band (the reference rule keeps interior bins below the
        threshold); "coherent": only the band bins with coherence^2 >= ``threshold``.
    delay : {"none", "estimate", "test"}, default "none"
        "estimate": also fit ``(K + j w B (- w^2 M)) exp(-j w tau)`` by least squares and
        keep it when it lowers the misfit significantly (F-test, p < ``DELAY_P_VALUE``);
        "test": the same test, the delay-free fit kept; both reported in
        ``diagnostics["delay"]``.
    stationarity_check : bool, default False
        Withhold the intervals (with the reason) when the input's power is not spread alike
        over the Welch segments (:func:`sysid.diagnostics.segment_stationarity`).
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
    choice("detrend", detrend, DETRENDS)
    choice("fit_bins", fit_bins, FIT_BINS)
    choice("delay", delay, DELAYS)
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
    diagnostics: dict[str, Any] = {}
    if detrend != "none":
        xa, removed_x = detrend_record(xa, detrend, fs)
        ya, removed_y = detrend_record(ya, detrend, fs)
        va, _ = detrend_record(va, detrend, fs)
        welch_settings.setdefault("detrend", WELCH_DETREND[detrend])
        diagnostics["detrend"] = {
            "record": detrend,
            "welch_segments": welch_settings["detrend"],
            "x_removed": removed_x,
            "y_removed": removed_y,
        }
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
    if (detrend, fit_bins, delay, stationarity_check) != ("none", "band", "none", False):
        settings.update(detrend=detrend, fit_bins=fit_bins, delay=delay,
                        stationarity_check=stationarity_check)  # fmt: skip
    nan = float("nan")

    def no_fit(reason: str) -> Analysis:
        return Analysis(frf, band, None, nan, nan, nan, False, reason, y_off, settings,
                        diagnostics=diagnostics)  # fmt: skip

    if not band.ok:
        return no_fit(band.reason)
    idx = np.asarray(band.indices, dtype=np.intp)
    if fit_bins == "coherent":
        keep = np.asarray(frf.coherence_sq)[idx] >= threshold
        diagnostics["bins"] = {"band": int(idx.size), "fitted": int(keep.sum()),
                               "dropped_below_threshold": int((~keep).sum())}  # fmt: skip
        idx = idx[keep]
        if idx.size < n_par:
            return no_fit(f"{idx.size} band bin(s) with coherence^2 >= {threshold:g}, "
                          f"the {model} model needs {n_par}")  # fmt: skip
    fit = fit_spring_damper(frf, idx if fit_bins == "coherent" else band, objective=objective,
                            model=model)  # fmt: skip
    if not (np.isfinite(fit.stiffness_N_per_m) and np.isfinite(fit.damping_Ns_per_m)):
        return no_fit(f"fit failed: {fit.message}")
    if delay != "none":
        chosen, diagnostics["delay"] = _choose_delay(frf, idx, fit, model)
        if delay == "estimate":
            fit = chosen
        else:
            diagnostics["delay"]["used_in_fit"] = False
    acc = None
    if model == "spring-damper-mass":
        acc = spectral_derivative(va, fs) if xddot is None else as_signal("xddot", xddot)
        if acc.size != xa.size:
            raise SysIdInputError(f"xddot: has {acc.size} samples, x has {xa.size}")
    if fit.delay_s is None:
        v_t = vaf(ya, fit.time_response(xa, va, acc))
    else:
        shifted = [None if s is None else spectral_delay(s, fs, fit.delay_s)
                   for s in (xa, va, acc)]  # fmt: skip
        v_t = vaf(ya, fit.time_response(*shifted))
    try:
        v_p = vaf_phase(frf, idx, fit)
    except SysIdInputError:  # constant phase over the band
        v_p = nan
    try:
        v_g = vaf_gain(frf, idx, fit)
    except SysIdInputError:
        v_g = nan
    ci, ci_reason = None, ""
    if intervals:
        ci, ci_reason, extra = _intervals(xa, ya, frf, idx, fit, settings)
        diagnostics.update(extra)
    return Analysis(frf, band, fit, v_t, v_g, v_p, True, "", y_off, settings, ci, ci_reason,
                    diagnostics)  # fmt: skip
