"""Nonparametric two-sided impulse response by correlation with pseudo-inverse order selection.

The method of Westwick & Kearney (2003, ch. 5, "pseudo-inverse based" IRF estimation), written
from its description:

1. Model: ``y(t) = dt sum_{tau = -L1..L2} h(tau) x(t - tau) + noise`` (two-sided, so that a
   derivative or any non-causal behaviour of a recorded impedance fits).
2. Biased correlation estimates from the demeaned signals:
   ``phi_xx(k) = 1/N sum_t x(t) x(t + k)``, ``phi_xy(tau) = 1/N sum_t x(t - tau) y(t)``.
3. Normal equations ``Phi h dt = phi_xy`` with ``Phi`` the Toeplitz matrix of ``phi_xx``
   over the lag range. A band-limited input makes ``Phi`` ill-conditioned, so it is solved
   through its eigen-decomposition ``Phi = V diag(lambda) V'``: with ``a_i = v_i' phi_xy``
   each eigenvector contributes ``a_i / lambda_i v_i`` to ``h dt`` and ``a_i^2 / lambda_i``
   to the variance of the model output.
4. The eigenvectors are ordered by that contribution and the number kept, ``k``, minimises the
   minimum description length ``MDL(k) = V_k (1 + k ln(N) / N)`` with
   ``V_k = phi_yy(0) - sum_{i <= k} a_i^2 / lambda_i`` the residual variance.
5. 95 % bounds: ``cov(h dt) = V_k / N sum_{i <= k} v_i v_i' / lambda_i`` (least-squares
   theory for white output noise in the kept subspace), ``h -+ z_0.975 sd``. Coloured noise
   and the bias of the discarded subspace are not included: the bounds are pointwise and
   nominal (:data:`BOUNDS_NOTE`).

The frequency response of the estimate is ``H(f) = dt sum_tau h(tau) exp(-j 2 pi f tau dt)``
(the H1 convention of :func:`sysid.frequency_response`: positive phase = y leads x); the
spring-damper(-mass) fit is (by default) an ordinary least-squares fit of
``K + j omega B (- omega^2 M)`` to it over the band, which by default runs from ``lo_hz`` to
the input's power bandwidth (:func:`sysid.input_bandwidth`): outside the input's band the
pseudo-inverse has discarded the response and H is not identified.

References
----------
Westwick DT, Kearney RE (2003). Identification of Nonlinear Physiological Systems. IEEE Press /
Wiley, ch. 5.
Rissanen J (1978). Modeling by shortest data description. Automatica 14:465-471.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy import linalg, stats

from sysid._validate import as_signal, check_not_constant, choice, positive
from sysid.errors import SysIdInputError

#: what the IRF's lower/upper columns are
BOUNDS_NOTE = (
    "pointwise and nominal: h -+ z sd at each lag separately, cov(h dt) = V_k / N sum_kept "
    "v v' / lambda (white output noise, the bias of the discarded eigenvectors left out); with "
    "the automatic (MDL) order the true IRF lay inside the 95 % bounds at only 52-72 % of the "
    "lags (0.945 with every eigenvector kept; benchmarks/sysid_accuracy.py irf-coverage), and "
    "all lags at once far less often: not a confidence band of the whole IRF"
)

IRF_METHOD = (
    "two-sided correlation IRF, Toeplitz normal equations solved by eigen-decomposition, "
    "eigenvectors ordered by output-variance contribution, order by minimum description length "
    "(Westwick & Kearney 2003, ch. 5)"
)


@dataclass(frozen=True, eq=False)
class ImpulseResponse:
    """A nonparametric impulse-response estimate and what is derived from it.

    Attributes
    ----------
    lags_s : ndarray, shape (M,)
        Lags in s (negative: y before x).
    irf : ndarray, shape (M,)
        ``h(tau)`` in (unit of y) / (unit of x) / s: N/(m s) for x in m, y in N.
    lower, upper : ndarray, shape (M,)
        Pointwise, nominal bounds of ``irf`` at ``level`` (:data:`BOUNDS_NOTE`: they
        under-cover with the automatic order).
    level : float
        Confidence level of the bounds.
    order : int
        Eigenvectors kept (the MDL choice).
    mdl : ndarray, shape (M,)
        ``MDL(k)`` for ``k = 1 .. M``.
    fs_hz : float
        Sample rate in Hz.
    n_samples : int
        Record length.
    freq_hz : ndarray
        Frequencies (Hz) of ``H``.
    H : ndarray of complex
        Frequency response of the IRF at ``freq_hz`` (unit of y / unit of x).
    fit : ImpedanceFit or None
        Spring-damper(-mass) fit to ``H`` over the band.
    band_hz : tuple of float
        Band of the fit (first and last bin).
    vaf : float
        Time-domain VAF of the IRF's prediction of the (demeaned) output.
    settings : dict
        Every option and the rule.
    """

    lags_s: NDArray[np.float64] = field(repr=False)
    irf: NDArray[np.float64] = field(repr=False)
    lower: NDArray[np.float64] = field(repr=False)
    upper: NDArray[np.float64] = field(repr=False)
    level: float
    order: int
    mdl: NDArray[np.float64] = field(repr=False)
    fs_hz: float
    n_samples: int
    freq_hz: NDArray[np.float64] = field(repr=False)
    H: NDArray[np.complex128] = field(repr=False)
    fit: Any
    band_hz: tuple[float, float]
    vaf: float
    settings: dict[str, Any] = field(repr=False)

    @property
    def stiffness(self) -> float:
        """K of the fit (unit of y / unit of x; N/m), NaN without a fit."""
        return self.fit.stiffness_N_per_m if self.fit is not None else float("nan")

    @property
    def damping(self) -> float:
        """B of the fit (unit of y s / unit of x; N s/m), NaN without a fit."""
        return self.fit.damping_Ns_per_m if self.fit is not None else float("nan")

    def frequency_response(self, freq_hz: ArrayLike) -> NDArray[np.complex128]:
        """``H(f) = dt sum_tau h(tau) exp(-j 2 pi f tau)`` at ``freq_hz`` (Hz)."""
        f = np.asarray(freq_hz, dtype=float)
        dt = 1.0 / self.fs_hz
        return (np.exp(-2j * np.pi * f[..., None] * self.lags_s) @ self.irf) * dt

    def predict(self, x: ArrayLike) -> NDArray[np.float64]:
        """Model output ``dt sum_tau h(tau) x(t - tau)`` (zeros outside the record)."""
        xa = as_signal("x", x)
        n_neg = int(self.settings["lags_negative"])
        full = np.convolve(xa, self.irf) / self.fs_hz
        return full[n_neg : n_neg + xa.size]

    def to_dataframe(self) -> pd.DataFrame:
        """``lag_s, irf, lower, upper`` (the ``irf.csv`` layout)."""
        return pd.DataFrame(
            {"lag_s": self.lags_s, "irf": self.irf, "lower": self.lower, "upper": self.upper}
        )

    def plot(self, ax: Any = None, unit: str = "N/(m s)") -> Any:
        """IRF with its bounds; returns the matplotlib Figure."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        if ax is None:
            fig, ax = plt.subplots(figsize=(6.0, 3.5), constrained_layout=True)
        else:
            fig = ax.figure
        t_ms = self.lags_s * 1000.0
        ax.fill_between(
            t_ms, self.lower, self.upper, color="C0", alpha=0.25, lw=0,
            label=f"{self.level:.0%} pointwise nominal bounds",
        )  # fmt: skip
        ax.plot(t_ms, self.irf, "C0", lw=1.2, label=f"IRF (order {self.order} of {t_ms.size})")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("Lag (ms)")
        ax.set_ylabel(f"IRF ({unit})")
        ax.legend(frameon=False, fontsize=7)
        return fig


