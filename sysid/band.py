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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sysid._validate import choice
from sysid.errors import SysIdInputError

BAND_RULES = ("reference", "paper")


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
    hi_hz: float | None = None,
    rule: str = "reference",
    threshold: float = 0.67,
    *,
    margin_hz: float = 1.0,
    min_bins: int = 2,
) -> Band:
    """Select the analysis band of a frequency response from its coherence.

    Parameters
    ----------
    frf : FrequencyResponse
        Any object with ``freq_hz`` and ``coherence_sq`` arrays.
    lo_hz : float, default 4.0
        Lower limit in Hz (Kirsch et al.: 4 Hz), >= 0.
    hi_hz : float, optional
        Upper limit in Hz, normally the perturbation bandwidth (15 / 35 / 90 Hz); default
        the highest bin (Nyquist).
    rule : {"reference", "paper"}, default "reference"
        See the module docstring.
    threshold : float, default 0.67
        Coherence-squared threshold, in [0, 1].
    margin_hz : float, default 1.0
        Widening of both limits used by the reference rule (ignored by "paper"), >= 0.
    min_bins : int, default 2
        Fewest bins for ``ok`` (2 for a spring-damper, 3 with a mass).

    Returns
    -------
    Band
    """
    choice("rule", rule, BAND_RULES)
    f = np.asarray(frf.freq_hz, dtype=float)
    c = np.asarray(frf.coherence_sq, dtype=float)
    if hi_hz is None:
        hi_hz = float(f[-1])
    lo, hi = float(lo_hz), float(hi_hz)
    if not (np.isfinite(lo) and lo >= 0):
        raise SysIdInputError(f"lo_hz: got {lo_hz!r}, must be >= 0 Hz")
    if not (np.isfinite(hi) and hi > lo):
        raise SysIdInputError(f"hi_hz: got {hi_hz!r}, must be > lo_hz = {lo:g} Hz")
    if not (0.0 <= threshold <= 1.0):
        raise SysIdInputError(f"threshold: got {threshold!r}, must be in [0, 1]")
    if not (np.isfinite(margin_hz) and margin_hz >= 0):
        raise SysIdInputError(f"margin_hz: got {margin_hz!r}, must be >= 0 Hz")
    good = c >= threshold  # NaN coherence counts as below the threshold
    common: dict[str, Any] = dict(
        rule=rule, threshold=float(threshold), lo_limit_hz=lo, hi_limit_hz=hi
    )
    settings = {
        "rule": rule,
        "threshold": float(threshold),
        "lo_hz": lo,
        "hi_hz": hi,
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
        **common,
    )
