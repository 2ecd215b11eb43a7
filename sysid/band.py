"""Analysis-band selection from the coherence (Kirsch et al. 1994; Millard et al. 2023 App. D).

Two rules (spec kirsch1994 §3.3 and §6 item 4):

``"reference"`` (default; reference code ``calcSignalGainAndPhase.m`` L201-219)
    ``idx_min`` = first bin with ``f >= max(0, lo_hz - margin_hz)``; ``idx_max`` = last bin
    with ``f <= hi_hz + margin_hz``; the lower edge walks up from ``idx_min`` while
    ``gamma^2 < threshold``, the upper edge walks down from ``idx_max`` while
    ``gamma^2 < threshold``; the band is the contiguous run between them, interior bins
    below the threshold kept. With ``lo = 4``, ``margin = 1`` the search starts at 3 Hz
    (k = 5, 3.252 Hz for df = 0.650390625 Hz) and ends at k = 24 / 55 / 139 for
    15 / 35 / 90 Hz.
``"paper"``
    Bins with ``lo_hz <= f <= hi_hz`` and ``gamma^2 >= threshold`` (not necessarily
    contiguous), as the paper text describes.

A band with fewer than two bins is returned with ``ok = False`` and the reason: it is a
result (the response is not coherent there), not an input error.

Default upper limit: the input's power bandwidth
-------------------------------------------------
Without ``hi_hz`` the upper limit is :func:`input_bandwidth`: the lowest bin frequency below
which ``power_fraction`` (default 90 %) of the input power at ``f >= lo_hz`` lies, from the
cumulative sum of the input auto-spectrum ``G_xx`` (an "occupied bandwidth"; radio engineering
uses 99 %). The coherence alone cannot end the band: on a noise-free recording it stays near 1
far above the input's bandwidth, where the H1 estimate is window leakage from the input's
low-frequency content (issue 15: a spring-damper driven by a 15 Hz perturbation gave K +56 %,
B -61 % with the band running to Nyquist). Why a cumulative rule and why 90 %:

- a cumulative sum is insensitive to the +-2 dB scatter of a few-segment ``G_xx`` estimate, which
  a "G_xx within X dB of its in-band level" rule would trip on, and needs no in-band reference
  level; it is scale-free and knows nothing of the perturbation's filter;
- for the 2nd-order Butterworth perturbations of the Kirsch protocol 90 % falls at 1.5 / 1.26 /
  1.01 times the cut-off (22.1 / 44.2 / 91.1 Hz for the 15 / 35 / 90 Hz waveforms at 333 Hz,
  ``G_xx`` 3-6 dB below its median in the nominal band; the 90 Hz waveform is limited by the
  Nyquist frequency); the bins beyond hold 10 % of the input power, and under an objective
  that weights every bin equally they add mostly noise (the error of H1 grows as
  ``G_xx^-1/2``) and leakage bias. With 5 % output noise (rms), 40 noise draws
  (``python benchmarks/sysid_accuracy.py band``) the fraction of spring-damper fits with K and
  B both within 1 % was 0.93 / 1.00 / 1.00 (15 / 35 / 90 Hz) with this default and 0.80 /
  1.00 / 1.00 with the true bandwidth as the limit; in an exploratory run (noise seeds 0-39)
  95 % and 98 % gave 0.60 / 0.88 / 0.97 and 0.60 / 0.82 / 0.95 against 0.88 / 0.97 / 0.97 for
  90 %.

A band that a caller's ``hi_hz`` lets extend past the input bandwidth (by more than the
reference rule's margin) is returned with a ``warning``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sysid._validate import choice
from sysid.errors import SysIdInputError

BAND_RULES = ("reference", "paper")

#: default fraction of the input power (at f >= lo_hz) below the default upper band limit
DEFAULT_POWER_FRACTION = 0.9

#: the rule of :func:`input_bandwidth`, as written to results
INPUT_BANDWIDTH_RULE = (
    "lowest bin frequency below which power_fraction of the input power at f >= lo_hz lies "
    "(cumulative sum of G_xx)"
)


def input_bandwidth(
    frf: Any, lo_hz: float = 4.0, power_fraction: float = DEFAULT_POWER_FRACTION
) -> float:
    """The input's power bandwidth: where the cumulative input auto-spectrum reaches a fraction.

    Parameters
    ----------
    frf : FrequencyResponse
        Any object with ``freq_hz`` (Hz) and ``G_xx`` (input auto-spectral density) arrays.
    lo_hz : float, default 4.0
        Power below this frequency (Hz) is not counted (the band starts there).
    power_fraction : float, default 0.9
        Fraction of the input power at ``f >= lo_hz``, in (0, 1].

    Returns
    -------
    float
        The lowest bin frequency (Hz) with ``sum(G_xx[lo_hz <= f_k <= f]) >= power_fraction *
        sum(G_xx[f_k >= lo_hz])``; the first bin at or above ``lo_hz`` if the input has no
        power there.

    Raises
    ------
    SysIdInputError
        ``frf`` without ``G_xx``, a fraction outside (0, 1], ``lo_hz`` above every bin.

    Examples
    --------
    >>> import numpy as np, sysid
    >>> x = np.random.default_rng(0).standard_normal(4096)
    >>> frf = sysid.frequency_response(x, 2.0 * x, 1000.0)
    >>> 400.0 < sysid.input_bandwidth(frf) < 500.0  # white input: 90 % of [4, 500] Hz
    True
    """
    g = getattr(frf, "G_xx", None)
    if g is None:
        raise SysIdInputError(
            "frf: has no G_xx (input auto-spectrum) to derive the input bandwidth from; give hi_hz"
        )
    p = float(power_fraction)
    if not (0.0 < p <= 1.0):
        raise SysIdInputError(f"power_fraction: got {power_fraction!r}, must be in (0, 1]")
    f = np.asarray(frf.freq_hz, dtype=float)
    gx = np.asarray(g, dtype=float)
    sel = f >= float(lo_hz)
    if not sel.any():
        raise SysIdInputError(f"lo_hz: got {lo_hz!r}, above every frequency bin")
    power = np.where(sel & np.isfinite(gx), np.maximum(gx, 0.0), 0.0)
    cum = np.cumsum(power)
    total = cum[-1]
    if not total > 0:
        return float(f[np.argmax(sel)])
    k = int(np.argmax(cum >= p * total * (1.0 - 1e-12)))
    return float(f[k])


@dataclass(frozen=True, eq=False)
class Band:
    """The frequency bins used for a parametric fit.

    Attributes
    ----------
    indices : ndarray of int
        Bin indices (0-based) in the band, ascending (empty when nothing qualifies).
    lo_hz, hi_hz : float
        Frequencies of the first and last band bins (NaN if empty).
    ok : bool
        True if the band holds at least ``min_bins`` bins.
    reason : str
        Why the band is not usable ("" when ok).
    rule : str
        "reference" or "paper".
    threshold : float
        Coherence-squared threshold.
    lo_limit_hz, hi_limit_hz : float
        The requested limits (before the reference's +-margin).
    search_lo_index, search_hi_index : int
        The search range of the reference rule (``idx_min``, ``idx_max``; -1 if empty).
    settings : dict
        Every setting, the upper-limit source and the input-bandwidth rule.
    hi_source : str
        Where ``hi_limit_hz`` came from: "given", "nyquist" or "input-power"
        (:func:`input_bandwidth`, the default).
    input_bandwidth_hz : float
        :func:`input_bandwidth` of the frequency response (NaN without ``G_xx``).
    warning : str
        Non-empty when a given upper limit lets the band extend past the input bandwidth.
    """

    indices: NDArray[np.intp] = field(repr=False)
    lo_hz: float
    hi_hz: float
    ok: bool
    reason: str
    rule: str
    threshold: float
    lo_limit_hz: float
    hi_limit_hz: float
    search_lo_index: int = -1
    search_hi_index: int = -1
    settings: dict[str, Any] = field(default_factory=dict, repr=False)
    hi_source: str = "given"
    input_bandwidth_hz: float = float("nan")
    warning: str = ""

    @property
    def n_bins(self) -> int:
        """Number of bins in the band."""
        return int(self.indices.size)

    @property
    def lo_index(self) -> int:
        """First band bin (-1 if empty)."""
        return int(self.indices[0]) if self.indices.size else -1

    @property
    def hi_index(self) -> int:
        """Last band bin (-1 if empty)."""
        return int(self.indices[-1]) if self.indices.size else -1

    def mask(self, n_bins: int) -> NDArray[np.bool_]:
        """Boolean mask of length ``n_bins``, True inside the band."""
        m = np.zeros(n_bins, dtype=bool)
        m[self.indices] = True
        return m


def select_band(
    frf: Any,
    lo_hz: float = 4.0,
    hi_hz: float | str | None = None,
    rule: str = "reference",
    threshold: float = 0.67,
    *,
    margin_hz: float = 1.0,
    min_bins: int = 2,
    power_fraction: float = DEFAULT_POWER_FRACTION,
) -> Band:
    """Select the analysis band of a frequency response from its coherence.

    Parameters
    ----------
    frf : FrequencyResponse
        Any object with ``freq_hz`` and ``coherence_sq`` arrays.
    lo_hz : float, default 4.0
        Lower limit in Hz (Kirsch et al.: 4 Hz), >= 0.
    hi_hz : float or "nyquist", optional
        Upper limit in Hz, normally the perturbation bandwidth (15 / 35 / 90 Hz); "nyquist":
        the highest bin; default (None) the input's power bandwidth,
        :func:`input_bandwidth` ``(frf, lo_hz, power_fraction)`` (needs ``frf.G_xx``).
    rule : {"reference", "paper"}, default "reference"
        See the module docstring.
    threshold : float, default 0.67
        Coherence-squared threshold, in [0, 1].
    margin_hz : float, default 1.0
        Widening of both limits used by the reference rule (ignored by "paper"), >= 0.
    min_bins : int, default 2
        Fewest bins for ``ok`` (2 for a spring-damper, 3 with a mass).
    power_fraction : float, default 0.9
        Input-power fraction of the default upper limit (see :func:`input_bandwidth`).

    Returns
    -------
    Band
    """
    choice("rule", rule, BAND_RULES)
    f = np.asarray(frf.freq_hz, dtype=float)
    c = np.asarray(frf.coherence_sq, dtype=float)
    bw_in = (
        input_bandwidth(frf, lo_hz, power_fraction)
        if getattr(frf, "G_xx", None) is not None
        else float("nan")
    )
    if hi_hz is None:
        if not np.isfinite(bw_in):
            input_bandwidth(frf, lo_hz, power_fraction)  # raises: no G_xx
        hi_hz, hi_source = bw_in, "input-power"
    elif isinstance(hi_hz, str):
        if hi_hz != "nyquist":
            raise SysIdInputError(f"hi_hz: got {hi_hz!r}, must be a number, 'nyquist' or None")
        hi_hz, hi_source = float(f[-1]), "nyquist"
    else:
        hi_source = "given"
    lo, hi = float(lo_hz), float(hi_hz)
    if not (np.isfinite(lo) and lo >= 0):
        raise SysIdInputError(f"lo_hz: got {lo_hz!r}, must be >= 0 Hz")
    if hi_source == "input-power" and not hi > lo and np.any(f > lo):
        hi = float(f[f > lo][0])  # input power ends at lo_hz: the band still needs a bin above
    if not (np.isfinite(hi) and hi > lo):
        raise SysIdInputError(f"hi_hz: got {hi_hz!r}, must be > lo_hz = {lo:g} Hz")
    if not (0.0 <= threshold <= 1.0):
        raise SysIdInputError(f"threshold: got {threshold!r}, must be in [0, 1]")
    if not (np.isfinite(margin_hz) and margin_hz >= 0):
        raise SysIdInputError(f"margin_hz: got {margin_hz!r}, must be >= 0 Hz")
    good = c >= threshold  # NaN coherence counts as below the threshold
    common: dict[str, Any] = dict(
        rule=rule,
        threshold=float(threshold),
        lo_limit_hz=lo,
        hi_limit_hz=hi,
        hi_source=hi_source,
        input_bandwidth_hz=bw_in,
    )
    settings = {
        "rule": rule,
        "threshold": float(threshold),
        "lo_hz": lo,
        "hi_hz": hi,
        "hi_hz_source": hi_source,
        "input_bandwidth_hz": bw_in if np.isfinite(bw_in) else None,
        "input_bandwidth_rule": INPUT_BANDWIDTH_RULE,
        "power_fraction": float(power_fraction),
        "margin_hz": float(margin_hz) if rule == "reference" else None,
        "min_bins": int(min_bins),
    }
    empty = np.zeros(0, dtype=np.intp)

    if rule == "paper":
        in_range = (f >= lo) & (f <= hi)
        idx = np.nonzero(in_range & good)[0]
        rng_txt = f"[{lo:g}, {hi:g}] Hz"
        n_range = int(in_range.sum())
        s_lo = int(np.argmax(in_range)) if n_range else -1
        s_hi = int(f.size - 1 - np.argmax(in_range[::-1])) if n_range else -1
    else:
        lo_s, hi_s = max(0.0, lo - margin_hz), hi + margin_hz
        rng_txt = f"[{lo_s:g}, {hi_s:g}] Hz"
        cand_lo = np.nonzero(f >= lo_s)[0]
        cand_hi = np.nonzero(f <= hi_s)[0]
        s_lo = int(cand_lo[0]) if cand_lo.size else -1
        s_hi = int(cand_hi[-1]) if cand_hi.size else -1
        n_range = s_hi - s_lo + 1 if (s_lo >= 0 and s_hi >= s_lo) else 0
        idx = empty
        if n_range:
            lb = s_lo
            while not good[lb] and lb < s_hi:
                lb += 1
            ub = s_hi
            while not good[ub] and ub > s_lo:
                ub -= 1
            if good[lb] and good[ub] and ub >= lb:
                idx = np.arange(lb, ub + 1, dtype=np.intp)
    if n_range == 0:
        return Band(
            empty,
            np.nan,
            np.nan,
            False,
            f"no frequency bin in {rng_txt}",
            search_lo_index=s_lo,
            search_hi_index=s_hi,
            settings=settings,
            **common,
        )
    if idx.size == 0:
        cmax = np.nanmax(c[s_lo : s_hi + 1]) if np.any(np.isfinite(c[s_lo : s_hi + 1])) else np.nan
        reason = (
            f"no coherent band: no bin in {rng_txt} has coherence^2 >= {threshold:g} "
            f"(max {cmax:.3g})"
        )
        return Band(
            empty,
            np.nan,
            np.nan,
            False,
            reason,
            search_lo_index=s_lo,
            search_hi_index=s_hi,
            settings=settings,
            **common,
        )
    ok = idx.size >= min_bins
    warning = ""
    tol = float(margin_hz) if rule == "reference" else 0.0
    if hi_source != "input-power" and np.isfinite(bw_in) and f[idx[-1]] > bw_in + tol:
        warning = (
            f"the band {f[idx[0]]:.3g}-{f[idx[-1]]:.4g} Hz extends past the input's bandwidth "
            f"({power_fraction:.0%} of the input power at f >= {lo:g} Hz lies below "
            f"{bw_in:.4g} Hz): bins above it carry little input power and their H1 can be "
            "leakage, biasing the fit"
        )
    reason = (
        ""
        if ok
        else (
            f"band too narrow: {idx.size} bin(s) in {rng_txt} with coherence^2 >= {threshold:g}, "
            f"at least {min_bins} needed"
        )
    )
    return Band(
        idx,
        float(f[idx[0]]),
        float(f[idx[-1]]),
        ok,
        reason,
        search_lo_index=s_lo,
        search_hi_index=s_hi,
        settings=settings,
        warning=warning,
        **common,
    )
