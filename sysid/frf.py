"""Nonparametric frequency response by Welch cross-spectra (H1 estimator) and coherence.

``H1 = G_yx / G_xx`` and ``gamma^2 = |G_yx|^2 / (G_xx G_yy)`` (Koopmans; Bendat & Piersol
2010 ch. 9; Millard, Franklin & Herzog 2023, App. D, Eqs. 89-94), computed with
:func:`scipy.signal.csd` and :func:`scipy.signal.welch`.

The defaults reproduce MATLAB ``cpsd(x, y, [], [], [], fs, 'onesided')`` as used by the
reference implementation (spec kirsch1994 §3.2): a **symmetric** Hamming window of
``L = fix(N / 4.5)`` samples, ``noverlap = fix(L / 2)``, ``nfft = max(256, 2^nextpow2(L))``,
no detrending, one-sided density scaling. For ``N = 2048`` at 333 Hz: ``L = 455``,
``noverlap = 227``, ``nfft = 512``, 7 segments, 257 bins, ``df = 0.650390625 Hz``.

Cross-spectrum order: scipy ``csd(x, y)`` = ``conj(X) Y`` = MATLAB ``cpsd(y, x)``, so
``H1 = csd(x, y) / welch(x)`` (spec §8).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from sysid._validate import as_signal, check_not_constant, positive
from sysid.confidence import ConfidenceBounds, frf_confidence
from sysid.errors import SysIdInputError

DETRENDS = (False, "constant", "linear")

#: cap of the default segment length: MATLAB's ``fix(N / 4.5)`` grows with the record, and with
#: it the number of bins (10 M samples: 2.2 M segment samples, a 328 MB frf.csv); capped, a long
#: record averages more segments instead (4096 samples: 2049 bins, ``df = fs / 4096``; records
#: up to 18436 samples, the Kirsch protocol's 2048 among them, are unaffected)
DEFAULT_MAX_NPERSEG = 4096


def matlab_welch_defaults(n_samples: int) -> dict[str, int]:
    """MATLAB's default Welch segmentation for a record of ``n_samples``.

    Returns
    -------
    dict
        ``nperseg = fix(N / 4.5)``, ``noverlap = fix(nperseg / 2)``,
        ``nfft = max(256, 2^nextpow2(nperseg))``.
    """
    nperseg = int(n_samples // 4.5)
    noverlap = nperseg // 2
    nfft = max(256, 1 << max(0, int(np.ceil(np.log2(max(nperseg, 1))))))
    return {"nperseg": nperseg, "noverlap": noverlap, "nfft": nfft}


def unit_slug(unit: str) -> str:
    """A unit as a column-name suffix: ``"N/m"`` -> ``"N_per_m"``, ``"N m/rad"`` ->
    ``"N_m_per_rad"`` (``/`` becomes ``_per_``, spaces ``_``)."""
    return "_per_".join(p.strip().replace(" ", "_") for p in str(unit).split("/"))


def n_welch_segments(n_samples: int, nperseg: int, noverlap: int) -> int:
    """Number of Welch segments ``fix((N - noverlap) / (nperseg - noverlap))``."""
    return (n_samples - noverlap) // (nperseg - noverlap)


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """A nonparametric frequency response estimate.

    Attributes
    ----------
    freq_hz : ndarray, shape (F,)
        Bin frequencies in Hz (``k fs / nfft``).
    H : ndarray of complex, shape (F,)
        H1 estimate ``G_yx / G_xx``, in (unit of y) / (unit of x): N/m for x in m, y in N.
    coherence_sq : ndarray, shape (F,)
        Magnitude-squared coherence ``|G_yx|^2 / (G_xx G_yy)``, in [0, 1].
    G_xx, G_yy : ndarray, shape (F,)
        One-sided auto spectral densities (unit^2 / Hz).
    G_yx : ndarray of complex, shape (F,)
        One-sided cross spectral density ``= scipy.signal.csd(x, y)``.
    n_segments : int
        Number of averaged Welch segments.
    n_samples : int
        Record length used.
    fs_hz : float
        Sample rate in Hz.
    settings : dict
        Every Welch setting used (window, nperseg, noverlap, nfft, detrend, ...).
    bounds : ConfidenceBounds
        Confidence bounds at ``settings["confidence_level"]`` (Bendat & Piersol).
    """

    freq_hz: NDArray[np.float64] = field(repr=False)
    H: NDArray[np.complex128] = field(repr=False)
    coherence_sq: NDArray[np.float64] = field(repr=False)
    G_xx: NDArray[np.float64] = field(repr=False)
    G_yy: NDArray[np.float64] = field(repr=False)
    G_yx: NDArray[np.complex128] = field(repr=False)
    n_segments: int
    n_samples: int
    fs_hz: float
    settings: dict[str, Any]
    bounds: ConfidenceBounds = field(repr=False)

    @property
    def gain(self) -> NDArray[np.float64]:
        """``|H|`` (N/m for x in m, y in N)."""
        return np.abs(self.H)

    @property
    def phase_rad(self) -> NDArray[np.float64]:
        """``angle(H)`` in rad, in (-pi, pi], not unwrapped (positive: y leads x)."""
        return np.angle(self.H)

    @property
    def phase_deg(self) -> NDArray[np.float64]:
        """``angle(H)`` in degrees."""
        return np.degrees(np.angle(self.H))

    @property
    def omega_rad_per_s(self) -> NDArray[np.float64]:
        """Angular frequencies ``2 pi f`` in rad/s."""
        return 2.0 * np.pi * self.freq_hz

    @property
    def df_hz(self) -> float:
        """Bin spacing in Hz."""
        return float(self.fs_hz / self.settings["nfft"])

    def confidence(self, level: float = 0.95, n_d: float | None = None) -> ConfidenceBounds:
        """Confidence bounds at another ``level`` or number of averages ``n_d``."""
        return frf_confidence(
            self.H, self.coherence_sq, self.n_segments if n_d is None else n_d, level
        )

    def to_frd(self, drop_dc: bool = False) -> Any:
        """A :class:`control.FrequencyResponseData` with ``omega = 2 pi f`` (rad/s).

        Parameters
        ----------
        drop_dc : bool, default False
            Leave out the 0 Hz bin.
        """
        import control

        sl = slice(1, None) if drop_dc else slice(None)
        return control.FrequencyResponseData(self.H[sl], self.omega_rad_per_s[sl])

    @property
    def units(self) -> dict[str, str]:
        """Units (metadata): ``{"x": ..., "y": ..., "gain": "y/x"}`` as given to
        :func:`frequency_response` (default x in m, y in N: gain in N/m)."""
        x, y = self.settings.get("x_unit", "m"), self.settings.get("y_unit", "N")
        return {"x": x, "y": y, "gain": f"{y}/{x}"}

    def to_dataframe(self) -> pd.DataFrame:
        """One row per bin: ``freq_hz, gain_<unit>, phase_deg, coherence_sq, gain_lo_<unit>,
        gain_hi_<unit>, phase_lo_deg, phase_hi_deg, coherence_sq_lo, coherence_sq_hi``, the
        unit from :attr:`units` (``N_per_m`` for x in m, y in N; ``N_m_per_rad`` for x in
        rad, y in "N m")."""
        b = self.bounds
        u = unit_slug(self.units["gain"])
        return pd.DataFrame(
            {
                "freq_hz": self.freq_hz,
                f"gain_{u}": self.gain,
                "phase_deg": self.phase_deg,
                "coherence_sq": self.coherence_sq,
                f"gain_lo_{u}": b.gain_lo,
                f"gain_hi_{u}": b.gain_hi,
                "phase_lo_deg": np.degrees(b.phase_lo_rad),
                "phase_hi_deg": np.degrees(b.phase_hi_rad),
                "coherence_sq_lo": b.coherence_sq_lo,
                "coherence_sq_hi": b.coherence_sq_hi,
            }
        )

    def plot(self, ax: Any = None, band: Any = None, fit: Any = None, threshold: float = 0.67):
        """Bode-style plot (gain in N/mm, phase in deg, coherence^2 with threshold line).

        Parameters
        ----------
        ax : sequence of 3 matplotlib Axes, optional
            Gain, phase and coherence axes; a new figure is made if omitted.
        band : Band, optional
            Shaded on every panel.
        fit : ImpedanceFit, optional
            Its model response is overlaid on the band.
        threshold : float, default 0.67
            Coherence-squared threshold line.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from sysid.plot import plot_frf

        return plot_frf(self, axes=ax, band=band, fit=fit, threshold=threshold)


