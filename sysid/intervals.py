"""Confidence intervals of fitted K, B (and M) that are honest for overlapping Welch segments.

Rule: a **delete-a-group jackknife over the Welch segments, corrected for their overlap**.

1. The per-segment cross and auto periodograms ``S_yx,i``, ``S_xx,i`` (the same window,
   segmentation, detrending and scaling as :func:`sysid.frequency_response`; their mean is the
   Welch estimate) are summed over ``G`` contiguous groups of segments (``G`` = the number of
   segments, at most ``max_groups``).
2. Leaving out group ``g`` gives ``H_(-g) = (sum S_yx - S_yx,g) / (sum S_xx - S_xx,g)`` on the
   band bins, refitted with the same objective and model: ``theta_(-g)``. The jackknife
   variance is ``v_J = (G - 1) / G * sum_g (theta_(-g) - mean)^2`` (Quenouille, Tukey).
3. ``v_J`` treats the groups as independent; overlapping segments are not. Adjacent segments
   of a window ``w`` overlapping by ``D`` samples have periodograms correlated by
   ``rho = (sum_t w(t) w(t + D) / sum_t w^2)^2`` for a Gaussian process (Welch 1967; 0.235 for
   a Hamming window at 50 % overlap). With ``C`` the correlation matrix of the group sums
   this gives, for the linearised estimator, ``E[v_J] / var(theta) = G tr(M C) / ((G - 1)
   1'C1)`` (``M`` the centring matrix), so ``v_J`` is multiplied by the inverse (1.108 for
   7 Hamming segments at 50 % overlap, ``rho = 0.055``).
4. The interval is ``theta -+ t_nu se`` with Satterthwaite's degrees of freedom of the
   quadratic form, ``nu = tr(M C)^2 / tr((M C)^2)`` (``G - 1`` for independent groups; 5.98
   for the 7 segments of the Kirsch protocol, t = 2.45).

Measured (``python benchmarks/sysid_accuracy.py coverage``: 200 draws of a new input and
20 dB output noise each, spring-damper K 3712 N/m, B 13.7 N s/m, 2048 samples, band 4 Hz to
the bandwidth, 15 / 35 / 90 Hz): coverage of the true K and B 97-99 % with the reference
objective, whose jackknife standard errors are 1.3-1.5 times the realised scatter (the quartic,
top-bin-normalised objective is strongly nonlinear, and the jackknife overstates the variance
of nonlinear estimators, Efron & Stein 1981), so these intervals are conservative; 94.5-98 %
with the least-squares objective (1.02-1.15 times). The analytic standard errors of the fit,
as +-1.96 se, covered 62-95 % (K) and 64-72 % (B) with the reference objective.

Why not a bootstrap over segments: with the 7 segments of a 2048-sample record a bootstrap has
few distinct resamples, under-covers by ``(n - 1) / n`` and, resampling overlapping segments
as if independent, is too narrow by the same overlap factor; a block bootstrap over
non-overlapping blocks of segments leaves 3-4 blocks. The jackknife uses every segment, is
exact for the linear part of the estimator and its overlap correction is known in closed form.
The analytic standard errors of :func:`sysid.fit_spring_damper` ignore the correlation of
adjacent bins through the window and were 1.5-2.3 times too small for B.

Assumptions: output noise uncorrelated with the input, stationary over the record, broad-band
compared with a bin; the correction is that of a Gaussian process. Bias errors (leakage,
a wrong model) are not covered.

References
----------
Welch PD (1967). IEEE Trans Audio Electroacoust 15(2):70-73.
Efron B, Stein C (1981). The jackknife estimate of variance. Ann Stat 9(3):586-596.
Satterthwaite FE (1946). Biometrics Bulletin 2(6):110-114.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal, stats

from sysid._validate import as_signal
from sysid.errors import SysIdInputError

INTERVAL_METHOD = (
    "delete-a-group jackknife over Welch segments (refit per left-out group), variance "
    "corrected for the segment overlap (Welch 1967 periodogram correlation), Student t with "
    "Satterthwaite degrees of freedom"
)


@dataclass(frozen=True, eq=False)
class ParameterIntervals:
    """Confidence intervals of a fitted impedance.

    Attributes
    ----------
    level : float
        Confidence level (e.g. 0.95).
    stiffness_ci_N_per_m, damping_ci_Ns_per_m : tuple of float
        ``(lo, hi)`` of K (N/m for x in m, y in N) and B (N s/m).
    mass_ci_kg : tuple of float or None
        ``(lo, hi)`` of M (kg) for the mass model.
    stderr : ndarray, shape (p,)
        Overlap-corrected jackknife standard errors of ``[K, B(, M)]``.
    n_groups : int
        Groups of segments left out in turn.
    n_segments : int
        Welch segments.
    overlap_inflation : float
        Factor applied to the plain jackknife variance (1 for non-overlapping segments).
    dof : float
        Degrees of freedom of the t quantile.
    replicates : ndarray, shape (G, p)
        The leave-one-group-out estimates.
    method : str
        The rule (``INTERVAL_METHOD``).
    """

    level: float
    stiffness_ci_N_per_m: tuple[float, float]
    damping_ci_Ns_per_m: tuple[float, float]
    mass_ci_kg: tuple[float, float] | None
    stderr: NDArray[np.float64] = field(repr=False)
    n_groups: int
    n_segments: int
    overlap_inflation: float
    dof: float
    replicates: NDArray[np.float64] = field(repr=False)
    method: str = INTERVAL_METHOD

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the ``fit.json`` keys ``stiffness_ci95_N_per_m`` etc. at 95 %)."""
        pct = f"{round(100 * self.level):d}"
        d: dict[str, Any] = {
            f"stiffness_ci{pct}_N_per_m": list(self.stiffness_ci_N_per_m),
            f"damping_ci{pct}_Ns_per_m": list(self.damping_ci_Ns_per_m),
        }
        if self.mass_ci_kg is not None:
            d[f"mass_ci{pct}_kg"] = list(self.mass_ci_kg)
        d["intervals"] = {
            "level": self.level,
            "method": self.method,
            "n_groups": self.n_groups,
            "n_segments": self.n_segments,
            "overlap_inflation": self.overlap_inflation,
            "dof": self.dof,
            "stderr": [float(s) for s in self.stderr],
        }
        return d


