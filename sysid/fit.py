"""Parametric impedance fits on the analysis band: spring-damper and spring-damper-mass.

Model (Kirsch et al. 1994; Millard et al. 2023 §3.1, App. D)::

    H(j omega) = K + j omega B            ("spring-damper")
    H(j omega) = K + j omega B - omega^2 M  ("spring-damper-mass")

Objectives
----------
``"reference"`` (default; ``fitSpringDamperToGainAndPhaseProfiles.m`` and
``calcFrequencyDomainSquaredError.m``, spec kirsch1994 §4.2)
    Per-bin errors ``e_g = (|H_m| - G) / G_n`` and ``e_phi = (angle H_m - phi) / phi_n``,
    normalised by the gain and phase of the highest band bin, no phase wrapping; the residual
    handed to Levenberg-Marquardt is the already squared ``r_i = c (e_g^2 + e_phi^2) / n``
    with ``c = 1 / max(sum r_i(x0), 1)``, so the effective objective is quartic. Parameters
    are scaled by the straight-line initial guess ``G ~ d0 omega + k0`` (``numpy.polyfit``),
    entries < 1 replaced by 1, and LM starts at ``[1, 1]`` (``K = k0``, ``B = d0``).
``"least-squares"``
    Ordinary least squares on the complex FRF: residuals ``Re(H_m - H)``, ``Im(H_m - H)``
    (N/m), same start.

For the mass model the start is the linear least-squares solution for (K, B, M) and the
mass is scaled by its starting magnitude.

Standard errors (written to ``fit.json`` as ``*_stderr_nominal``, :data:`STDERR_NOTE`) are
``sqrt(diag(s^2 (J^T J)^-1))`` with ``J`` the Jacobian of the unsquared
residual vector (``[e_g, e_phi]`` for "reference", ``[Re, Im]`` for "least-squares") at the
solution and ``s^2 = sum e^2 / (2 n - p)``. (The Jacobian of the reference's squared residual
vanishes at a perfect fit and gives no usable covariance.) Band bins are correlated through
the Welch window, so the errors are approximate: with 7 Hamming segments and 20 dB white
output noise the realised scatter of B over noise realisations was 1.5-2.3 times the reported
standard error (K: 0.5-1.5 times).

If the gain or phase of the highest band bin is zero (a pure spring has zero phase), the
reference normalisation would divide by zero; 1 is used instead.

Optimiser: :func:`scipy.optimize.least_squares` with ``method="lm"`` (MINPACK), analytic
Jacobians, tolerances ``ftol = xtol = gtol = 1e-8`` (MATLAB ``lsqnonlin`` defaults are
1e-6), no bounds (K and B may come out negative, as in the reference).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize

from sysid._validate import choice
from sysid.errors import SysIdInputError

OBJECTIVES = ("reference", "least-squares")

#: what the analytic standard errors are (they are written as ``*_stderr_nominal``)
STDERR_NOTE = (
    "nominal: sqrt(diag(s^2 (J'J)^-1)) at the solution, treating the band bins as independent; "
    "Welch bins are correlated through the window, and over noise draws +-1.96 of these covered "
    "the true K, B only 58-85 % of the time (benchmarks/sysid_accuracy.py user; 42-91 % in "
    "issue 24); use the *_ci95 intervals"
)

#: the delay of :func:`fit_delayed` is searched in [-DELAY_MAX_CYCLES / f_hi, +DELAY_MAX_CYCLES /
#: f_hi] (f_hi the top band bin): beyond half a cycle at the top frequency a delay cannot be told
#: from one a cycle shorter
DELAY_MAX_CYCLES = 0.5
#: points of the delay grid before the local refinement
DELAY_GRID = 401
MODELS = ("spring-damper", "spring-damper-mass")


@dataclass(frozen=True, eq=False)
class ImpedanceFit:
    """A fitted spring-damper (optionally with mass).

    Attributes
    ----------
    stiffness_N_per_m : float
        K in N/m.
    damping_Ns_per_m : float
        B in N s/m.
    mass_kg : float or None
        M in kg (None for the spring-damper model).
    stiffness_stderr_N_per_m, damping_stderr_Ns_per_m : float
        Standard errors.
    mass_stderr_kg : float or None
    model, objective : str
    n_bins : int
        Number of band bins fitted.
    band_hz : tuple of float
        First and last band bin frequencies.
    success : bool
        Optimiser success flag.
    message : str
        Optimiser message.
    nfev : int
        Function evaluations.
    cost : float
        Final ``0.5 sum r^2`` of the optimised residual.
    initial : dict
        Initial guess (physical units) and parameter scaling.
    covariance : ndarray
        Parameter covariance in physical units (p x p).
    delay_s : float or None
        Pure delay ``tau`` (s) of the model ``(K + j omega B - omega^2 M) exp(-j omega tau)``
        when it was estimated (:func:`fit_delayed`); None: no delay in the model.
    """

    stiffness_N_per_m: float
    damping_Ns_per_m: float
    mass_kg: float | None
    stiffness_stderr_N_per_m: float
    damping_stderr_Ns_per_m: float
    mass_stderr_kg: float | None
    model: str
    objective: str
    n_bins: int
    band_hz: tuple[float, float]
    success: bool
    message: str
    nfev: int
    cost: float
    initial: dict[str, Any] = field(default_factory=dict, repr=False)
    covariance: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0)), repr=False)
    delay_s: float | None = None

    @property
    def params(self) -> NDArray[np.float64]:
        """``[K, B]`` or ``[K, B, M]`` in SI units."""
        p = [self.stiffness_N_per_m, self.damping_Ns_per_m]
        if self.mass_kg is not None:
            p.append(self.mass_kg)
        return np.asarray(p)

    def response(self, freq_hz: ArrayLike) -> NDArray[np.complex128]:
        """Model ``H(j 2 pi f)`` in N/m at ``freq_hz`` (Hz), the delay included."""
        w = 2.0 * np.pi * np.asarray(freq_hz, dtype=float)
        h = model_response(self.params, w)
        return h if self.delay_s is None else h * np.exp(-1j * w * self.delay_s)

    def gain_N_per_m(self, freq_hz: ArrayLike) -> NDArray[np.float64]:
        """Model gain in N/m."""
        return np.abs(self.response(freq_hz))

    def phase_rad(self, freq_hz: ArrayLike) -> NDArray[np.float64]:
        """Model phase ``atan2(Im, Re)`` in rad (positive: force leads length)."""
        return np.angle(self.response(freq_hz))

    def time_response(
        self, x: ArrayLike, xdot: ArrayLike, xddot: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """Model force ``K x + B xdot (+ M xddot)`` in N from x (m), xdot (m/s), xddot (m/s^2)
        (without the delay: pass delayed signals for a fit with ``delay_s``)."""
        f = self.stiffness_N_per_m * np.asarray(x, float) + self.damping_Ns_per_m * np.asarray(
            xdot, float
        )
        if self.mass_kg is not None:
            if xddot is None:
                raise SysIdInputError("xddot: required for the spring-damper-mass model")
            f = f + self.mass_kg * np.asarray(xddot, float)
        return f

    def to_transfer_function(self) -> Any:
        """The fitted model as a :class:`control.TransferFunction` of ``s`` (rad/s).

        ``K + B s`` (spring-damper) or ``K + B s + M s^2`` (with mass): an improper transfer
        function (numerator order above the denominator's), which python-control evaluates
        and combines but cannot simulate on its own; in the unit of y per unit of x (N/m).
        A fitted delay (``delay_s``) is not included (a pure delay is not rational: multiply by
        ``control.pade(delay_s, n)`` for an approximation).

        Returns
        -------
        control.TransferFunction

        Examples
        --------
        >>> import numpy as np, sysid
        >>> f = sysid.ImpedanceFit(3712.0, 13.7, None, 0.0, 0.0, None, "spring-damper",
        ...                        "reference", 2, (4.0, 15.0), True, "", 1, 0.0)
        >>> bool(np.isclose(f.to_transfer_function()(2j * np.pi * 10.0), f.response(10.0)))
        True
        """
        import control

        num = [self.damping_Ns_per_m, self.stiffness_N_per_m]
        if self.mass_kg is not None:
            num = [self.mass_kg, *num]
        return control.TransferFunction(num, [1.0])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (SI units)."""
        d: dict[str, Any] = {
            "model": self.model,
            "objective": self.objective,
            "stiffness_N_per_m": self.stiffness_N_per_m,
            "damping_Ns_per_m": self.damping_Ns_per_m,
            "stiffness_N_per_m_stderr_nominal": self.stiffness_stderr_N_per_m,
            "damping_Ns_per_m_stderr_nominal": self.damping_stderr_Ns_per_m,
        }
        if self.mass_kg is not None:
            d["mass_kg"] = self.mass_kg
            d["mass_kg_stderr_nominal"] = self.mass_stderr_kg
        if self.delay_s is not None:
            d["delay_s"] = self.delay_s
        d["stderr_nominal_note"] = STDERR_NOTE
        d.update(
            n_bins=self.n_bins,
            optimizer_success=self.success,
            optimizer_message=self.message,
            nfev=self.nfev,
            initial=self.initial,
        )
        return d


def model_response(params: ArrayLike, omega: ArrayLike) -> NDArray[np.complex128]:
    """``K + j omega B (- omega^2 M)`` for ``params = [K, B(, M)]`` at ``omega`` (rad/s)."""
    p = np.asarray(params, dtype=float)
    w = np.asarray(omega, dtype=float)
    re = p[0] - (w**2 * p[2] if p.size > 2 else 0.0)
    return re + 1j * w * p[1]


def _gain_phase_jac(p: NDArray[np.float64], w: NDArray[np.float64]):
    """Model gain, phase and their Jacobians w.r.t. (K, B[, M]) in physical units."""
    h = model_response(p, w)
    a, b = h.real, h.imag
    g = np.abs(h)
    g2 = np.maximum(g**2, np.finfo(float).tiny)
    g = np.sqrt(g2)
    dre = [np.ones_like(w), np.zeros_like(w)]  # d Re / d(K, B)
    dim = [np.zeros_like(w), w]  # d Im / d(K, B)
    if p.size > 2:
        dre.append(-(w**2))
        dim.append(np.zeros_like(w))
    dre_a, dim_a = np.column_stack(dre), np.column_stack(dim)
    dg = (a[:, None] * dre_a + b[:, None] * dim_a) / g[:, None]
    dphi = (a[:, None] * dim_a - b[:, None] * dre_a) / g2[:, None]
    return g, np.angle(h), dg, dphi, dre_a, dim_a


def fit_spring_damper(
    frf: Any,
    band: Any,
    objective: str = "reference",
    model: str = "spring-damper",
    *,
    ftol: float = 1e-8,
    xtol: float = 1e-8,
    gtol: float = 1e-8,
    max_nfev: int | None = None,
) -> ImpedanceFit:
    """Fit ``K + j omega B`` (optionally ``- omega^2 M``) to a frequency response on a band.

    Parameters
    ----------
    frf : FrequencyResponse
        Any object with ``freq_hz`` (Hz) and complex ``H`` (N/m) arrays.
    band : Band or array_like of int
        The bins to fit (a :class:`~sysid.band.Band` must be ``ok``).
    objective : {"reference", "least-squares"}, default "reference"
        See the module docstring.
    model : {"spring-damper", "spring-damper-mass"}, default "spring-damper"
    ftol, xtol, gtol : float, default 1e-8
        :func:`scipy.optimize.least_squares` tolerances.
    max_nfev : int, optional
        Evaluation limit (scipy default ``100 (p + 1)`` for LM).

    Returns
    -------
    ImpedanceFit

    Raises
    ------
    SysIdInputError
        Unknown objective/model, unusable band, fewer bins than parameters, non-finite H.
    """
    choice("objective", objective, OBJECTIVES)
    choice("model", model, MODELS)
    if hasattr(band, "ok"):
        if not band.ok:
            raise SysIdInputError(f"band: not usable for a fit ({band.reason})")
        idx = np.asarray(band.indices, dtype=np.intp)
    else:
        idx = np.asarray(band, dtype=np.intp)
    n_par = 3 if model == "spring-damper-mass" else 2
    if idx.size < n_par:
        raise SysIdInputError(
            f"band: has {idx.size} bin(s), the {model} model needs at least {n_par}"
        )
    f = np.asarray(frf.freq_hz, dtype=float)[idx]
    H = np.asarray(frf.H, dtype=complex)[idx]
    if not np.all(np.isfinite(H)):
        raise SysIdInputError("H: non-finite values in the band (G_xx = 0 at some bin?)")
    w = 2.0 * np.pi * f
    G, phi = np.abs(H), np.angle(H)
    n = idx.size

    # straight-line initial guess G ~ d0 omega + k0 (MATLAB fit(..., 'poly1'))
    d0, k0 = np.polyfit(w, G, 1) if n >= 2 else (0.0, float(G[0]))
    if n_par == 2:
        start = np.array([k0, d0], dtype=float)
        scale = np.where(start < 1.0, 1.0, start)
        # the reference starts at [1, 1] in scaled units, i.e. at the scaling itself
        x0 = start / scale if objective == "least-squares" else np.ones(2)
    else:
        A = np.column_stack([np.ones_like(w), np.zeros_like(w), -(w**2)])
        A = np.vstack([A, np.column_stack([np.zeros_like(w), w, np.zeros_like(w)])])
        start = np.linalg.lstsq(A, np.concatenate([H.real, H.imag]), rcond=None)[0]
        scale = np.array(
            [
                max(start[0], 1.0),
                max(start[1], 1.0),
                abs(start[2]) if start[2] != 0 else 1.0,
            ]
        )
        x0 = start / scale

    g_n = G[-1] if G[-1] > 1e-300 else 1.0
    p_n = phi[-1] if abs(phi[-1]) > 1e-12 else 1.0

    def plain(p_phys):
        if objective == "reference":
            g, ph, dg, dph, _, _ = _gain_phase_jac(p_phys, w)
            e = np.concatenate([(g - G) / g_n, (ph - phi) / p_n])
            jac = np.vstack([dg / g_n, dph / p_n])
        else:
            h = model_response(p_phys, w)
            _, _, _, _, dre, dim = _gain_phase_jac(p_phys, w)
            e = np.concatenate([(h - H).real, (h - H).imag])
            jac = np.vstack([dre, dim])
        return e, jac

    if objective == "reference":
        e0, _ = plain(x0 * scale)
        c = 1.0 / max(float(np.sum((e0[:n] ** 2 + e0[n:] ** 2) / n)), 1.0)

        def fun(ps):
            e, _ = plain(ps * scale)
            return c * (e[:n] ** 2 + e[n:] ** 2) / n

        def jac(ps):
            e, j = plain(ps * scale)
            jj = 2.0 * (e[:n, None] * j[:n] + e[n:, None] * j[n:]) * (c / n)
            return jj * scale[None, :]
    else:

        def fun(ps):
            return plain(ps * scale)[0]

        def jac(ps):
            return plain(ps * scale)[1] * scale[None, :]

    kw: dict[str, Any] = dict(method="lm", jac=jac, ftol=ftol, xtol=xtol, gtol=gtol)
    if max_nfev is not None:
        kw["max_nfev"] = int(max_nfev)
    res = optimize.least_squares(fun, x0, **kw)
    p = res.x * scale
    e, J = plain(p)
    dof = max(e.size - n_par, 1)
    s2 = float(e @ e) / dof
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((n_par, n_par), np.nan)
    se = np.sqrt(np.abs(np.diag(cov)))
    initial = {
        "stiffness_N_per_m": float(x0[0] * scale[0]),
        "damping_Ns_per_m": float(x0[1] * scale[1]),
        "scaling": [float(s) for s in scale],
        "method": "poly1 gain vs omega" if n_par == 2 else "linear least squares (K, B, M)",
    }
    if n_par == 3:
        initial["mass_kg"] = float(x0[2] * scale[2])
    return ImpedanceFit(
        stiffness_N_per_m=float(p[0]),
        damping_Ns_per_m=float(p[1]),
        mass_kg=float(p[2]) if n_par == 3 else None,
        stiffness_stderr_N_per_m=float(se[0]),
        damping_stderr_Ns_per_m=float(se[1]),
        mass_stderr_kg=float(se[2]) if n_par == 3 else None,
        model=model,
        objective=objective,
        n_bins=int(n),
        band_hz=(float(f[0]), float(f[-1])),
        success=bool(res.success),
        message=str(res.message),
        nfev=int(res.nfev),
        cost=float(res.cost),
        initial=initial,
        covariance=cov,
    )


def _design(w: NDArray[np.float64], n_par: int) -> NDArray[np.float64]:
    """Real design matrix of ``[Re; Im]`` of ``K + j omega B (- omega^2 M)``, shape (2n, p)."""
    ones, zeros = np.ones_like(w), np.zeros_like(w)
    dre = [ones, zeros] + ([-(w**2)] if n_par > 2 else [])
    dim = [zeros, w] + ([zeros] if n_par > 2 else [])
    return np.vstack([np.column_stack(dre), np.column_stack(dim)])


def delay_profile(
    w: NDArray[np.float64], H: NDArray[np.complex128], taus: NDArray[np.float64], n_par: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Least-squares fits of ``K + j w B (- w^2 M)`` to ``H exp(j w tau)`` for every delay.

    The model is linear in K, B, M once the delay is fixed, so each delay is one linear
    least-squares solve (one pseudo-inverse shared by all).

    Parameters
    ----------
    w : ndarray, shape (n,)
        Angular frequencies in rad/s.
    H : ndarray of complex, shape (n,)
        Frequency response (unit of y / unit of x).
    taus : ndarray, shape (T,)
        Delays in s.
    n_par : {2, 3}
        2: spring-damper, 3: with a mass.

    Returns
    -------
    params : ndarray, shape (T, n_par)
        ``[K, B(, M)]`` per delay.
    rss : ndarray, shape (T,)
        Residual sum of squares of ``[Re; Im]`` per delay (unit of H squared).
    """
    A = _design(w, n_par)
    pinv = np.linalg.pinv(A)
    Hr = H[None, :] * np.exp(1j * np.outer(taus, w))
    rhs = np.concatenate([Hr.real, Hr.imag], axis=1)  # (T, 2n)
    P = rhs @ pinv.T
    resid = rhs - P @ A.T
    return P, np.sum(resid**2, axis=1)


def delay_search(
    freq_hz: ArrayLike, H: ArrayLike, n_par: int, max_delay_s: float | None = None
) -> tuple[float, NDArray[np.float64], float]:
    """The delay minimising the least-squares misfit of ``(K + j w B - w^2 M) exp(-j w tau)``.

    A grid of :data:`DELAY_GRID` delays over ``[-max_delay_s, max_delay_s]`` (default
    :data:`DELAY_MAX_CYCLES` over the top frequency), then a bounded Brent search between the
    neighbours of the best grid point.

    Parameters
    ----------
    freq_hz : array_like, shape (n,)
        Band bin frequencies in Hz (> 0).
    H : array_like of complex, shape (n,)
        Frequency response on those bins.
    n_par : {2, 3}
        2: spring-damper, 3: with a mass.
    max_delay_s : float, optional
        Half-width of the search range in s.

    Returns
    -------
    tau_s : float
    params : ndarray, shape (n_par,)
        ``[K, B(, M)]`` at ``tau_s``.
    rss : float
        Residual sum of squares at ``tau_s`` (unit of H squared).
    """
    w = 2.0 * np.pi * np.asarray(freq_hz, dtype=float)
    Hc = np.asarray(H, dtype=complex)
    t_max = DELAY_MAX_CYCLES / float(np.max(freq_hz)) if max_delay_s is None else max_delay_s
    taus = np.linspace(-t_max, t_max, DELAY_GRID)
    _, rss = delay_profile(w, Hc, taus, n_par)
    i = int(np.argmin(rss))
    lo, hi = taus[max(i - 1, 0)], taus[min(i + 1, taus.size - 1)]
    res = optimize.minimize_scalar(
        lambda t: float(delay_profile(w, Hc, np.array([t]), n_par)[1][0]),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-4 * (taus[1] - taus[0])},
    )
    tau = float(res.x) if res.fun <= rss[i] else float(taus[i])
    P, r = delay_profile(w, Hc, np.array([tau]), n_par)
    return tau, P[0], float(r[0])


def fit_delayed(
    frf: Any, band: Any, model: str = "spring-damper", *, max_delay_s: float | None = None
) -> ImpedanceFit:
    """Least-squares fit of ``(K + j omega B (- omega^2 M)) exp(-j omega tau)`` with a delay.

    A sensor or filter delay ``tau`` adds a phase lag ``omega tau`` that a delay-free fit takes
    for less damping (``B - K tau`` to first order). With the delay fixed the model is linear
    in K, B, M, so the delay is found by a 1-D search of the profile misfit
    (:func:`delay_search`); the misfit is the "least-squares" objective's (complex residuals).

    Parameters
    ----------
    frf : FrequencyResponse
        Any object with ``freq_hz`` (Hz) and complex ``H``.
    band : Band or array_like of int
        Bins to fit.
    model : {"spring-damper", "spring-damper-mass"}, default "spring-damper"
    max_delay_s : float, optional
        Search half-width in s (default half a cycle at the top band bin).

    Returns
    -------
    ImpedanceFit
        ``objective = "least-squares"``, ``delay_s`` set; the standard errors (nominal, as in
        :func:`fit_spring_damper`) include the delay's correlation with K, B, M.
    """
    choice("model", model, MODELS)
    idx = np.asarray(band.indices if hasattr(band, "ok") else band, dtype=np.intp)
    n_par = 3 if model == "spring-damper-mass" else 2
    if idx.size < n_par + 1:
        raise SysIdInputError(
            f"band: has {idx.size} bin(s), the {model} model with a delay needs {n_par + 1}"
        )
    f = np.asarray(frf.freq_hz, dtype=float)[idx]
    H = np.asarray(frf.H, dtype=complex)[idx]
    if not np.all(np.isfinite(H)):
        raise SysIdInputError("H: non-finite values in the band (G_xx = 0 at some bin?)")
    tau, p, rss = delay_search(f, H, n_par, max_delay_s)
    w = 2.0 * np.pi * f
    # Jacobian of [Re; Im] of (model) exp(-j w tau) in (K, B, M, tau)
    rot = np.exp(-1j * w * tau)
    cols = [rot, 1j * w * rot] + ([-(w**2) * rot] if n_par > 2 else [])
    cols.append(-1j * w * model_response(p, w) * rot)
    Jc = np.column_stack(cols)
    J = np.vstack([Jc.real, Jc.imag])
    dof = max(2 * idx.size - n_par - 1, 1)
    try:
        cov = rss / dof * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((n_par + 1, n_par + 1), np.nan)
    se = np.sqrt(np.abs(np.diag(cov)))
    return ImpedanceFit(
        stiffness_N_per_m=float(p[0]),
        damping_Ns_per_m=float(p[1]),
        mass_kg=float(p[2]) if n_par == 3 else None,
        stiffness_stderr_N_per_m=float(se[0]),
        damping_stderr_Ns_per_m=float(se[1]),
        mass_stderr_kg=float(se[2]) if n_par == 3 else None,
        model=model,
        objective="least-squares",
        n_bins=int(idx.size),
        band_hz=(float(f[0]), float(f[-1])),
        success=True,
        message="profile least squares over the delay (grid + bounded Brent)",
        nfev=DELAY_GRID,
        cost=0.5 * rss,
        initial={"method": "delay grid", "delay_stderr_s_nominal": float(se[-1])},
        covariance=cov,
        delay_s=tau,
    )
