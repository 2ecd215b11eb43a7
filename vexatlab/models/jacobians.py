"""Analytic Jacobians of the VEXAT and Hill state derivatives (the integrator's fast path).

For a Rosenbrock step the integrator needs ∂f/∂x and, because the path is time-dependent,
∂f/∂t. A forward-difference Jacobian costs one model evaluation per state plus one for t and
carries its O(√eps) truncation error; the functions here return the exact derivative from one
pass of the chain rule through the closed-form model (curve slopes come from the curve cache,
which already holds the base point's values and slopes), so a step needs no extra model
evaluation.

Each function writes the *muscle* rows of the system Jacobian and three partial-derivative
columns with respect to the model's inputs:

* ``J[off + i, off + j]`` = ∂ẋ_i/∂x_j for the muscle states;
* ``dfda[off + i]`` = ∂ẋ_i/∂a (a the clamped activation the model receives);
* ``dfdlp[off + i]`` = ∂ẋ_i/∂ℓ^P and ``dfddlp[off + i]`` = ∂ẋ_i/∂ℓ̇^P.

The activation row and the chain through the interpolated inputs and the activation clamp are
assembled by :func:`vexatlab.simulation.system.system_jacobian`.

They return False where the derivative is not defined by the smooth formulas (a Hill fiber at
its length clamp, a degenerate zero-length or undamped state, a non-finite value, and the
rigid-tendon Hill model, which has no muscle state); the caller then falls back to finite
differences.

Correctness is checked against central differences of the model functions in
``tests/test_jacobians.py``; the finite-difference Jacobian stays available
(``simulate(..., jacobian="finite-difference")``) as the slow, obviously correct alternative.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vexatlab.models import hill as _h
from vexatlab.models import vexat as _v
from vexatlab.models._curve_cache import cached_pair
from vexatlab.models.kinematics import fiber_along_tendon, fiber_from_along_tendon


@njit(cache=True, _nrt=False)
def vexat_jacobian_cached(x, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    """Analytic ∂ẋ/∂x, ∂ẋ/∂a, ∂ẋ/∂ℓ^P, ∂ẋ/∂ℓ̇^P of :func:`vexat_evaluate_cached`.

    Parameters
    ----------
    x, a, lp, dlp, c, bank, cache, off
        As :func:`vexatlab.models.vexat.vexat_evaluate_cached` (a is the clamped activation).
    J : float64[n, n]
        Receives the muscle block J[off:, off:].
    dfda, dfdlp, dfddlp : float64[n]
        Receive the input partials of the muscle rows (entries from ``off`` on).

    Returns
    -------
    bool
        False if a derivative is not finite (use finite differences then).
    """
    lo = c[_v.C_LOPT]
    lts = c[_v.C_LTSLK]
    vmax = c[_v.C_VMAX]
    h = c[_v.C_H]
    elastic = c[_v.C_ELASTIC] > 0.5
    lmH = c[_v.C_LMHN] * lo
    kx_c = c[_v.C_KX]
    bx_c = c[_v.C_BETAX]

    # Partial derivatives are named q_X for X in: L (fiber length ℓ^M), V (v^S_H), S (ℓ^S_H),
    # T (ℓ^1_H), A (activation), P (path length, direct), D (path velocity). In the rigid-tendon
    # model ℓ^M is a function of ℓ^P, so the L partials are chained into P at the end.
    if elastic:
        lce = x[off + 0]
        dlaH = x[off + 1]
        laH = x[off + 2]
        l1H = x[off + 3]
        lce_P = 0.0
    else:
        dlaH = x[off + 0]
        laH = x[off + 1]
        l1H = x[off + 2]
        lat_path = lp - lts
        lce, _ca, _sa = fiber_from_along_tendon(lat_path, h)
        if not lce > 0.0:
            # an unpennated fiber of zero length: the kinematics have no derivative there
            return False
        # ℓ^M = √(h² + ℓ_AT²) with ℓ_AT = ℓ^P − ℓsT (sign lost as in the model)
        lce_P = lat_path / lce

    lceHN = 0.5 * lce / lo
    lxHN = (0.5 * lce - (lmH + laH)) / lo
    lxHN_L = 0.5 / lo
    lxHN_S = -1.0 / lo
    l1HN = l1H / lo
    l2HN = (0.5 * lce - (l1H + c[_v.C_LTIFIXHN] * lo)) / lo

    lceAT, cosA, sinA = fiber_along_tendon(lce, h)
    if not (lce > 0.0 and cosA > 0.0):
        return False
    lceAT_L = 1.0 / cosA
    cosA_L = sinA * sinA / (lce * cosA)
    # a rigid tendon may have zero slack length (rabbit fibril): no tendon terms then
    ltN = (lp - lceAT) / lts if elastic else 1.0
    ltN_L = -lceAT_L / lts if elastic else 0.0
    ltN_P = 1.0 / lts if elastic else 0.0

    lamN = 2.0 * (lmH + laH) / lo
    flN, dflN = cached_pair(bank, _v.CURVE_FL, lamN, cache)
    fl_S = dflN * 2.0 / lo
    kx = a * flN * kx_c
    kx_S = a * fl_S * kx_c
    kx_A = flN * kx_c
    bx = a * flN * bx_c
    bx_S = a * fl_S * bx_c
    bx_A = flN * bx_c

    f1k, k1 = cached_pair(bank, _v.CURVE_F1, l1HN, cache)
    f1k *= c[_v.C_SCALEP]
    k1 *= c[_v.C_SCALEP]
    f1k_T = k1 / lo
    f2k, k2 = cached_pair(bank, _v.CURVE_F2, l2HN, cache)
    f2k *= c[_v.C_SCALED]
    k2 *= c[_v.C_SCALED]
    f2k_L = k2 * 0.5 / lo
    f2k_T = -k2 / lo
    fEcm, kEcm = cached_pair(bank, _v.CURVE_ECM, lceHN, cache)
    fEcm *= c[_v.C_SCALEECM]
    kEcm *= c[_v.C_SCALEECM]
    fEcm_L = kEcm * 0.5 / lo

    fT = 0.0
    fT_L = 0.0
    fT_P = 0.0
    if elastic:
        fT, kT = cached_pair(bank, _v.CURVE_FT, ltN, cache)
        fT_L = kT * ltN_L
        fT_P = kT * ltN_P

    fCp, kCp = cached_pair(bank, _v.CURVE_KE, lceAT / lo, cache)
    fCp_L = kCp * lceAT_L / lo

    # ---- velocity level
    dlaNN = 2.0 * dlaH / (lo * vmax)
    dlaNN_V = 2.0 / (lo * vmax)
    fv, dfv = cached_pair(bank, _v.CURVE_FV, dlaNN * c[_v.C_SV], cache)
    fv_V = dfv * c[_v.C_SV] * dlaNN_V
    bEcm = c[_v.C_BETAECM] * fEcm + c[_v.C_BETAEPS]
    bEcm_L = c[_v.C_BETAECM] * fEcm_L
    bT = 0.0
    bT_L = 0.0
    bT_P = 0.0
    if elastic:
        kTd, dkTd = cached_pair(bank, _v.CURVE_KT, ltN, cache)
        bT = kTd * c[_v.C_UTDAMP] + c[_v.C_DFTMAX] * c[_v.C_BETACT] + c[_v.C_BETAEPS]
        bT_L = dkTd * c[_v.C_UTDAMP] * ltN_L
        bT_P = dkTd * c[_v.C_UTDAMP] * ltN_P

    if elastic:
        Q = kx * lxHN - bx * dlaH / lo + f2k + fEcm
        Q_L = kx * lxHN_L + f2k_L + fEcm_L
        Q_V = -bx / lo
        Q_S = kx_S * lxHN + kx * lxHN_S - bx_S * dlaH / lo
        Q_T = f2k_T
        Q_A = kx_A * lxHN - bx_A * dlaH / lo
        A = -Q * cosA + fCp
        A_L = -Q_L * cosA - Q * cosA_L + fCp_L
        A_V = -Q_V * cosA
        A_S = -Q_S * cosA
        A_T = -Q_T * cosA
        A_A = -Q_A * cosA
        B = fT + bT * dlp / lts
        B_L = fT_L + bT_L * dlp / lts
        B_P = fT_P + bT_P * dlp / lts
        B_D = bT / lts
        half = 0.5 / lo
        C = -(bx * half + bEcm * half) * cosA - bT / (cosA * lts)
        C_L = (
            -bEcm_L * half * cosA
            - (bx + bEcm) * half * cosA_L
            - bT_L / (cosA * lts)
            + bT * cosA_L / (cosA * cosA * lts)
        )
        C_S = -bx_S * half * cosA
        C_A = -bx_A * half * cosA
        C_P = -bT_P / (cosA * lts)
        dlce = -(A + B) / C
        dlce_L = -(A_L + B_L + dlce * C_L) / C
        dlce_V = -A_V / C
        dlce_S = -(A_S + dlce * C_S) / C
        dlce_T = -A_T / C
        dlce_A = -(A_A + dlce * C_A) / C
        dlce_P = -(B_P + dlce * C_P) / C
        dlce_D = -B_D / C
    else:
        dlce = dlp * cosA
        dlce_L = dlp * cosA_L
        dlce_V = 0.0
        dlce_S = 0.0
        dlce_T = 0.0
        dlce_A = 0.0
        dlce_P = 0.0
        dlce_D = cosA

    dlxHN = (0.5 * dlce - dlaH) / lo
    dlxHN_L = 0.5 * dlce_L / lo
    dlxHN_V = (0.5 * dlce_V - 1.0) / lo
    dlxHN_S = 0.5 * dlce_S / lo
    dlxHN_T = 0.5 * dlce_T / lo
    dlxHN_A = 0.5 * dlce_A / lo
    dlxHN_P = 0.5 * dlce_P / lo
    dlxHN_D = 0.5 * dlce_D / lo

    # ---- titin
    ao = c[_v.C_AOTI]
    R = c[_v.C_RSMOOTH]
    eTi = math.exp(-(a / ao) * (a / ao))
    aTi = 1.0 - eTi
    aTi_A = 2.0 * a / (ao * ao) * eTi
    th1 = math.tanh((c[_v.C_LAN] - (l1HN + c[_v.C_LT12N])) / R)
    uTiA = 0.5 + 0.5 * th1
    uTiA_T = -0.5 * (1.0 - th1 * th1) / (R * lo)
    th2 = math.tanh((lceHN - 0.5 * c[_v.C_LSBOND]) / R)
    uTiL = 0.5 + 0.5 * th2
    uTiL_L = 0.5 * (1.0 - th2 * th2) / (R * 2.0 * lo)
    ba = c[_v.C_BETAA] * (1.0 - c[_v.C_INIT])
    beta1 = c[_v.C_BETAP] + ba * aTi * uTiA * uTiL
    beta1_A = ba * aTi_A * uTiA * uTiL
    beta1_T = ba * aTi * uTiA_T * uTiL
    beta1_L = ba * aTi * uTiA * uTiL_L
    dl1HN = (f2k - f1k) / beta1
    dl1_L = (f2k_L - dl1HN * beta1_L) / beta1 * lo
    dl1_T = (f2k_T - f1k_T - dl1HN * beta1_T) / beta1 * lo
    dl1_A = -dl1HN * beta1_A / beta1 * lo

    # ---- sliding acceleration (Eq. 16)
    fx_L = kx * lxHN_L + bx * dlxHN_L
    fx_V = bx * dlxHN_V
    fx_S = kx_S * lxHN + kx * lxHN_S + bx_S * dlxHN + bx * dlxHN_S
    fx_T = bx * dlxHN_T
    fx_A = kx_A * lxHN + bx_A * dlxHN + bx * dlxHN_A
    fx_P = bx * dlxHN_P
    fx_D = bx * dlxHN_D
    taus = c[_v.C_TAUS]
    aL = c[_v.C_ALOW]
    gE = c[_v.C_GLOW] * math.exp(-(a / aL) * (a / aL))
    gE_A = -2.0 * a / (aL * aL) * gE
    track = lxHN + dlxHN
    acc_L = fx_L / taus + gE * (lxHN_L + dlxHN_L)
    acc_V = (fx_V - a * flN * fv_V) / taus - c[_v.C_DCYC] * dlaNN_V + gE * dlxHN_V
    acc_S = (fx_S - a * fl_S * fv) / taus + gE * (lxHN_S + dlxHN_S)
    acc_T = fx_T / taus + gE * dlxHN_T
    acc_A = (fx_A - flN * fv) / taus + gE_A * track + gE * dlxHN_A
    acc_P = fx_P / taus + gE * dlxHN_P
    acc_D = fx_D / taus + gE * dlxHN_D

    if elastic:
        r0 = off
        r1 = off + 1
        r2 = off + 2
        r3 = off + 3
        # columns: ℓ^M, v^S_H, ℓ^S_H, ℓ^1_H
        J[r0, off] = dlce_L
        J[r0, off + 1] = dlce_V
        J[r0, off + 2] = dlce_S
        J[r0, off + 3] = dlce_T
        J[r1, off] = acc_L * lo
        J[r1, off + 1] = acc_V * lo
        J[r1, off + 2] = acc_S * lo
        J[r1, off + 3] = acc_T * lo
        J[r2, off] = 0.0
        J[r2, off + 1] = 1.0
        J[r2, off + 2] = 0.0
        J[r2, off + 3] = 0.0
        J[r3, off] = dl1_L
        J[r3, off + 1] = 0.0
        J[r3, off + 2] = 0.0
        J[r3, off + 3] = dl1_T
        dfda[r0] = dlce_A
        dfda[r1] = acc_A * lo
        dfda[r2] = 0.0
        dfda[r3] = dl1_A
        dfdlp[r0] = dlce_P
        dfdlp[r1] = acc_P * lo
        dfdlp[r2] = 0.0
        dfdlp[r3] = 0.0
        dfddlp[r0] = dlce_D
        dfddlp[r1] = acc_D * lo
        dfddlp[r2] = 0.0
        dfddlp[r3] = 0.0
    else:
        r1 = off
        r2 = off + 1
        r3 = off + 2
        # columns: v^S_H, ℓ^S_H, ℓ^1_H; ℓ^M follows ℓ^P
        J[r1, off] = acc_V * lo
        J[r1, off + 1] = acc_S * lo
        J[r1, off + 2] = acc_T * lo
        J[r2, off] = 1.0
        J[r2, off + 1] = 0.0
        J[r2, off + 2] = 0.0
        J[r3, off] = 0.0
        J[r3, off + 1] = 0.0
        J[r3, off + 2] = dl1_T
        dfda[r1] = acc_A * lo
        dfda[r2] = 0.0
        dfda[r3] = dl1_A
        dfdlp[r1] = (acc_P + acc_L * lce_P) * lo
        dfdlp[r2] = 0.0
        dfdlp[r3] = dl1_L * lce_P
        dfddlp[r1] = acc_D * lo
        dfddlp[r2] = 0.0
        dfddlp[r3] = 0.0
    n = J.shape[0]
    for i in range(off, n):
        if not (np.isfinite(dfda[i]) and np.isfinite(dfdlp[i]) and np.isfinite(dfddlp[i])):
            return False
        for j in range(off, n):
            if not np.isfinite(J[i, j]):
                return False
    return True


@njit(cache=True, _nrt=False)
def hill_jacobian_cached(x, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    """Analytic Jacobian of the elastic-tendon Hill model (:func:`hill_evaluate_cached`).

    The state is ℓ^M_AT and ẋ = v̂ ℓo vmax / cos α with v̂ the root of the damped equilibrium
    R(v̂; ℓ^M_AT, a, ℓ^P) = (a f^L f^V(v̂) + β v̂ + f^PE) cos α − f^T = 0, so by the implicit
    function theorem ∂v̂/∂z = −(∂R/∂z)/(∂R/∂v̂). The velocity solve itself is repeated here
    (from the cached solution it converges at once), so the root is the base point's.

    Parameters and return value as :func:`vexat_jacobian_cached`; returns False (finite
    differences then) for the rigid-tendon model (no muscle state), a clamped fiber or a
    non-finite derivative.
    """
    if not c[_h.H_ELASTIC] > 0.5:
        return False
    lo = c[_h.H_LOPT]
    lts = c[_h.H_LTSLK]
    vmax = c[_h.H_VMAX]
    h = c[_h.H_H]
    beta = c[_h.H_BETA]
    lceAT = x[off]
    if lceAT <= 1.5 * c[_h.H_LATMIN]:
        return False
    lce, cosA, sinA = fiber_from_along_tendon(lceAT, h)
    if lce < c[_h.H_LMIN]:
        return False
    # ℓ^M = √(h² + ℓ_AT²): ∂ℓ^M/∂ℓ_AT = cos α, ∂cos α/∂ℓ_AT = sin²α / ℓ^M
    lce_X = cosA
    cosA_X = sinA * sinA / lce
    lceN = lce / lo
    ltN = (lp - lceAT) / lts
    fpe, kpe = cached_pair(bank, _h.CURVE_PE, lceN, cache)
    fal, kal = cached_pair(bank, _h.CURVE_FL, lceN, cache)
    ft, kft = cached_pair(bank, _h.CURVE_FT, ltN, cache)
    # the last solution is the base point's (the integrator evaluated f there last)
    v0 = cache[_h.CACHE_VHAT] if cache.shape[0] > _h.CACHE_VHAT else math.nan
    vhat, _r, fv, kfv = _h.solve_damped_equilibrium_warm(
        v0, a * fal, fpe * cosA, ft, cosA, beta, bank, cache
    )
    R_v = (a * fal * kfv + beta) * cosA
    if not R_v > 0.0:
        # undamped fiber with no active force-velocity slope: v̂ is not a function of the state
        return False
    force = a * fal * fv + beta * vhat + fpe
    R_X = (a * kal * fv + kpe) * (lce_X / lo) * cosA + force * cosA_X + kft / lts
    R_A = fal * fv * cosA
    R_P = -kft / lts
    v_X = -R_X / R_v
    v_A = -R_A / R_v
    v_P = -R_P / R_v
    s = lo * vmax / cosA
    J[off, off] = v_X * s - vhat * lo * vmax * cosA_X / (cosA * cosA)
    dfda[off] = v_A * s
    dfdlp[off] = v_P * s
    dfddlp[off] = 0.0
    return bool(np.isfinite(J[off, off]) and np.isfinite(dfda[off]) and np.isfinite(dfdlp[off]))