def segment_periodograms(
    x: ArrayLike, y: ArrayLike, frf: Any, bins: ArrayLike | None = None
) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """Per-segment cross and auto periodograms with the Welch settings of ``frf``.

    Parameters
    ----------
    x, y : array_like, shape (N,)
        The input and output ``frf`` was computed from.
    frf : FrequencyResponse
        Its ``settings`` give window, nperseg, noverlap, nfft, detrend and scaling.
    bins : array_like of int, optional
        Bins to return (default all).

    Returns
    -------
    S_yx : ndarray of complex, shape (n_segments, n_bins)
        ``conj(X_i) Y_i`` with one-sided density scaling (their mean is ``frf.G_yx``).
    S_xx : ndarray, shape (n_segments, n_bins)
        ``|X_i|^2`` likewise (mean ``frf.G_xx``).
    """
    s = frf.settings
    if s.get("window") == "custom":
        raise SysIdInputError("frf: computed with a custom window array; not supported here")
    xa, ya = as_signal("x", x), as_signal("y", y)
    if xa.size != s["n_samples"] or ya.size != s["n_samples"]:
        raise SysIdInputError(
            f"x, y: have {xa.size}, {ya.size} samples, frf was computed from {s['n_samples']}"
        )
    L, ov, nfft, fs = int(s["nperseg"]), int(s["noverlap"]), int(s["nfft"]), float(s["fs_hz"])
    win = signal.get_window(s["window"], L, fftbins=not s["symmetric_window"])
    step = L - ov
    n_seg = int(s["n_segments"])
    scale = np.full(nfft // 2 + 1, 2.0 / (fs * np.sum(win**2)))
    scale[0] /= 2.0
    if nfft % 2 == 0:
        scale[-1] /= 2.0
    sel = np.arange(scale.size) if bins is None else np.asarray(bins, dtype=np.intp)
    S_yx = np.empty((n_seg, sel.size), dtype=complex)
    S_xx = np.empty((n_seg, sel.size))
    chunk = max(1, 2**22 // max(L, nfft))  # about 4 M samples per block of segments
    for first in range(0, n_seg, chunk):
        rows = np.arange(first, min(first + chunk, n_seg))
        idx = rows[:, None] * step + np.arange(L)[None, :]
        segs_x, segs_y = xa[idx], ya[idx]
        if s["detrend"]:
            segs_x = signal.detrend(segs_x, axis=-1, type=s["detrend"])
            segs_y = signal.detrend(segs_y, axis=-1, type=s["detrend"])
        X = np.fft.rfft(segs_x * win, n=nfft, axis=-1)[:, sel]
        Y = np.fft.rfft(segs_y * win, n=nfft, axis=-1)[:, sel]
        S_yx[rows] = np.conj(X) * Y * scale[sel]
        S_xx[rows] = np.abs(X) ** 2 * scale[sel]
    return S_yx, S_xx


def _group_correlation(
    win: NDArray[np.float64], step: int, group_of: NDArray[np.intp], n_groups: int
) -> NDArray[np.float64]:
    """Correlation matrix ``C`` of the group sums of overlapping segments' periodograms:
    ``C[g, h] = sum_{i in g, j in h} rho_|i - j|`` with ``rho_l`` the periodogram
    correlation of segments ``l`` apart (Welch 1967), zero once they no longer overlap."""
    L = win.size
    e = float(np.sum(win**2))
    n_seg = group_of.size
    C = np.zeros((n_groups, n_groups))
    np.add.at(C, (group_of, group_of), 1.0)
    lag = 1
    while lag < n_seg and lag * step < L:
        shift = lag * step
        rho = (float(np.sum(win[: L - shift] * win[shift:])) / e) ** 2
        a, b = group_of[:-lag], group_of[lag:]
        np.add.at(C, (a, b), rho)
        np.add.at(C, (b, a), rho)
        lag += 1
    return C


def refit(
    freq_hz: ArrayLike,
    H: ArrayLike,
    fit: Any,
    *,
    max_iter: int = 100,
    rtol: float = 1e-10,
) -> NDArray[np.float64]:
    """Refit many frequency responses on the same bins at once (vectorised replicates).

    Minimises the objective of :func:`sysid.fit_spring_damper` for each row of ``H``:
    ``"least-squares"`` in closed form (the model is linear in K, B, M); ``"reference"``
    (``sum_i (e_g,i^2 + e_phi,i^2)^2``, normalised by each row's top-bin gain and phase) by
    damped Newton iterations from ``fit.params`` (gradient exact, Hessian without the
    ``e d2e`` terms, step halving while the objective rises), to a relative step < ``rtol``;
    a fit with a delay (``fit.delay_s`` set, :func:`sysid.fit.fit_delayed`) by the same delay
    search, row by row.

    Parameters
    ----------
    freq_hz : array_like, shape (n,)
        Bin frequencies in Hz.
    H : array_like of complex, shape (r, n)
        One frequency response per row.
    fit : ImpedanceFit
        Gives the objective, the model and the starting point.
    max_iter : int, default 100
    rtol : float, default 1e-10

    Returns
    -------
    ndarray, shape (r, p)
        ``[K, B(, M)]`` per row.
    """
    w = 2.0 * np.pi * np.asarray(freq_hz, dtype=float)
    Hr = np.atleast_2d(np.asarray(H, dtype=complex))
    n_par = fit.params.size
    ones, zeros = np.ones_like(w), np.zeros_like(w)
    dre = np.column_stack([ones, zeros] + ([-(w**2)] if n_par > 2 else []))  # d Re / d p
    dim = np.column_stack([zeros, w] + ([zeros] if n_par > 2 else []))  # d Im / d p
    if getattr(fit, "delay_s", None) is not None:
        from sysid.fit import delay_search

        # the delay is searched again per row, over the range of the whole-record fit's search
        return np.array([delay_search(freq_hz, row, n_par)[1] for row in Hr])
    if fit.objective == "least-squares":
        A = np.vstack([dre, dim])
        rhs = np.concatenate([Hr.real, Hr.imag], axis=1)
        return np.linalg.lstsq(A, rhs.T, rcond=None)[0].T
    G, phi = np.abs(Hr), np.angle(Hr)
    g_n = np.where(G[:, -1] > 1e-300, G[:, -1], 1.0)[:, None]
    p_n = np.where(np.abs(phi[:, -1]) > 1e-12, phi[:, -1], 1.0)[:, None]

    def parts(P):
        re = P[:, :1] - (P[:, 2:3] * w**2 if n_par > 2 else 0.0)
        im = P[:, 1:2] * w
        g2 = np.maximum(re**2 + im**2, np.finfo(float).tiny)
        g = np.sqrt(g2)
        e_g = (g - G) / g_n
        e_p = (np.arctan2(im, re) - phi) / p_n
        q = e_g**2 + e_p**2
        # d e / d p, shape (r, n, p)
        dg = (re[..., None] * dre + im[..., None] * dim) / g[..., None]
        dph = (re[..., None] * dim - im[..., None] * dre) / g2[..., None]
        deg, dep = dg / g_n[..., None], dph / p_n[..., None]
        return q, e_g, e_p, deg, dep

    P = np.tile(np.asarray(fit.params, dtype=float), (Hr.shape[0], 1))
    q, e_g, e_p, deg, dep = parts(P)
    cost = np.sum(q**2, axis=1)
    for _ in range(int(max_iter)):
        dq = 2.0 * (e_g[..., None] * deg + e_p[..., None] * dep)
        grad = np.einsum("rn,rnp->rp", 2.0 * q, dq)
        hess = 2.0 * np.einsum("rnp,rnq->rpq", dq, dq) + 4.0 * (
            np.einsum("rn,rnp,rnq->rpq", q, deg, deg) + np.einsum("rn,rnp,rnq->rpq", q, dep, dep)
        )
        step = -np.linalg.solve(hess, grad[..., None])[..., 0]
        lam = np.ones((P.shape[0], 1))
        for _ in range(30):  # halve each row's step until its cost does not rise
            trial = P + lam * step
            qt, egt, ept, dgt, dpt = parts(trial)
            ct = np.sum(qt**2, axis=1)
            worse = ct > cost * (1.0 + 1e-12)
            if not worse.any():
                break
            lam[worse] *= 0.5
        P, q, e_g, e_p, deg, dep, cost = trial, qt, egt, ept, dgt, dpt, ct
        if np.all(np.abs(lam * step) <= rtol * np.maximum(np.abs(P), 1e-300)):
            break
    return P


def fit_intervals(
    x: ArrayLike,
    y: ArrayLike,
    frf: Any,
    band: Any,
    fit: Any,
    level: float = 0.95,
    *,
    max_groups: int = 20,
) -> ParameterIntervals:
    """Confidence intervals of a spring-damper(-mass) fit by an overlap-corrected jackknife.

    Parameters
    ----------
    x, y : array_like, shape (N,)
        The input and output (after any offset removal) ``frf`` was computed from.
    frf : FrequencyResponse
        The Welch estimate that was fitted.
    band : Band or array_like of int
        The fitted bins (kept fixed for every replicate).
    fit : ImpedanceFit
        The fit on the whole record; its objective and model are reused.
    level : float, default 0.95
        Confidence level, in (0, 1).
    max_groups : int, default 20
        Most groups of contiguous segments (long records: fewer refits), >= 3.

    Returns
    -------
    ParameterIntervals

    Raises
    ------
    SysIdInputError
        Fewer than 3 segments, inconsistent ``x``/``y``/``frf``, bad ``level``.
    """

    if not (0.0 < level < 1.0):
        raise SysIdInputError(f"level: got {level!r}, must be in (0, 1)")
    if int(max_groups) < 3:
        raise SysIdInputError(f"max_groups: got {max_groups!r}, must be >= 3")
    idx = np.asarray(band.indices if hasattr(band, "indices") else band, dtype=np.intp)
    S_yx, S_xx = segment_periodograms(x, y, frf, idx)
    n_seg = S_yx.shape[0]
    if n_seg < 3:
        raise SysIdInputError(f"frf: has {n_seg} Welch segment(s); the jackknife needs at least 3")
    # the segments must reproduce the Welch estimate (same x, y, settings)
    g_xx = np.asarray(frf.G_xx)[idx]
    if not np.allclose(S_xx.mean(axis=0), g_xx, rtol=1e-9, atol=1e-300):
        raise SysIdInputError("x: does not reproduce frf.G_xx; pass the signals frf came from")
    G = min(n_seg, int(max_groups))
    groups = np.array_split(np.arange(n_seg), G)
    group_of = np.empty(n_seg, dtype=np.intp)
    for g, members in enumerate(groups):
        group_of[members] = g
    Tyx, Txx = S_yx.sum(axis=0), S_xx.sum(axis=0)
    gyx = np.zeros((G, idx.size), dtype=complex)
    gxx = np.zeros((G, idx.size))
    np.add.at(gyx, group_of, S_yx)
    np.add.at(gxx, group_of, S_xx)
    f = np.asarray(frf.freq_hz, dtype=float)[idx]
    H_reps = (Tyx[None, :] - gyx) / (Txx[None, :] - gxx)
    R = refit(f, H_reps, fit)
    p_hat = fit.params
    v_plain = (G - 1) / G * np.sum((R - R.mean(axis=0)) ** 2, axis=0)
    s = frf.settings
    win = signal.get_window(s["window"], int(s["nperseg"]), fftbins=not s["symmetric_window"])
    C = _group_correlation(win, int(s["nperseg"]) - int(s["noverlap"]), group_of, G)
    M = np.eye(G) - 1.0 / G
    MC = M @ C
    tr_mc = float(np.trace(MC))
    inflation = (G - 1) * float(C.sum()) / (G * tr_mc)
    dof = tr_mc**2 / float(np.trace(MC @ MC))
    se = np.sqrt(v_plain * inflation)
    t = float(stats.t.ppf(0.5 + level / 2.0, dof))
    lo, hi = p_hat - t * se, p_hat + t * se
    return ParameterIntervals(
        level=float(level),
        stiffness_ci_N_per_m=(float(lo[0]), float(hi[0])),
        damping_ci_Ns_per_m=(float(lo[1]), float(hi[1])),
        mass_ci_kg=(float(lo[2]), float(hi[2])) if p_hat.size > 2 else None,
        stderr=se,
        n_groups=G,
        n_segments=n_seg,
        overlap_inflation=float(inflation),
        dof=float(dof),
        replicates=R,
    )
