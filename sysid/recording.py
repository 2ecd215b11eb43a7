"""The analysis of a user's own recording: :func:`analyse` with defaults for real data, and checks.

:func:`sysid.analyse` reproduces the reference's per-trial analysis of the Kirsch protocol
(no detrending, the quartic top-bin-normalised objective, every band bin), which is right for
the simulated trials it was written for and wrong on recordings nobody tuned to it. Measured
on closed-form recordings ``y = K x + B xdot (+ M xddot)`` (tests/test_sysid_user_recordings.py):

- an offset on the input (an absolute length: 1 mm rms on 100 mm) gave K -55 %, B -30 %:
  here the record's mean is removed (``detrend="mean"``), and each Welch segment's;
- the reference objective gave K 3.3 times the truth on a noise-free mass-dominated system
  where least squares gave +3 %: here ``objective="least-squares"``, on the band bins whose
  coherence^2 reaches the threshold (``fit_bins="coherent"``);
- a 1 ms sensor delay gave B -19 % (5 ms: B negative, with a tight interval): here a delay is
  estimated (``delay="estimate"``), kept when significant and reported;
- clipped force or length gave K -13 % / +13 % silently: here runs at the record's extremes
  are reported;
- the segment jackknife of a swept sine was meaningless: here it is withheld, with the
  reason, when the input is not stationary over the segments.

Every finding that changes what the numbers mean is in :attr:`Analysis.warnings`; everything
done is in :attr:`Analysis.diagnostics` and ``settings``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from numpy.typing import ArrayLike

from sysid._derivative import spectral_derivative
from sysid._validate import as_signal, positive
from sysid.band import DEFAULT_POWER_FRACTION
from sysid.diagnostics import clipping, detrend_record
from sysid.result import Analysis, analyse

#: a parameter whose 95 % interval is wider than this fraction of its value either side is
#: reported as poorly determined (on the mass-model grid of benchmarks/sysid_accuracy.py
#: every fit more than 10 % off the truth either had such an interval or a warning)
WIDE_INTERVAL_FRACTION = 0.1


def _wide_intervals(a: Analysis) -> str | None:
    """The warning for parameters whose interval is wider than WIDE_INTERVAL_FRACTION."""
    ci = a.intervals
    if ci is None or a.fit is None:
        return None
    names = (("K", ci.stiffness_ci_N_per_m), ("B", ci.damping_ci_Ns_per_m), ("M", ci.mass_ci_kg))
    wide = []
    for (name, c), p in zip(names, a.fit.params, strict=False):
        if c is not None and (c[1] - c[0]) / 2.0 > WIDE_INTERVAL_FRACTION * abs(p):
            wide.append(f"{name} +-{100 * (c[1] - c[0]) / 2.0 / max(abs(p), 1e-300):.3g} %")
    if not wide:
        return None
    return (
        f"poorly determined on this band: 95 % intervals {', '.join(wide)} of the values "
        f"(more than +-{100 * WIDE_INTERVAL_FRACTION:g} %); the band holds little information "
        "on them (a mass model on a low band, a small K next to a large M omega^2, ...)"
    )


def _warnings(a: Analysis, clipped: list[dict[str, Any]]) -> tuple[str, ...]:
    """The findings of an analysis a user must see, in order of importance."""
    out = [c["warning"] for c in clipped]
    d = a.diagnostics.get("delay", {})
    if d.get("significant") and not d.get("used_in_fit"):
        out.append(
            f"the phase residual is linear in frequency: a delay of {d['delay_s'] * 1e3:.3g} ms "
            f"between input and output (F-test p = {d['p_value']:.2g}) is in K and B (to first "
            "order B reads B - K tau); --delay estimate fits it"
        )
    if d.get("used_in_fit"):
        w0 = d["fit_without_delay"]
        out.append(
            f"a delay of {d['delay_s'] * 1e3:.3g} ms between input and output was estimated "
            f"(phase residual linear in frequency, F-test p = {d['p_value']:.2g}) and is in "
            f"the fit; without it K = {w0['stiffness_N_per_m']:.6g}, "
            f"B = {w0['damping_Ns_per_m']:.6g} (--delay none keeps the delay-free fit)"
        )
    if a.fit is not None and a.fit.damping_Ns_per_m < 0:
        out.append(
            f"negative damping B = {a.fit.damping_Ns_per_m:.6g}: a passive tissue does not "
            "generate energy; a sensor or filter delay (phase lag) or a wrong model is likelier"
        )
    if a.settings.get("intervals") and a.intervals is None and a.ok:
        out.append(f"confidence intervals unavailable: {a.intervals_reason}")
    wide = _wide_intervals(a)
    if wide:
        out.append(wide)
    return tuple(out)


def analyse_recording(
    x: ArrayLike,
    y: ArrayLike,
    fs_hz: float,
    bandwidth_hz: float | str | None = None,
    *,
    xdot: ArrayLike | None = None,
    lo_hz: float = 4.0,
    band_rule: str = "reference",
    threshold: float = 0.67,
    objective: str = "least-squares",
    model: str = "spring-damper",
    detrend: str = "mean",
    fit_bins: str = "coherent",
    delay: str = "estimate",
    reference_index: int | None = None,
    power_fraction: float = DEFAULT_POWER_FRACTION,
    intervals: bool = True,
    x_name: str = "x",
    y_name: str = "y",
    **welch_settings: Any,
) -> Analysis:
    """FRF, band, impedance fit, VAF and intervals of a user's recording, with checks.

    :func:`sysid.analyse` with defaults for real recordings (see the module docstring) plus
    the clipping check of both signals; findings in ``warnings``, details in ``diagnostics``.

    Parameters
    ----------
    x : array_like, shape (N,)
        Input (length, m; an absolute length is fine: its mean is removed by default).
    y : array_like, shape (N,)
        Output (force, N).
    fs_hz : float
        Sample rate in Hz.
    bandwidth_hz : float, "nyquist" or None, default None
        Upper band limit in Hz (None: the input's power bandwidth, as in :func:`analyse`).
    xdot : array_like, optional
        Velocity (m/s) for the VAF; default the spectral derivative of the detrended ``x``
        (the straight line through its end points removed first).
    lo_hz : float, default 4.0
        Lower band limit in Hz.
    band_rule : {"reference", "paper"}, default "reference"
    threshold : float, default 0.67
        Coherence-squared threshold of the band and of ``fit_bins="coherent"``.
    objective : {"least-squares", "reference"}, default "least-squares"
    model : {"spring-damper", "spring-damper-mass"}, default "spring-damper"
    detrend : {"mean", "linear", "none"}, default "mean"
        Removed from the whole record and from each Welch segment.
    fit_bins : {"coherent", "band"}, default "coherent"
        Fit only the band bins with coherence^2 >= ``threshold``, or all.
    delay : {"estimate", "test", "none"}, default "estimate"
        Estimate an input-output delay and keep it when significant ("test": only report a
        significant one, in a warning).
    reference_index : int or None, default None
        Sample of y subtracted first (the reference's 99); irrelevant once the mean is
        removed.
    power_fraction : float, default 0.9
        Input-power fraction of the default upper band limit.
    intervals : bool, default True
        Jackknife intervals (withheld, with the reason, for a non-stationary input).
    x_name, y_name : str, default "x", "y"
        Names of the signals in the warnings (e.g. ``"column 'force_N'"``).
    **welch_settings
        Passed to :func:`sysid.frequency_response`.

    Returns
    -------
    Analysis
    """
    fs = positive("fs_hz", fs_hz)
    xa, ya = as_signal("x", x), as_signal("y", y)
    clipped = [c for c in (clipping(x_name, xa), clipping(y_name, ya)) if c is not None]
    if xdot is None:
        xd, _ = detrend_record(xa, "linear" if detrend == "linear" else "mean", fs)
        va = spectral_derivative(xd, fs, end_line=True)
        velocity = "spectral derivative of the detrended input (end-point line removed)"
    else:
        va, velocity = as_signal("xdot", xdot), "given"
    a = analyse(
        xa, ya, va, fs, bandwidth_hz, lo_hz=lo_hz, band_rule=band_rule, threshold=threshold,
        objective=objective, model=model, reference_index=reference_index,
        power_fraction=power_fraction, intervals=intervals, detrend=detrend,
        fit_bins=fit_bins, delay=delay, stationarity_check=intervals, **welch_settings,
    )  # fmt: skip
    diagnostics = dict(a.diagnostics, clipping=clipped, velocity=velocity)
    settings = dict(a.settings, entry="sysid.analyse_recording (user-recording defaults)")
    return dataclasses.replace(
        a, settings=settings, diagnostics=diagnostics, warnings=_warnings(a, clipped)
    )
