"""Initial states without force or state transients (paper Appendix C; spec model.md §6).

For a given activation a, path length ℓ^P and path velocity ℓ̇^P the VEXAT initial state has

* the titin segments in balance, f^1(ℓ̃^1) = f^2(ℓ̃^2) (so ℓ̇^1 = 0);
* no XE strain rate, v^X = 0, so v^S_H = ℓ̇^M/2, and no sliding acceleration (Eq. 16 = 0),
  which fixes the XE strain ℓ^X (solved to convergence; the reference stops after 2 fixed-point
  iterations);
* the along-tendon force balance of spec §1.3 step 17 satisfied at the assumed fiber velocity.

The reference finds ℓ^M_AT with a greedy halving search that minimises the force residual and
can lock onto a spurious minimum on the slack-tendon branch (spec §8 item 23). Here the force
residual is scanned on a grid of ℓ^M_AT, every sign change is refined with a bracketed Brent
root find, the root whose fiber length is nearest the requested guess (default ℓo) is kept,
and the residual is checked; :class:`~vexatlab.models.ModelError` is raised when there is no
equilibrium.

With ℓ̇^P ≠ 0 the reference lets its search pick any ℓ̇_AT in [0, ℓ̇^P] (the outer minimum is
then not unique); here the path velocity is shared between fiber and tendon in proportion to
their compliances, ℓ̇^M_AT = ℓ̇^P k_T/(k_T + k_AT^M), iterated to a fixed point. (The
reference's Hill initialiser, which :func:`hill_initial_state` follows, gives that share to the
fiber velocity ℓ̇^M instead and then divides by cos α.) For ℓ̇^P = 0 both give ℓ̇^M = 0.

References
----------
Millard, M., Franklin, D. W., & Herzog, W. (2023). eLife 12:RP88344, Appendix C.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vexatlab.models import ModelError
from vexatlab.models import hill as _hill
from vexatlab.models import vexat as _vx
from vexatlab.models._curve_cache import curve_value
from vexatlab.models.kinematics import fiber_from_along_tendon

#: Force-balance tolerance [normalised force] the initial state must meet (the reference's
#: ``modelConfig.tol`` is 1e-8 in the Kirsch runs).
RESIDUAL_TOLERANCE_NORM = 1e-8
N_SCAN = 800


@njit(cache=True, _nrt=False)
def _titin_l1HN(lceHN, c, bank):
    """ℓ̃^1_H with f1(ℓ̃1) = f2(ℓ̃^M/2 − ℓ̃1 − L̃fixed); f1 − f2 is increasing in ℓ̃1."""
    lfix = c[_vx.C_LTIFIXHN]
    sp = c[_vx.C_SCALEP]
    sd = c[_vx.C_SCALED]
    lo = -1.0
    hi = 1.0 + abs(lceHN)

    def g(l1):
        return sp * curve_value(bank, _vx.CURVE_F1, l1) - sd * curve_value(
            bank, _vx.CURVE_F2, lceHN - l1 - lfix
        )

    glo = g(lo)
    ghi = g(hi)
    k = 0
    while glo > 0.0 and k < 60:
        lo -= 2.0 * (hi - lo)
        glo = g(lo)
        k += 1
    while ghi < 0.0 and k < 120:
        hi += 2.0 * (hi - lo)
        ghi = g(hi)
        k += 1
    # bisection to a sub-ulp bracket (the curves are smooth; 200 halvings always suffice)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        gm = g(mid)
        if gm > 0.0:
            hi = mid
        elif gm < 0.0:
            lo = mid
        else:
            return mid
    return 0.5 * (lo + hi)


@njit(cache=True, _nrt=False)
def _crossbridge_lxHN(a, lceN, vSNN, fv, c, bank):
    """ℓ̃^X_H solving v̇^S = 0 (Eq. 16) with ṽ^X = 0, by fixed-point iteration."""
    kx = c[_vx.C_KX]
    taus = c[_vx.C_TAUS]
    ge = c[_vx.C_GLOW] * math.exp(-((a / c[_vx.C_ALOW]) ** 2))
    dcyc = c[_vx.C_DCYC]
    lx = fv / kx
    for _ in range(200):
        fl = curve_value(bank, _vx.CURVE_FL, lceN - 2.0 * lx)
        num = a * fl * fv / taus + dcyc * vSNN
        den = a * fl * kx / taus + ge
        lxn = num / den if den > 0.0 else 0.0
        if abs(lxn - lx) <= 1e-16:
            lx = lxn
            break
        lx = lxn
    return lx


@njit(cache=True, _nrt=False)
def vexat_candidate(lceAT, a, lp, dlceAT, c, bank, x):
    """Fill the VEXAT state x for a candidate ℓ^M_AT and ℓ̇^M_AT; return the force residual.

    Returns (fiber force along the tendon − elastic tendon force)/fiso at the assumed fiber
    velocity; with the tendon damping of :func:`_vexat_residual` this is spec §1.3 step 17's
    −C·ℓ̇^M − (A + B). x has 4 (ET) or 3 (RT) entries.
    """
    r, _ = _vexat_candidate_l1(lceAT, a, lp, dlceAT, c, bank, x, math.nan)
    return r


@njit(cache=True, _nrt=False)
def _vexat_candidate_l1(lceAT, a, lp, dlceAT, c, bank, x, l1HN_known):
    """:func:`vexat_candidate` with the titin solution ℓ̃^1_H given (NaN: solve for it).

    The titin balance depends on ℓ^M_AT alone, so a scan repeated at another fiber velocity
    can reuse it. Returns (residual, ℓ̃^1_H).
    """
    lo = c[_vx.C_LOPT]
    lts = c[_vx.C_LTSLK]
    vmax = c[_vx.C_VMAX]
    lce, cosA, sinA = fiber_from_along_tendon(lceAT, c[_vx.C_H])
    dlce = dlceAT * cosA
    vSH = 0.5 * dlce
    vSNN = 2.0 * vSH / (lo * vmax)
    fv = curve_value(bank, _vx.CURVE_FV, vSNN * c[_vx.C_SV])
    lceN = lce / lo
    lxHN = _crossbridge_lxHN(a, lceN, vSNN, fv, c, bank)
    laH = 0.5 * lce - c[_vx.C_LMHN] * lo - lxHN * lo
    lceHN = 0.5 * lceN
    l1HN = l1HN_known if np.isfinite(l1HN_known) else _titin_l1HN(lceHN, c, bank)
    elastic = c[_vx.C_ELASTIC] > 0.5
    if elastic:
        x[0] = lce
        x[1] = vSH
        x[2] = laH
        x[3] = l1HN * lo
    else:
        x[0] = vSH
        x[1] = laH
        x[2] = l1HN * lo
    if not elastic:
        return 0.0, l1HN
    # force balance at the assumed velocity (v^X = 0)
    flN = curve_value(bank, _vx.CURVE_FL, 2.0 * (c[_vx.C_LMHN] * lo + laH) / lo)
    l2HN = lceHN - l1HN - c[_vx.C_LTIFIXHN]
    f2 = c[_vx.C_SCALED] * curve_value(bank, _vx.CURVE_F2, l2HN)
    fe = c[_vx.C_SCALEECM] * curve_value(bank, _vx.CURVE_ECM, lceHN)
    betaE = c[_vx.C_BETAECM] * fe + c[_vx.C_BETAEPS]
    fcp = curve_value(bank, _vx.CURVE_KE, lceAT / lo)
    ltN = (lp - lceAT) / lts
    ft = curve_value(bank, _vx.CURVE_FT, ltN)
    dlceHN = 0.5 * dlce / lo
    fiberAT = (a * flN * c[_vx.C_KX] * lxHN + f2 + fe + betaE * dlceHN) * cosA - fcp
    # elastic tendon force only: the tendon damping force is added by _vexat_residual
    return (fiberAT - ft), l1HN


@njit(cache=True, _nrt=False)
def _vexat_residual(lceAT, a, lp, dlp, dlceAT, c, bank, x):
    r, _ = _vexat_residual_l1(lceAT, a, lp, dlp, dlceAT, c, bank, x, math.nan)
    return r


@njit(cache=True, _nrt=False)
def _vexat_residual_l1(lceAT, a, lp, dlp, dlceAT, c, bank, x, l1HN_known):
    lts = c[_vx.C_LTSLK]
    r, l1HN = _vexat_candidate_l1(lceAT, a, lp, dlceAT, c, bank, x, l1HN_known)
    # add the tendon damping force of the path/fiber velocity difference
    ltN = (lp - lceAT) / lts
    betaT = (
        curve_value(bank, _vx.CURVE_KT, ltN) * c[_vx.C_UTDAMP]
        + c[_vx.C_DFTMAX] * c[_vx.C_BETACT]
        + c[_vx.C_BETAEPS]
    )
    return r - betaT * (dlp - dlceAT) / lts, l1HN


@njit(cache=True)
def _vexat_scan(grid, a, lp, dlp, dlceAT, c, bank, res, l1):
    """Residuals on the grid; l1 keeps each point's titin solution (NaN: not yet solved) so the
    fixed-point iterations over the fiber velocity solve the titin balance once per point."""
    x = np.empty(4)
    for i in range(grid.shape[0]):
        res[i], l1[i] = _vexat_residual_l1(grid[i], a, lp, dlp, dlceAT, c, bank, x, l1[i])


#: Residual selectors of :func:`_residual_of` (the compiled root finder serves both models).
_RES_VEXAT = 0
_RES_HILL = 1
#: Brent tolerances of the root refinement (as the former ``scipy.optimize.brentq`` call).
_BRENT_XTOL = 1e-16
_BRENT_RTOL = 1e-15
_BRENT_MAXITER = 100


@njit(cache=True, _nrt=False)
def _residual_of(which, v, a, lp, dlp, dlceAT, c, bank, x):
    if which == _RES_VEXAT:
        return _vexat_residual(v, a, lp, dlp, dlceAT, c, bank, x)
    return _hill_residual(v, a, lp, dlceAT, c, bank)


@njit(cache=True, _nrt=False)
def _brentq(which, xa, xb, xtol, rtol, maxiter, a, lp, dlp, dlceAT, c, bank, x):
    """Brent's root finder on [xa, xb], step for step scipy's ``brentq`` (``zeros.c``): the
    same iterates, stopping rule |sbis| < (xtol + rtol |x|)/2 and result for the same function
    values. Returns NaN if f(xa), f(xb) have one sign or it does not converge in maxiter."""
    xpre = xa
    xcur = xb
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    fpre = _residual_of(which, xpre, a, lp, dlp, dlceAT, c, bank, x)
    fcur = _residual_of(which, xcur, a, lp, dlp, dlceAT, c, bank, x)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if (fpre < 0.0) == (fcur < 0.0):
        return math.nan
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk = xpre
            fblk = fpre
            spre = xcur - xpre
            scur = spre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)  # interpolate
            else:
                dpre = (fpre - fcur) / (xpre - xcur)  # extrapolate
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur  # good short step
                scur = stry
            else:
                spre = sbis  # bisect
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = _residual_of(which, xcur, a, lp, dlp, dlceAT, c, bank, x)
    return math.nan


@njit(cache=True, _nrt=False)
def _roots_kernel(which, grid, values, a, lp, dlp, dlceAT, c, bank, x, roots):
    """Every sign change of values on grid refined by :func:`_brentq`; returns how many roots
    were written to roots (a NaN root: Brent did not converge)."""
    nr = 0
    for i in range(grid.shape[0] - 1):
        v0 = values[i]
        v1 = values[i + 1]
        if not (np.isfinite(v0) and np.isfinite(v1)):
            continue
        if v0 == 0.0:
            roots[nr] = grid[i]
            nr += 1
        elif v0 * v1 < 0.0:
            roots[nr] = _brentq(
                which,
                grid[i],
                grid[i + 1],
                _BRENT_XTOL,
                _BRENT_RTOL,
                _BRENT_MAXITER,
                a,
                lp,
                dlp,
                dlceAT,
                c,
                bank,
                x,
            )
            nr += 1
    return nr


def _roots_on_grid(which, grid, values, a, lp, dlp, dlceAT, c, bank) -> list[float]:
    """Roots of the residual bracketed by sign changes on the grid (compiled Brent)."""
    x = np.empty(4)
    roots = np.empty(grid.shape[0])
    nr = _roots_kernel(which, grid, values, a, lp, dlp, dlceAT, c, bank, x, roots)
    out = [float(r) for r in roots[:nr]]
    if any(not math.isfinite(r) for r in out):
        raise ModelError("initialisation: Brent's method did not converge on a bracketed root")
    return out


def _pick(roots: list[float], h: float, target_fiber_length_m: float) -> float:
    return min(roots, key=lambda lat: abs(math.hypot(lat, h) - target_fiber_length_m))


def vexat_initial_state(
    params,
    activation: float,
    path_length_m: float,
    path_velocity_m_per_s: float = 0.0,
    tendon: str | None = None,
    fiber_length_guess_m: float | None = None,
    system=None,
) -> np.ndarray:
    """Equilibrium initial state of the VEXAT model (no force or state transient).

    Parameters
    ----------
    params : MuscleParameters
    activation : float
        Activation a (clamped to [a_min, 1]).
    path_length_m, path_velocity_m_per_s : float
        ℓ^P [m] and ℓ̇^P [m/s] at t = 0.
    tendon : {"elastic", "rigid"}, optional
    fiber_length_guess_m : float, optional
        When several equilibria exist, the one whose fiber length is nearest this value is
        returned (default ℓo).
    system : VexatSystem, optional

    Returns
    -------
    numpy.ndarray
        ET [ℓ^M, v^S_H, ℓ^S_H, ℓ^1_H] or RT [v^S_H, ℓ^S_H, ℓ^1_H] (m, m/s).

    Raises
    ------
    ModelError
        If no equilibrium exists or its residual exceeds :data:`RESIDUAL_TOLERANCE_NORM`.
    """
    sysm = system if system is not None else _vx.build_vexat_system(params, tendon)
    c, bank = sysm.constants, sysm.curves
    a = min(max(float(activation), float(c[_vx.C_AMIN])), 1.0)
    lp = float(path_length_m)
    dlp = float(path_velocity_m_per_s)
    lo, lts, h = float(c[_vx.C_LOPT]), float(c[_vx.C_LTSLK]), float(c[_vx.C_H])
    fiso = float(c[_vx.C_FISO])
    if not (np.isfinite(lp) and np.isfinite(dlp)):
        raise ModelError(f"path length {lp!r} m / velocity {dlp!r} m/s must be finite")
    target = lo if fiber_length_guess_m is None else float(fiber_length_guess_m)

    if not sysm.elastic_tendon:
        lat = lp - lts
        lce, cosA, _ = fiber_from_along_tendon(lat, h)
        dlat = dlp
        if lce <= params.architecture.minimum_fiber_length_m:
            raise ModelError(
                f"path length {lp:.9g} m puts the rigid-tendon fiber at {lce:.6g} m, at or below "
                f"the minimum fiber length {params.architecture.minimum_fiber_length_m:.6g} m"
            )
        x = np.empty(3)
        vexat_candidate(abs(lat), a, lp, dlat, c, bank, x)
        _check_vexat(sysm, x, a, lp, dlp)
        return x

    x = np.empty(4)
    dlceAT = 0.0
    lat = math.nan
    hi = min(lp - 1e-6 * lts, 3.0 * lo)
    grid = np.linspace(0.05 * lo, hi, N_SCAN)
    l1 = np.full(N_SCAN, np.nan)
    for _ in range(50 if dlp != 0.0 else 1):
        res = np.empty_like(grid)
        _vexat_scan(grid, a, lp, dlp, dlceAT, c, bank, res, l1)

        roots = _roots_on_grid(_RES_VEXAT, grid, res, a, lp, dlp, dlceAT, c, bank)
        if not roots:
            raise ModelError(
                f"no VEXAT equilibrium for activation {a:.6g}, path length {lp:.9g} m, path "
                f"velocity {dlp:.6g} m/s: the force residual stays in "
                f"[{np.nanmin(res) * fiso:.6g}, {np.nanmax(res) * fiso:.6g}] N for fiber lengths "
                f"along the tendon in [{grid[0]:.6g}, {grid[-1]:.6g}] m"
            )
        lat = _pick(roots, h, target)
        if dlp == 0.0:
            break
        # share the path velocity by compliance and iterate to a fixed point
        _vexat_residual(lat, a, lp, dlp, dlceAT, c, bank, x)
        _, info = _vx.vexat_derivative(params, x, a, lp, dlp, system=sysm)
        kfat, kt = info["fiber_stiffness_along_tendon_N_per_m"], info["tendon_stiffness_N_per_m"]
        frac = kt / (kt + kfat) if kt + kfat > 0 else 0.5
        new = dlp * min(max(frac, 0.0), 1.0)
        if abs(new - dlceAT) <= 1e-12 * max(abs(dlp), 1e-12):
            dlceAT = new
            break
        dlceAT = new
    r = _vexat_residual(lat, a, lp, dlp, dlceAT, c, bank, x)
    if not abs(r) <= RESIDUAL_TOLERANCE_NORM:
        raise ModelError(
            f"VEXAT initialisation residual {r * fiso:.3g} N exceeds the tolerance "
            f"{RESIDUAL_TOLERANCE_NORM * fiso:.3g} N (activation {a:.6g}, path length {lp:.9g} m)"
        )
    _check_vexat(sysm, x, a, lp, dlp)
    return x


def _check_vexat(sysm, x, a, lp, dlp) -> None:
    dx = np.empty(sysm.n_states)
    out = np.empty(_vx.N_OUTPUTS)
    _vx.vexat_evaluate(x, a, lp, dlp, sysm.constants, sysm.curves, dx, out)
    if not np.all(np.isfinite(dx)):
        raise ModelError(f"VEXAT initial state {x.tolist()} gives a non-finite derivative")
    lo = sysm.constants[_vx.C_LOPT]
    # the sliding acceleration must vanish (no state transient); its scale is ℓo/τS² · tol
    acc = dx[1] if sysm.elastic_tendon else dx[0]
    if not abs(acc) <= 1e-6 * lo / sysm.constants[_vx.C_TAUS]:
        raise ModelError(
            f"VEXAT initial state has a sliding acceleration of {acc:.3g} m/s² (should be 0)"
        )


# ---- Hill ---------------------------------------------------------------------------------------


@njit(cache=True, _nrt=False)
def _hill_residual(lceAT, a, lp, dlceAT, c, bank):
    lo = c[_hill.H_LOPT]
    lts = c[_hill.H_LTSLK]
    lce, cosA, _ = fiber_from_along_tendon(lceAT, c[_hill.H_H])
    vhat = dlceAT * cosA / (lo * c[_hill.H_VMAX])
    lceN = lce / lo
    fpe = curve_value(bank, _hill.CURVE_PE, lceN)
    fal = curve_value(bank, _hill.CURVE_FL, lceN)
    fv = curve_value(bank, _hill.CURVE_FV, vhat)
    ft = curve_value(bank, _hill.CURVE_FT, (lp - lceAT) / lts)
    return (a * fal * fv + fpe + c[_hill.H_BETA] * vhat) * cosA - ft


@njit(cache=True)
def _hill_scan(grid, a, lp, dlceAT, c, bank, res):
    for i in range(grid.shape[0]):
        res[i] = _hill_residual(grid[i], a, lp, dlceAT, c, bank)


def hill_initial_state(
    params,
    activation: float,
    path_length_m: float,
    path_velocity_m_per_s: float = 0.0,
    tendon: str | None = None,
    fiber_damping: float = 0.1,
    fiber_length_guess_m: float | None = None,
    system=None,
) -> np.ndarray:
    """Equilibrium initial state [ℓ^M_AT] of the elastic-tendon Hill model (empty for RT).

    The fiber force along the tendon equals the tendon force at an assumed fiber velocity,
    found as the reference ``calcInitialMuscleState`` does (spec model.md §2): for
    |ℓ̇^P| < √eps the static solution ℓ̇^M = 0; otherwise the *fiber* velocity
    ℓ̇^M = k_T ℓ̇^P/(k_T + k_AT^M) (0 when |k_T + k_AT^M| ≤ √eps), converted along the tendon,
    ℓ̇^M_AT = ℓ̇^M/cos α, and iterated to a fixed point. The split fraction is kept in [0, 1]
    (the reference does not bound it; it differs only where k_AT^M < 0). Roots are bracketed on
    a grid and refined with Brent's method (the reference uses Newton from ℓ^P − 1.01 ℓsT).

    Raises
    ------
    ModelError
        If no equilibrium exists.
    """
    sysm = system if system is not None else _hill.build_hill_system(params, tendon, fiber_damping)
    if not sysm.elastic_tendon:
        return np.empty(0)
    c, bank = sysm.constants, sysm.curves
    a = min(max(float(activation), float(c[_hill.H_AMIN])), 1.0)
    lp = float(path_length_m)
    dlp = float(path_velocity_m_per_s)
    lo, lts, h, fiso = (float(c[k]) for k in (_hill.H_LOPT, _hill.H_LTSLK, _hill.H_H, _hill.H_FISO))
    target = lo if fiber_length_guess_m is None else float(fiber_length_guess_m)
    dlceAT = 0.0
    lat = math.nan
    sqrt_eps = math.sqrt(np.finfo(float).eps)
    static = abs(dlp) < sqrt_eps  # reference: the static fiber solution
    for _ in range(1 if static else 50):
        hi = min(lp - 1e-6 * lts, 3.0 * lo)
        grid = np.linspace(0.05 * lo, hi, N_SCAN)
        res = np.empty_like(grid)
        _hill_scan(grid, a, lp, dlceAT, c, bank, res)

        roots = _roots_on_grid(_RES_HILL, grid, res, a, lp, dlp, dlceAT, c, bank)
        if not roots:
            raise ModelError(
                f"no Hill equilibrium for activation {a:.6g}, path length {lp:.9g} m: the force "
                f"residual stays in [{np.nanmin(res) * fiso:.6g}, {np.nanmax(res) * fiso:.6g}] N"
            )
        lat = _pick(roots, h, target)
        if static:
            break
        _, info = _hill.hill_derivative(params, [lat], a, lp, dlp, system=sysm)
        kfat, kt = info["fiber_stiffness_along_tendon_N_per_m"], info["tendon_stiffness_N_per_m"]
        frac = kt / (kt + kfat) if abs(kt + kfat) > sqrt_eps else 0.0
        # the reference splits the path velocity on the fiber velocity ℓ̇^M and then puts it
        # along the tendon (calcFixedWidthPennatedFiberKinematicsAlongTendon): ÷ cos α
        _, cosA, _ = fiber_from_along_tendon(lat, h)
        new = dlp * min(max(frac, 0.0), 1.0) / cosA
        if abs(new - dlceAT) <= 1e-12 * max(abs(dlp), 1e-12):
            break
        dlceAT = new
    r = _hill_residual(lat, a, lp, dlceAT, c, bank)
    if not abs(r) <= RESIDUAL_TOLERANCE_NORM:
        raise ModelError(
            f"Hill initialisation residual {r * fiso:.3g} N exceeds the tolerance "
            f"{RESIDUAL_TOLERANCE_NORM * fiso:.3g} N"
        )
    return np.array([lat])


__all__ = ["vexat_initial_state", "hill_initial_state", "RESIDUAL_TOLERANCE_NORM"]