#: fraction of the machine's available memory the IRF's matrices may take by default
IRF_MEMORY_FRACTION = 0.5


def irf_memory_bytes(n_lags: int, n_freq: int) -> int:
    """Peak memory (bytes) of :func:`impulse_response`'s matrices for ``n_lags`` lags in all.

    The Toeplitz matrix, its eigenvectors and LAPACK's copy (3 x 8 bytes x ``n_lags^2``), the
    kept eigenvectors (8 ``n_lags^2``), and the complex exponentials of the frequency response
    at ``n_freq`` bins (24 ``n_freq n_lags``: phase and complex values).
    """
    m, f = int(n_lags), int(n_freq)
    return 32 * m * m + 24 * f * m


def available_memory_bytes() -> int | None:
    """Memory the machine can give now (Linux ``MemAvailable``), or None when unknown."""
    import os

    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def max_irf_lags(n_freq: int, budget_bytes: float) -> int:
    """Most lags in all whose :func:`irf_memory_bytes` fits ``budget_bytes``."""
    a, b = 32.0, 24.0 * n_freq
    m = int((-b + np.sqrt(b * b + 4.0 * a * float(budget_bytes))) / (2.0 * a))
    while m > 0 and irf_memory_bytes(m, n_freq) > budget_bytes:
        m -= 1
    return m


