"""The VEXAT musculotendon model (viscoelastic crossbridge + active titin).

State vector (SI units, order of the reference ``calcMillard2023VexatMuscleInfo.m``):

* elastic tendon (ET): x = [ℓ^M, v^S_H, ℓ^S_H, ℓ^1_H] (fiber length, half-sarcomere-equivalent
  sliding velocity and attachment position, titin segment-1 length), ẋ = [ℓ̇^M, v̇^S_H, v^S_H,
  ℓ̇^1_H];
* rigid tendon (RT): x = [v^S_H, ℓ^S_H, ℓ^1_H]; ℓ^M follows from the path.

The derivative follows spec model.md §1.3 step by step, with the reference's normalisations
(§8 items 6-8): f^L is evaluated at 2(ℓ^S_H + L^M_H)/ℓo, the force-velocity and cycling-damping
terms use ṽ^S = 2 v^S_H/(ℓo vmax) while the XE damping and tracking terms use ṽ^X = v^X_H/ℓo,
the numerical damping β^ε acts on the half velocity, the tendon damping is U·k̂^T(ℓ̃^T) + β^ε
(the separate smoothed stiffness curve), and the compressive element acts along the tendon on
ℓ^M_AT/ℓo. ET fiber velocity comes from the closed-form linear force balance (step 17).

Everything compiled lives in :func:`vexat_evaluate`, which writes the derivative and every
output (:data:`OUTPUT_NAMES`) into preallocated arrays; :func:`vexat_evaluate_cached` is the
same computation with a curve cache and the outputs optional (the integrator's path).

References
----------
Millard, M., Franklin, D. W., & Herzog, W. (2023). A three filament mechanistic model of
musculotendon force and impedance. eLife 12:RP88344, Eqs 1-24, 28-29 and Appendix B.4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vexatlab.models import ModelError
from vexatlab.models._curve_cache import cached_pair, cached_value, curve_bank
from vexatlab.models.kinematics import (
    dalpha_dlce,
    fiber_along_tendon,
    fiber_from_along_tendon,
    fixed_width_m,
)

# ---- curve bank rows --------------------------------------------------------------------------
CURVE_FL = 0  # active force-length (calibrated when use_calibrated_curves)
CURVE_FV = 1  # force-velocity (calibrated when use_calibrated_curves)
CURVE_ECM = 2  # ECM half curve
CURVE_F1 = 3  # proximal titin
CURVE_F2 = 4  # distal titin
CURVE_FT = 5  # tendon force-length
CURVE_KT = 6  # tendon stiffness (damping) curve
CURVE_KE = 7  # compressive element
CURVE_PE = 8  # passive force-length (only used by set-up routines)
N_CURVES = 9

# ---- constants vector ---------------------------------------------------------------------------
C_FISO = 0
C_LOPT = 1
C_LTSLK = 2
C_VMAX = 3
C_H = 4
C_KX = 5
C_BETAX = 6
C_TAUS = 7
C_DCYC = 8
C_ALOW = 9
C_GLOW = 10
C_SV = 11
C_BETAP = 12
C_BETAA = 13
C_AOTI = 14
C_RSMOOTH = 15
C_LSBOND = 16
C_BETAECM = 17
C_BETAEPS = 18
C_UTDAMP = 19
C_BETACT = 20
C_DFTMAX = 21
C_LMHN = 22
C_LTIFIXHN = 23
C_LAN = 24
C_LT12N = 25
C_SCALEECM = 26
C_SCALEP = 27
C_SCALED = 28
C_INIT = 29
C_ELASTIC = 30
C_AMIN = 31
C_TAUA = 32
C_TAUD = 33
N_CONSTANTS = 34

#: Names (with units) of the model outputs written by :func:`vexat_evaluate`, in order.
OUTPUT_NAMES = (
    "tendon_force_N",
    "fiber_force_along_tendon_N",
    "fiber_force_N",
    "active_force_N",
    "passive_force_N",
    "fiber_length_m",
    "fiber_velocity_m_per_s",
    "fiber_length_along_tendon_m",
    "fiber_velocity_along_tendon_m_per_s",
    "pennation_angle_rad",
    "tendon_length_m",
    "tendon_velocity_m_per_s",
    "crossbridge_length_m",
    "active_force_length_multiplier",
    "force_velocity_multiplier",
    "titin1_force_N",
    "titin2_force_N",
    "ecm_force_N",
    "compressive_force_N",
    "musculotendon_stiffness_N_per_m",
    "musculotendon_damping_Ns_per_m",
    "fiber_stiffness_N_per_m",
    "fiber_damping_Ns_per_m",
    "fiber_stiffness_along_tendon_N_per_m",
    "fiber_damping_along_tendon_Ns_per_m",
    "tendon_stiffness_N_per_m",
    "tendon_damping_Ns_per_m",
    "crossbridge_stiffness_N_per_m",
    "crossbridge_damping_Ns_per_m",
    "ce_stiffness_eq28_N_per_m",
    "ce_damping_eq29_Ns_per_m",
    "force_balance_residual_N",
    "sliding_acceleration_hill_error_m_per_s2",
    "sliding_acceleration_damping_m_per_s2",
    "sliding_acceleration_tracking_m_per_s2",
)
N_OUTPUTS = len(OUTPUT_NAMES)
_O = {name: i for i, name in enumerate(OUTPUT_NAMES)}
O_FT = _O["tendon_force_N"]
O_FAT = _O["fiber_force_along_tendon_N"]
O_FCE = _O["fiber_force_N"]
O_FACT = _O["active_force_N"]
O_FPAS = _O["passive_force_N"]
O_LCE = _O["fiber_length_m"]
O_DLCE = _O["fiber_velocity_m_per_s"]
O_LAT = _O["fiber_length_along_tendon_m"]
O_DLAT = _O["fiber_velocity_along_tendon_m_per_s"]
O_ALPHA = _O["pennation_angle_rad"]
O_LT = _O["tendon_length_m"]
O_DLT = _O["tendon_velocity_m_per_s"]
O_LX = _O["crossbridge_length_m"]
O_FL = _O["active_force_length_multiplier"]
O_FV = _O["force_velocity_multiplier"]
O_F1 = _O["titin1_force_N"]
O_F2 = _O["titin2_force_N"]
O_FECM = _O["ecm_force_N"]
O_FKE = _O["compressive_force_N"]
O_KM = _O["musculotendon_stiffness_N_per_m"]
O_DM = _O["musculotendon_damping_Ns_per_m"]
O_KF = _O["fiber_stiffness_N_per_m"]
O_DF = _O["fiber_damping_Ns_per_m"]
O_KFAT = _O["fiber_stiffness_along_tendon_N_per_m"]
O_DFAT = _O["fiber_damping_along_tendon_Ns_per_m"]
O_KT = _O["tendon_stiffness_N_per_m"]
O_DT = _O["tendon_damping_Ns_per_m"]
O_KX = _O["crossbridge_stiffness_N_per_m"]
O_DX = _O["crossbridge_damping_Ns_per_m"]
O_K28 = _O["ce_stiffness_eq28_N_per_m"]
O_D29 = _O["ce_damping_eq29_Ns_per_m"]
O_ERRF = _O["force_balance_residual_N"]
O_ACC_HILL = _O["sliding_acceleration_hill_error_m_per_s2"]
O_ACC_DAMP = _O["sliding_acceleration_damping_m_per_s2"]
O_ACC_TRACK = _O["sliding_acceleration_tracking_m_per_s2"]


@dataclass(frozen=True)
class VexatSystem:
    """The compiled-code view of a VEXAT parameter set.

    Attributes
    ----------
    constants : numpy.ndarray, shape (N_CONSTANTS,)
        Scalars in the ``C_*`` order.
    curves : numpy.ndarray, shape (N_CURVES, PACKED_SIZE)
        Packed Bézier rows in the ``CURVE_*`` order.
    elastic_tendon : bool
    n_states : int
        Muscle states (4 ET, 3 RT), activation excluded.
    """

    constants: np.ndarray
    curves: np.ndarray
    elastic_tendon: bool
    n_states: int


def _tendon_is_elastic(params, tendon: str | None) -> bool:
    t = tendon if tendon is not None else getattr(params, "tendon", "elastic")
    if t not in ("elastic", "rigid"):
        raise ModelError(f"tendon = {t!r} is not allowed; allowed: 'elastic', 'rigid'")
    return t == "elastic"


def build_vexat_system(params, tendon: str | None = None, initialization: bool = False):
    """Pack a :class:`vexatlab.params.MuscleParameters` set for the compiled VEXAT functions.

    Parameters
    ----------
    params : MuscleParameters
        A VEXAT parameter set (``vexatlab.presets.cat_soleus(model="vexat", ...)``).
    tendon : {"elastic", "rigid"}, optional
        Overrides ``params.tendon``.
    initialization : bool
        Switch the active titin-actin damping off, as the reference does while
        ``modelConfig.initializeState = 1`` (spec §1.3 step 23).

    Returns
    -------
    VexatSystem
    """
    arch = params.architecture
    sar = params.sarcomere
    act = params.activation
    cv = params.curves
    elastic = _tendon_is_elastic(params, tendon)
    calibrated = bool(getattr(params, "use_calibrated_curves", True))
    fl = cv["active_force_length_calibrated"] if calibrated else cv["active_force_length"]
    fv = cv["force_velocity_calibrated"] if calibrated else cv["force_velocity"]
    rows = [None] * N_CURVES
    rows[CURVE_FL] = fl
    rows[CURVE_FV] = fv
    rows[CURVE_ECM] = cv["ecm_half"]
    rows[CURVE_F1] = cv["titin_proximal"]
    rows[CURVE_F2] = cv["titin_distal"]
    rows[CURVE_FT] = cv["tendon_force_length"]
    rows[CURVE_KT] = cv["tendon_stiffness"]
    rows[CURVE_KE] = cv["compressive"]
    rows[CURVE_PE] = cv["fiber_force_length"]
    bank = curve_bank(rows)

    lo = float(arch.optimal_fiber_length_m)
    h = fixed_width_m(lo, float(arch.pennation_angle_rad))
    c = np.zeros(N_CONSTANTS)
    c[C_FISO] = arch.max_isometric_force_N
    c[C_LOPT] = lo
    c[C_LTSLK] = arch.tendon_slack_length_m
    c[C_VMAX] = arch.max_contraction_velocity_lo_per_s
    c[C_H] = h
    c[C_KX] = sar.crossbridge_stiffness_norm
    c[C_BETAX] = sar.crossbridge_damping_norm
    c[C_TAUS] = sar.sliding_time_constant_s
    c[C_DCYC] = sar.crossbridge_cycling_damping
    c[C_ALOW] = sar.low_activation_threshold
    c[C_GLOW] = sar.low_activation_gain
    c[C_SV] = sar.force_velocity_calibration_factor
    c[C_BETAP] = sar.titin_actin_damping_passive
    c[C_BETAA] = sar.titin_actin_damping_active_max
    c[C_AOTI] = sar.titin_activation_threshold
    c[C_RSMOOTH] = sar.smooth_step_radius
    c[C_LSBOND] = sar.titin_actin_bond_min_length_norm
    c[C_BETAECM] = sar.ecm_damping_norm
    c[C_BETAEPS] = arch.numerical_damping
    c[C_UTDAMP] = arch.tendon_damping_linear_s
    c[C_BETACT] = arch.tendon_damping_constant
    c[C_DFTMAX] = cv["tendon_force_length"].dydx_end[1]
    c[C_LMHN] = sar.myosin_half_length_norm
    c[C_LTIFIXHN] = sar.titin_fixed_length_norm
    c[C_LAN] = sar.actin_length_norm
    c[C_LT12N] = sar.t12_length_norm
    c[C_SCALEECM] = sar.scale_ecm
    c[C_SCALEP] = sar.scale_titin_proximal
    c[C_SCALED] = sar.scale_titin_distal
    c[C_INIT] = 1.0 if initialization else 0.0
    c[C_ELASTIC] = 1.0 if elastic else 0.0
    c[C_AMIN] = act.minimum_activation
    c[C_TAUA] = act.activation_time_constant_s
    c[C_TAUD] = act.deactivation_time_constant_s
    return VexatSystem(c, bank, elastic, 4 if elastic else 3)


@njit(cache=True)
def vexat_evaluate(x, a, lp, dlp, c, bank, dx, out):
    """Evaluate the VEXAT state derivative and every output (spec model.md §1.3).

    Parameters
    ----------
    x : float64[4] (ET) or float64[3] (RT)
        Muscle state, SI units (see module docstring).
    a : float
        Activation, already clamped to [a_min, 1].
    lp, dlp : float
        Path length [m] and path velocity [m/s].
    c : float64[N_CONSTANTS]
    bank : float64[N_CURVES, PACKED_SIZE]
    dx : float64[n_states]
        Receives the derivative (ET [ℓ̇^M, v̇^S_H, v^S_H, ℓ̇^1_H]; RT [v̇^S_H, v^S_H, ℓ̇^1_H]).
    out : float64[N_OUTPUTS]
        Receives the outputs of :data:`OUTPUT_NAMES`.
    """
    vexat_evaluate_cached(x, a, lp, dlp, c, bank, dx, out, np.empty(0), np.bool_(True), np.int64(0))


@njit(cache=True, _nrt=False)
def vexat_evaluate_cached(x, a, lp, dlp, c, bank, dx, out, cache, want_outputs, off):
    """:func:`vexat_evaluate` with a curve cache and optional outputs (the integrator's path).

    Parameters
    ----------
    x, a, lp, dlp, c, bank, dx, out
        As :func:`vexat_evaluate`.
    cache : float64[:]
        A :func:`vexatlab.models._curve_cache.new_curve_cache` (``N_CURVES`` rows) for this
        ``bank``, or an empty array (no caching). Cached evaluations are identical to fresh ones.
    want_outputs : bool
        Write ``out``; without it only ``dx`` is computed (the outputs are only needed at the
        output samples, not at every stage of every step).
    off : int
        Index of the first muscle state in ``x`` and ``dx`` (the integrator passes its whole
        state vector, activation first, rather than a slice: a slice is a new array view whose
        reference counting costs more than the arithmetic of a cached evaluation).
    """
    fiso = c[C_FISO]
    lo = c[C_LOPT]
    lts = c[C_LTSLK]
    vmax = c[C_VMAX]
    h = c[C_H]
    elastic = c[C_ELASTIC] > 0.5
    lmH = c[C_LMHN] * lo

    # ---- A. position level -------------------------------------------------------------
    if elastic:
        lce = x[off + 0]
        dlaH = x[off + 1]
        laH = x[off + 2]
        l1H = x[off + 3]
    else:
        dlaH = x[off + 0]
        laH = x[off + 1]
        l1H = x[off + 2]
        # step 1: the fiber follows the path; a negative lceAT loses its sign (reference)
        lce, _ca, _sa = fiber_from_along_tendon(lp - lts, h)

    lceH = 0.5 * lce
    lceHN = lceH / lo
    lxH = lceH - (lmH + laH)
    lxHN = lxH / lo
    l1HN = l1H / lo
    l2H = lceH - (l1H + c[C_LTIFIXHN] * lo)
    l2HN = l2H / lo

    lceAT, cosA, sinA = fiber_along_tendon(lce, h)
    lt = lp - lceAT
    # a rigid tendon may have zero slack length (rabbit fibril): no tendon normalisation then
    ltN = lt / lts if elastic else 1.0

    # step 7: f^L at the full-sarcomere equivalent 2(ℓ^S_H + L^M_H)/ℓo
    lamN = 2.0 * (lmH + laH) / lo
    flN = cached_value(bank, CURVE_FL, lamN, cache)
    kxHNN = a * flN * c[C_KX]
    betaxHNN = a * flN * c[C_BETAX]

    f1kHN, k1HNN = cached_pair(bank, CURVE_F1, l1HN, cache)
    f1kHN *= c[C_SCALEP]
    k1HNN *= c[C_SCALEP]
    f2kHN, k2HNN = cached_pair(bank, CURVE_F2, l2HN, cache)
    f2kHN *= c[C_SCALED]
    k2HNN *= c[C_SCALED]
    fEcmfcnHN, kEcmHNN = cached_pair(bank, CURVE_ECM, lceHN, cache)
    fEcmfcnHN *= c[C_SCALEECM]
    kEcmHNN *= c[C_SCALEECM]

    fTfcnN = 0.0
    kTNN = math.inf
    if elastic:
        fTfcnN, kTNN = cached_pair(bank, CURVE_FT, ltN, cache)

    # step 12: the compressive element takes the along-tendon length
    fCpN, kCpN = cached_pair(bank, CURVE_KE, lceAT / lo, cache)

    # ---- B. velocity level --------------------------------------------------------------
    dlaNN = 2.0 * dlaH / (lo * vmax)
    # the reference always scales the argument by s^V; with the calibrated curve the two
    # factors cancel (spec §7.2), with the raw curve vmax is effectively vmax/s^V
    fvN = cached_value(bank, CURVE_FV, dlaNN * c[C_SV], cache)
    betaEcmHNN = c[C_BETAECM] * fEcmfcnHN + c[C_BETAEPS]
    betaTNN = 0.0
    if elastic:
        betaTNN = (
            cached_value(bank, CURVE_KT, ltN, cache) * c[C_UTDAMP]
            + c[C_DFTMAX] * c[C_BETACT]
            + c[C_BETAEPS]
        )

    if elastic:
        # step 17: the along-tendon force balance is linear in dlce
        A = -(kxHNN * lxHN - betaxHNN * dlaH / lo + f2kHN + fEcmfcnHN) * cosA + fCpN
        B = fTfcnN + betaTNN * dlp / lts
        C = -(betaxHNN * 0.5 / lo + betaEcmHNN * 0.5 / lo) * cosA - betaTNN / (cosA * lts)
        dlce = -(A + B) / C
    else:
        dlce = dlp * cosA

    dlceAT = dlce / cosA
    dlt = dlp - dlceAT
    dltN = dlt / lts if elastic else 0.0
    dlceH = 0.5 * dlce
    dlceHN = dlceH / lo
    dlxH = dlceH - dlaH
    dlxHN = dlxH / lo

    # ---- C. titin (sticky spring, titinModelType 0) -------------------------------------
    ao = c[C_AOTI]
    R = c[C_RSMOOTH]
    aTi = 1.0 - math.exp(-(a / ao) * (a / ao))
    uTiA = 0.5 + 0.5 * math.tanh((c[C_LAN] - (l1HN + c[C_LT12N])) / R)
    uTiLMin = 0.5 + 0.5 * math.tanh((lceHN - 0.5 * c[C_LSBOND]) / R)
    beta1HNN = c[C_BETAP] + c[C_BETAA] * aTi * uTiA * uTiLMin * (1.0 - c[C_INIT])
    dl1HN = (f2kHN - f1kHN) / beta1HNN
    dl1H = dl1HN * lo
    f1HN = f1kHN + beta1HNN * dl1HN
    f2HN = f2kHN

    # ---- D. forces ------------------------------------------------------------------------
    fEcmHN = fEcmfcnHN + betaEcmHNN * dlceHN
    fxHN = kxHNN * lxHN + betaxHNN * dlxHN
    if elastic:
        fTN = fTfcnN + betaTNN * dltN
    else:
        fTN = (fxHN + f2HN + fEcmHN) * cosA - fCpN
    fceN = fxHN + f2HN + fEcmHN - fCpN / cosA

    # ---- E. acceleration (Eq. 16) ----------------------------------------------------------
    aL = c[C_ALOW]
    accHill = (fxHN - a * flN * fvN) / c[C_TAUS]
    accDamp = -c[C_DCYC] * dlaNN
    accTrack = c[C_GLOW] * math.exp(-(a / aL) * (a / aL)) * (lxHN + dlxHN)
    ddlaH = (accHill + accDamp + accTrack) * lo

    if elastic:
        dx[off + 0] = dlce
        dx[off + 1] = ddlaH
        dx[off + 2] = dlaH
        dx[off + 3] = dl1H
    else:
        dx[off + 0] = ddlaH
        dx[off + 1] = dlaH
        dx[off + 2] = dl1H
    if not want_outputs:
        return

    # ---- F. outputs ------------------------------------------------------------------------
    out[O_FT] = fTN * fiso
    out[O_FAT] = fceN * fiso * cosA
    out[O_FCE] = fceN * fiso
    out[O_FACT] = fxHN * fiso
    out[O_FPAS] = (f2HN + fEcmHN) * fiso
    out[O_LCE] = lce
    out[O_DLCE] = dlce
    out[O_LAT] = lceAT
    out[O_DLAT] = dlceAT
    out[O_ALPHA] = math.atan2(sinA, cosA)
    out[O_LT] = lt if elastic else lts
    out[O_DLT] = dlt if elastic else 0.0
    out[O_LX] = lxH
    out[O_FL] = flN
    out[O_FV] = fvN
    out[O_F1] = f1HN * fiso
    out[O_F2] = f2HN * fiso
    out[O_FECM] = fEcmHN * fiso
    out[O_FKE] = fCpN * fiso
    out[O_ACC_HILL] = accHill * lo
    out[O_ACC_DAMP] = accDamp * lo
    out[O_ACC_TRACK] = accTrack * lo
    out[O_ERRF] = (-(fxHN + f2HN + fEcmHN) * cosA + fCpN + fTN) * fiso if elastic else 0.0

    # impedance (reference calcMillard2023VexatMuscleInfo l.1245-1383): half-sarcomere
    # elements ×0.5 (two halves in series), titin 1 and 2 in series as complex numbers,
    # in parallel with the ECM and the XE; the compressive element and the pennation add
    # geometric terms; the tendon (k = f^T', d = the damping coefficient) goes in series.
    k1 = 0.5 * fiso * k1HNN / lo
    d1 = 0.5 * fiso * beta1HNN / lo
    k2 = 0.5 * fiso * k2HNN / lo
    z1 = complex(k1, d1)
    z2 = complex(k2, 0.0)
    z12 = 1.0 / (1.0 / z1 + 1.0 / z2)
    zEcm = complex(0.5 * fiso * kEcmHNN / lo, 0.5 * fiso * betaEcmHNN / lo)
    kx = 0.5 * fiso * kxHNN / lo
    dxx = 0.5 * fiso * betaxHNN / lo
    zx = complex(kx, dxx)
    kCp = fiso * kCpN / lo
    dal = dalpha_dlce(lce, cosA, sinA)
    zf = z12 + zEcm + zx - kCp / cosA - (fCpN * fiso / (cosA * cosA)) * sinA * dal
    kf = zf.real
    df = zf.imag
    kfAT = kf * cosA - fiso * fceN * sinA * dal
    dfAT = df * cosA
    if elastic:
        kt = fiso * kTNN / lts
        dt = fiso * betaTNN / lts
        zm = 1.0 / (1.0 / complex(kfAT, dfAT) + 1.0 / complex(kt, dt))
        km = zm.real
        dm = zm.imag
    else:
        kt = math.inf
        dt = 0.0
        km = kfAT
        dm = dfAT
    out[O_KM] = km
    out[O_DM] = dm
    out[O_KF] = kf
    out[O_DF] = df
    out[O_KFAT] = kfAT
    out[O_DFAT] = dfAT
    out[O_KT] = kt
    out[O_DT] = dt
    out[O_KX] = kx
    out[O_DX] = dxx
    # paper Eqs 28-29 (App. B.4, Eqs 78/80 with dṽ^X/dṽ^M = 1/2), in SI units
    out[O_K28] = (0.5 * a * flN * c[C_KX] + 0.5 * k2HNN + 0.5 * kEcmHNN) * fiso / lo
    out[O_D29] = (0.5 * a * flN * c[C_BETAX] + c[C_BETAEPS]) * fiso / lo


def vexat_derivative(
    params,
    state,
    activation: float,
    path_length_m: float,
    path_velocity_m_per_s: float,
    tendon: str | None = None,
    initialization: bool = False,
    system: VexatSystem | None = None,
):
    """State derivative and outputs of the VEXAT model at one point (convenience wrapper).

    Parameters
    ----------
    params : MuscleParameters
    state : array_like
        ET [ℓ^M, v^S_H, ℓ^S_H, ℓ^1_H] or RT [v^S_H, ℓ^S_H, ℓ^1_H], SI units.
    activation : float
        Activation a (clamped to [a_min, 1] here, as the wrapper of the reference does).
    path_length_m, path_velocity_m_per_s : float
        Path length ℓ^P and velocity ℓ̇^P.
    tendon : {"elastic", "rigid"}, optional
    initialization : bool
        Active titin damping off (reference initialisation mode).
    system : VexatSystem, optional
        A prebuilt system (saves packing the curves on every call).

    Returns
    -------
    derivative : numpy.ndarray
    outputs : dict[str, float]
        Keyed by :data:`OUTPUT_NAMES`.
    """
    sysm = system if system is not None else build_vexat_system(params, tendon, initialization)
    x = np.ascontiguousarray(np.asarray(state, dtype=np.float64))
    if x.shape != (sysm.n_states,):
        raise ModelError(
            f"state has shape {x.shape}; the {'elastic' if sysm.elastic_tendon else 'rigid'}"
            f"-tendon VEXAT model needs {sysm.n_states} states"
        )
    a = min(max(float(activation), float(sysm.constants[C_AMIN])), 1.0)
    dx = np.empty(sysm.n_states)
    out = np.empty(N_OUTPUTS)
    vexat_evaluate(
        x,
        a,
        float(path_length_m),
        float(path_velocity_m_per_s),
        sysm.constants,
        sysm.curves,
        dx,
        out,
    )
    return dx, dict(zip(OUTPUT_NAMES, out.tolist(), strict=True))