def frequency_response(
    x: ArrayLike,
    y: ArrayLike,
    fs_hz: float,
    *,
    window: str | ArrayLike = "hamming",
    nperseg: int | None = None,
    noverlap: int | None = None,
    nfft: int | None = None,
    detrend: bool | str = False,
    symmetric_window: bool = True,
    confidence_level: float = 0.95,
    max_nperseg: int | None = DEFAULT_MAX_NPERSEG,
    x_unit: str = "m",
    y_unit: str = "N",
) -> FrequencyResponse:
    """H1 frequency response, coherence and confidence bounds from input x(t), output y(t).

    Parameters
    ----------
    x : array_like, shape (N,)
        Input (e.g. length change in m), uniformly sampled, finite, not constant.
    y : array_like, shape (N,)
        Output (e.g. force in N), same length and sampling as ``x``.
    fs_hz : float
        Sample rate in Hz (> 0).
    window : str or array_like, default "hamming"
        Window name for :func:`scipy.signal.get_window` or the window samples themselves
        (then ``nperseg`` is its length).
    nperseg : int, optional
        Segment length; default MATLAB's ``fix(N / 4.5)`` (455 for N = 2048), capped at
        ``max_nperseg``.
    noverlap : int, optional
        Overlap in samples; default ``fix(nperseg / 2)`` (227), must be < nperseg.
    nfft : int, optional
        FFT length; default ``max(256, 2^nextpow2(nperseg))`` (512), must be >= nperseg.
    detrend : {False, "constant", "linear"}, default False
        Per-segment detrending (MATLAB ``cpsd`` does none; scipy's default would be
        "constant").
    symmetric_window : bool, default True
        Symmetric window as MATLAB ``hamming(L)`` (scipy's ``get_window`` default is the
        periodic form).
    confidence_level : float, default 0.95
        Level of the stored confidence bounds, in (0, 1).
    max_nperseg : int or None, default 4096
        Cap of the default segment length (ignored when ``nperseg`` or a window array is
        given; None: no cap, MATLAB's default for any length). See ``DEFAULT_MAX_NPERSEG``.
    x_unit, y_unit : str, default "m", "N"
        Units of x and y: metadata only (:attr:`FrequencyResponse.units`, column names of
        :meth:`FrequencyResponse.to_dataframe`); nothing is scaled.

    Returns
    -------
    FrequencyResponse

    Raises
    ------
    SysIdInputError
        Unequal lengths, NaN/inf samples, constant signals, records shorter than one
        segment, inconsistent Welch settings.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(2048)
    >>> frf = frequency_response(x, 3.0 * x, 333.0)
    >>> frf.n_segments, frf.freq_hz.size, frf.df_hz
    (7, 257, 0.650390625)
    """
    fs = positive("fs_hz", fs_hz)
    xa = as_signal("x", x)
    ya = as_signal("y", y)
    if xa.size != ya.size:
        raise SysIdInputError(
            f"y: has {ya.size} samples but x has {xa.size}; x and y must have equal length"
        )
    check_not_constant("x", xa)
    check_not_constant("y", ya)
    n = xa.size
    if detrend not in DETRENDS:
        raise SysIdInputError(
            f"detrend: got {detrend!r}, allowed values are False, constant, linear"
        )
    if isinstance(window, str):
        defaults = matlab_welch_defaults(n)
        if nperseg is None:
            L = defaults["nperseg"]
            if max_nperseg is not None:
                if int(max_nperseg) < 2:
                    raise SysIdInputError(f"max_nperseg: got {max_nperseg!r}, must be >= 2")
                L = min(L, int(max_nperseg))
            nperseg_rule = f"fix(N / 4.5) (MATLAB), capped at {max_nperseg}"
        else:
            L = int(nperseg)
            nperseg_rule = "given"
        window_name: str = window
        win_arr = None
    else:
        win_arr = np.asarray(window, dtype=float)
        if win_arr.ndim != 1 or win_arr.size < 2:
            raise SysIdInputError(
                f"window: expected a 1-D array of >= 2 samples, got {win_arr.shape}"
            )
        L = win_arr.size
        if nperseg is not None and int(nperseg) != L:
            raise SysIdInputError(f"nperseg: got {nperseg}, must equal len(window) = {L}")
        window_name = "custom"
        defaults = {"nperseg": L}
        nperseg_rule = "len(window)"
    if L < 2:
        raise SysIdInputError(
            f"nperseg: got {L} (record of {n} samples); a segment needs >= 2 samples"
        )
    if n < L:
        raise SysIdInputError(
            f"x: record of {n} samples is shorter than one Welch segment (nperseg = {L})"
        )
    ov = L // 2 if noverlap is None else int(noverlap)
    if not (0 <= ov < L):
        raise SysIdInputError(f"noverlap: got {ov}, must be in [0, nperseg) = [0, {L})")
    nf = max(256, 1 << int(np.ceil(np.log2(L)))) if nfft is None else int(nfft)
    if nf < L:
        raise SysIdInputError(f"nfft: got {nf}, must be >= nperseg = {L}")
    if win_arr is None:
        try:
            win_arr = signal.get_window(window_name, L, fftbins=not symmetric_window)
        except (ValueError, TypeError) as exc:
            raise SysIdInputError(f"window: {window!r} is not a scipy window ({exc})") from None
    kw = dict(
        fs=fs,
        window=win_arr,
        nperseg=L,
        noverlap=ov,
        nfft=nf,
        detrend=detrend,
        return_onesided=True,
        scaling="density",
    )
    freq, g_xx = signal.welch(xa, **kw)
    _, g_yy = signal.welch(ya, **kw)
    _, g_yx = signal.csd(xa, ya, **kw)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = g_yx / g_xx
        coh = np.abs(g_yx) ** 2 / (g_xx * g_yy)
    n_seg = n_welch_segments(n, L, ov)
    bounds = frf_confidence(H, coh, n_seg, confidence_level)
    settings: dict[str, Any] = {
        "estimator": "H1 = G_yx/G_xx (scipy.signal.csd(x, y) / scipy.signal.welch(x))",
        "window": window_name,
        "symmetric_window": bool(symmetric_window) if window_name != "custom" else None,
        "nperseg": L,
        "nperseg_rule": nperseg_rule,
        "noverlap": ov,
        "nfft": nf,
        "detrend": detrend,
        "onesided": True,
        "scaling": "density",
        "fs_hz": fs,
        "n_samples": n,
        "n_segments": n_seg,
        "samples_used": (n_seg - 1) * (L - ov) + L,
        "confidence_level": float(confidence_level),
        "confidence_method": "Bendat & Piersol (F-distribution circle; Fisher z for coherence)",
        "x_unit": str(x_unit),
        "y_unit": str(y_unit),
    }
    return FrequencyResponse(
        freq_hz=freq,
        H=H,
        coherence_sq=coh,
        G_xx=g_xx,
        G_yy=g_yy,
        G_yx=g_yx,
        n_segments=n_seg,
        n_samples=n,
        fs_hz=fs,
        settings=settings,
        bounds=bounds,
    )