def _check_memory(neg: int, pos: int, n: int, max_memory_bytes: float | None) -> None:
    """Refuse lag counts whose matrices would not fit the memory budget."""
    m = neg + pos + 1
    from sysid.frf import DEFAULT_MAX_NPERSEG, matlab_welch_defaults

    nfft = max(256, 1 << int(np.ceil(np.log2(min(matlab_welch_defaults(n)["nperseg"],
                                                   DEFAULT_MAX_NPERSEG) or 1))))  # fmt: skip
    n_freq = nfft // 2 + 1
    if max_memory_bytes is None:
        avail = available_memory_bytes()
        if avail is None:
            return
        budget = IRF_MEMORY_FRACTION * avail
        source = f"{IRF_MEMORY_FRACTION:.0%} of the {avail / 2**30:.3g} GiB available here"
    else:
        budget, source = float(max_memory_bytes), "max_memory_bytes"
    need = irf_memory_bytes(m, n_freq)
    if need > budget:
        m_max = max_irf_lags(n_freq, budget)
        raise SysIdInputError(
            f"lags: {neg} negative and {pos} positive ({m} lags in all) need about "
            f"{need / 2**30:.3g} GiB for the IRF's matrices (32 bytes x lags^2 + 24 bytes x "
            f"lags x {n_freq} bins), more than the "
            f"{budget / 2**30:.3g} GiB allowed ({source}); at most {m_max} lags in all "
            f"({(m_max - 1) // 2} each side)"
        )


def _lag_counts(lags: int | tuple[int, int] | None, fs: float) -> tuple[int, int]:
    if lags is None:
        m = max(2, int(round(0.05 * fs)))
        return m, m
    if isinstance(lags, (tuple, list)):
        if len(lags) != 2:
            raise SysIdInputError(f"lags: got {lags!r}, expected an int or (negative, positive)")
        neg, pos = int(lags[0]), int(lags[1])
    else:
        neg = pos = int(lags)
    if neg < 0 or pos < 0 or neg + pos < 1:
        raise SysIdInputError(f"lags: got {lags!r}, need >= 0 each and >= 2 lags in all")
    return neg, pos


def impulse_response(
    x: ArrayLike,
    y: ArrayLike,
    fs_hz: float,
    lags: int | tuple[int, int] | None = None,
    *,
    level: float = 0.95,
    order: int | None = None,
    band_hz: tuple[float, float] | None = None,
    lo_hz: float = 4.0,
    model: str = "spring-damper",
    objective: str = "least-squares",
    max_memory_bytes: float | None = None,
) -> ImpulseResponse:
    """Two-sided impulse response of y to x with pseudo-inverse (MDL) order selection.

    Parameters
    ----------
    x : array_like, shape (N,)
        Input (e.g. length change in m), uniformly sampled, finite, not constant.
    y : array_like, shape (N,)
        Output (e.g. force in N).
    fs_hz : float
        Sample rate in Hz.
    lags : int or (int, int), optional
        Lags each side (int) or (negative, positive) lag counts in samples; default
        ``round(0.05 fs)`` each side (50 ms).
    level : float, default 0.95
        Level of the bounds, in (0, 1).
    order : int, optional
        Number of eigenvectors to keep instead of the MDL choice (1 .. number of lags).
    band_hz : (float, float), optional
        Band of the K/B(/M) fit; default ``(lo_hz, input bandwidth)`` with the input bandwidth
        of :func:`sysid.input_bandwidth` on the Welch estimate of the same record.
    lo_hz : float, default 4.0
        Lower band limit used by the default band.
    model : {"spring-damper", "spring-damper-mass"}, default "spring-damper"
    objective : {"least-squares", "reference"}, default "least-squares"
        Objective of the fit to the IRF's frequency response (see :mod:`sysid.fit`).
        Least squares on the complex response weights every bin alike; the reference
        objective normalises by the top band bin, to which it is very sensitive (on the Kirsch
        trials of the muscle models it moved K by up to 37 % between the Welch and IRF
        responses, where least squares moved it by at most 2 %).
    max_memory_bytes : float, optional
        Memory budget of the IRF's matrices (:func:`irf_memory_bytes`); default
        :data:`IRF_MEMORY_FRACTION` of the machine's available memory (no limit when that is
        unknown). More lags than fit are refused with the largest count that fits.

    Returns
    -------
    ImpulseResponse

    Raises
    ------
    SysIdInputError
        Bad signals or settings, more lags than a quarter of the record or than fit in the
        memory budget.

    Examples
    --------
    >>> import numpy as np, sysid
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(4000)
    >>> y = 2.0 * x + 0.5 * np.roll(x, 1)  # h(0) dt = 2, h(1) dt = 0.5
    >>> r = sysid.impulse_response(x, y, 1000.0, lags=5)
    >>> np.round(r.irf[5:7] / 1000.0, 3).tolist()
    [2.0, 0.5]
    """
    from sysid.band import input_bandwidth
    from sysid.fit import MODELS, OBJECTIVES, fit_spring_damper
    from sysid.frf import frequency_response
    from sysid.vaf import vaf

    fs = positive("fs_hz", fs_hz)
    choice("model", model, MODELS)
    choice("objective", objective, OBJECTIVES)
    if not (0.0 < level < 1.0):
        raise SysIdInputError(f"level: got {level!r}, must be in (0, 1)")
    xa, ya = as_signal("x", x), as_signal("y", y)
    if xa.size != ya.size:
        raise SysIdInputError(f"y: has {ya.size} samples but x has {xa.size}; must be equal")
    check_not_constant("x", xa)
    check_not_constant("y", ya)
    n = xa.size
    neg, pos = _lag_counts(lags, fs)
    m = neg + pos + 1
    if 4 * m > n:
        raise SysIdInputError(f"lags: {m} lags need a record of at least {4 * m} samples, got {n}")
    _check_memory(neg, pos, n, max_memory_bytes)
    xd, yd = xa - xa.mean(), ya - ya.mean()
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    X, Y = np.fft.rfft(xd, nfft), np.fft.rfft(yd, nfft)
    r_xx = np.fft.irfft(np.abs(X) ** 2, nfft)[:m] / n  # phi_xx(k), k = 0 .. m-1
    c_xy = np.fft.irfft(np.conj(X) * Y, nfft) / n  # phi_xy(tau) at tau mod nfft
    taus = np.arange(-neg, pos + 1)
    phi_xy = c_xy[taus % nfft]
    phi_yy0 = float(yd @ yd) / n
    Phi = linalg.toeplitz(r_xx)
    lam, V = linalg.eigh(Phi)
    lam = np.maximum(lam, np.finfo(float).eps * max(float(lam[-1]), np.finfo(float).tiny))
    a = V.T @ phi_xy
    contrib = a**2 / lam
    rank = np.argsort(contrib)[::-1]
    resid = phi_yy0 - np.cumsum(contrib[rank])
    resid = np.maximum(resid, np.finfo(float).tiny * max(phi_yy0, 1.0))
    ks = np.arange(1, m + 1)
    mdl = resid * (1.0 + ks * np.log(n) / n)
    if order is None:
        k = int(np.argmin(mdl)) + 1
        order_rule = "minimum description length"
    else:
        k = int(order)
        if not (1 <= k <= m):
            raise SysIdInputError(f"order: got {order!r}, must be in [1, {m}]")
        order_rule = "given"
    keep = rank[:k]
    Vk = V[:, keep]
    h_dt = Vk @ (a[keep] / lam[keep])
    noise_var = float(resid[k - 1])
    var_h_dt = noise_var / n * np.einsum("ij,j,ij->i", Vk, 1.0 / lam[keep], Vk)
    z = float(stats.norm.ppf(0.5 + level / 2.0))
    h = h_dt * fs
    sd = np.sqrt(np.maximum(var_h_dt, 0.0)) * fs
    lags_s = taus / fs

    # frequency response and fit on the band where the input has power
    frf = frequency_response(xa, ya, fs)
    freq = frf.freq_hz
    H = (np.exp(-2j * np.pi * freq[:, None] * lags_s[None, :]) @ h) / fs
    if band_hz is None:
        band_lo, band_hi = float(lo_hz), input_bandwidth(frf, lo_hz)
        band_rule = "lo_hz to the input's power bandwidth (sysid.input_bandwidth)"
    else:
        band_lo, band_hi = float(band_hz[0]), float(band_hz[1])
        band_rule = "given"
    idx = np.nonzero((freq >= band_lo) & (freq <= band_hi))[0]
    n_par = 3 if model == "spring-damper-mass" else 2
    fit = None
    if idx.size >= n_par:
        fit = fit_spring_damper(
            SimpleNamespace(freq_hz=freq, H=H), idx, objective=objective, model=model
        )
    full = np.convolve(xd, h_dt)[neg : neg + n]
    settings = {
        "method": IRF_METHOD,
        "lags_negative": neg,
        "lags_positive": pos,
        "n_lags": m,
        "order": k,
        "order_rule": order_rule,
        "noise_variance": noise_var,
        "bounds": BOUNDS_NOTE,
        "level": float(level),
        "band_rule": band_rule,
        "fit_objective": f"{objective} on the IRF's frequency response",
        "model": model,
        "fs_hz": fs,
        "n_samples": n,
    }
    return ImpulseResponse(
        lags_s=lags_s,
        irf=h,
        lower=h - z * sd,
        upper=h + z * sd,
        level=float(level),
        order=k,
        mdl=mdl,
        fs_hz=fs,
        n_samples=n,
        freq_hz=freq,
        H=H,
        fit=fit,
        band_hz=(float(freq[idx[0]]), float(freq[idx[-1]])) if idx.size else (np.nan, np.nan),
        vaf=vaf(yd, full),
        settings=settings,
    )
