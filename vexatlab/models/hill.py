"""The Millard 2012 damped-equilibrium Hill model (reference
``calcMillard2012DampedEquilibriumMuscleInfo.m``, spec model.md §2).

* elastic tendon (ET): one state, the fiber length along the tendon ℓ^M_AT [m]; the fiber
  velocity solves the damped equilibrium
  (a f^L(ℓ̃^M) f^V(v̂) + f^PE(ℓ̃^M) + β v̂) cos α − f^T(ℓ̃^T) = 0 for v̂ = ℓ̇^M/(ℓo vmax);
* rigid tendon (RT): no state; ℓ^M_AT = ℓ^P − ℓsT, ℓ̇^M = ℓ̇^P cos α. For an OpenSim muscle
  (an ``[opensim]`` table with ``clamp_compressive_fiber_force``, the default) a fibre force
  below 0 is 0, as OpenSim's ``Millard2012EquilibriumMuscle::calcMuscleDynamicsInfo`` saturates
  the damping force with a rigid tendon (the elastic tendon's velocity solve never pushes);
  the force is then 0 whatever the length and velocity, and so are its stiffness and damping
  outputs (OpenSim still reports the unclamped fibre's stiffness there); elsewhere its damping
  output includes β, as its force does. The 2023 reference's rigid tendon does not clamp, and
  leaves β out of the damping output.

Uncalibrated f^L and f^V, purely elastic tendon. The fiber damping β is a parameter (0.1 Kirsch
ET and HL2002, 0.01 classic FL/FV and Leonard 2010, 0 Kirsch RT); whenever β = 0 the minimum
activation is 0.001 (spec §2, kirsch1994 §2.5).

The velocity solve is a Newton iteration safeguarded by a bracket (the residual is monotone in
v̂ because f^V' > 0 and β ≥ 0), so unlike the reference it needs no inverse-curve initial guess
and never resets to an interval end; it converges to |err| ≤ 1e-12 (normalised force).

References
----------
Millard, M., Uchida, T., Seth, A., & Delp, S. L. (2013). Flexing computational muscle: modeling
and simulation of musculotendon dynamics. J. Biomech. Eng. 135(2):021005.
Millard, M., Franklin, D. W., & Herzog, W. (2023). eLife 12:RP88344, Eqs 26-27.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from vexatlab.models import ModelError
from vexatlab.models._curve_cache import STRIDE, cached_pair, curve_bank, row_pair
from vexatlab.models.kinematics import dalpha_dlce, fiber_from_along_tendon, fixed_width_m

CURVE_FL = 0
CURVE_FV = 1
CURVE_PE = 2
CURVE_FT = 3
N_CURVES = 4

H_FISO = 0
H_LOPT = 1
H_LTSLK = 2
H_VMAX = 3
H_H = 4
H_BETA = 5
H_AMIN = 6
H_LATMIN = 7
H_LMIN = 8
H_ELASTIC = 9
H_TAUA = 10
H_TAUD = 11
H_OPENSIM = 12  # 1: an OpenSim muscle (its rigid-tendon damping output includes β)
H_NO_COMPRESSION = 13  # 1: a rigid-tendon fibre force below 0 is 0 (OpenSim's Millard model)
N_CONSTANTS = 14

#: Minimum activation the reference uses whenever the fiber damping is 0.
UNDAMPED_MINIMUM_ACTIVATION = 0.001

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
    "active_force_length_multiplier",
    "force_velocity_multiplier",
    "normalized_fiber_velocity",
    "fiber_damping_force_N",
    "musculotendon_stiffness_N_per_m",
    "musculotendon_damping_Ns_per_m",
    "fiber_stiffness_N_per_m",
    "fiber_damping_Ns_per_m",
    "fiber_stiffness_along_tendon_N_per_m",
    "fiber_damping_along_tendon_Ns_per_m",
    "tendon_stiffness_N_per_m",
    "tendon_damping_Ns_per_m",
    "equilibrium_residual_N",
    "is_clamped",
)
N_OUTPUTS = len(OUTPUT_NAMES)
_O = {name: i for i, name in enumerate(OUTPUT_NAMES)}


@dataclass(frozen=True)
class HillSystem:
    """Compiled-code view of a Hill parameter set (see :func:`build_hill_system`)."""

    constants: np.ndarray
    curves: np.ndarray
    elastic_tendon: bool
    n_states: int


def build_hill_system(params, tendon: str | None = None, fiber_damping: float = 0.1):
    """Pack a Hill parameter set (``cat_soleus(model="hill")``) for the compiled functions.

    Parameters
    ----------
    params : MuscleParameters
    tendon : {"elastic", "rigid"}, optional
        Overrides ``params.tendon``.
    fiber_damping : float
        Normalised fiber damping β ≥ 0 (multiplies v̂). β = 0 sets a_min = 0.001.
    """
    t = tendon if tendon is not None else getattr(params, "tendon", "elastic")
    if t not in ("elastic", "rigid"):
        raise ModelError(f"tendon = {t!r} is not allowed; allowed: 'elastic', 'rigid'")
    if not (np.isfinite(fiber_damping) and fiber_damping >= 0.0):
        raise ModelError(f"hill_fiber_damping = {fiber_damping!r}; allowed range [0, inf)")
    elastic = t == "elastic"
    arch = params.architecture
    cv = params.curves
    rows = [None] * N_CURVES
    rows[CURVE_FL] = cv["active_force_length"]
    rows[CURVE_FV] = cv["force_velocity"]
    rows[CURVE_PE] = cv["fiber_force_length"]
    rows[CURVE_FT] = cv["tendon_force_length"]
    bank = curve_bank(rows)
    lo = float(arch.optimal_fiber_length_m)
    h = fixed_width_m(lo, float(arch.pennation_angle_rad))
    c = np.zeros(N_CONSTANTS)
    c[H_FISO] = arch.max_isometric_force_N
    c[H_LOPT] = lo
    c[H_LTSLK] = arch.tendon_slack_length_m
    c[H_VMAX] = arch.max_contraction_velocity_lo_per_s
    c[H_H] = h
    c[H_BETA] = fiber_damping
    amin = float(params.activation.minimum_activation)
    opensim = getattr(params, "opensim", None)
    if opensim is None:
        c[H_AMIN] = UNDAMPED_MINIMUM_ACTIVATION if fiber_damping == 0.0 else amin
        c[H_LATMIN] = arch.minimum_fiber_length_along_tendon_m
        c[H_LMIN] = arch.minimum_fiber_length_m
    else:
        # an OpenSim muscle keeps its own minimum activation, and OpenSim's fibre-length clamp
        # (the kernel clamps the along-tendon length at 1.5 * H_LATMIN)
        c[H_AMIN] = amin
        lmin, lat_min = opensim.minimum_fiber_length_m(lo, float(arch.pennation_angle_rad))
        c[H_LATMIN] = lat_min / 1.5
        c[H_LMIN] = lmin
        c[H_OPENSIM] = 1.0
        c[H_NO_COMPRESSION] = 1.0 if opensim.clamp_compressive_fiber_force else 0.0
    c[H_ELASTIC] = 1.0 if elastic else 0.0
    c[H_TAUA] = params.activation.activation_time_constant_s
    c[H_TAUD] = params.activation.deactivation_time_constant_s
    return HillSystem(c, bank, elastic, 1 if elastic else 0)


@njit(cache=True)
def solve_damped_equilibrium(afl, fpe_cos, ft, cosA, beta, fv_row):
    """v̂ solving (afl·f^V(v̂) + β v̂)·cos α + fpe_cos − ft = 0 (bracketed Newton).

    Returns (v̂, residual). The residual is strictly increasing in v̂ when afl > 0 or β > 0,
    so the root is unique; the bracket is widened geometrically until it holds the root.
    """
    target = ft - fpe_cos

    def g(v):
        f, d = row_pair(fv_row, v)
        return (afl * f + beta * v) * cosA - target, (afl * d + beta) * cosA

    lo = -1.0
    hi = 1.0
    glo, _ = g(lo)
    ghi, _ = g(hi)
    k = 0
    while glo > 0.0 and k < 200:
        hi = lo
        ghi = glo
        lo = 2.0 * lo
        glo, _ = g(lo)
        k += 1
    k = 0
    while ghi < 0.0 and k < 200:
        lo = hi
        glo = ghi
        hi = 2.0 * hi
        ghi, _ = g(hi)
        k += 1
    if glo > 0.0 or ghi < 0.0:
        return math.nan, math.nan
    # start from the classic (undamped) Hill guess clipped into the bracket
    v = 0.0 if lo < 0.0 < hi else 0.5 * (lo + hi)
    r = 0.0
    for _ in range(200):
        r, dr = g(v)
        if abs(r) <= 1e-13:
            break
        if r > 0.0:
            hi = v
        else:
            lo = v
        vn = v - r / dr if dr > 0.0 else 0.5 * (lo + hi)
        if not (lo < vn < hi):
            vn = 0.5 * (lo + hi)
        if abs(vn - v) <= 1e-15 * max(1.0, abs(v)):
            v = vn
            r, dr = g(v)
            break
        v = vn
    return v, r


#: Cache slot (after the curve rows) holding the last velocity solution, the warm start.
CACHE_VHAT = STRIDE * N_CURVES
#: Size of a Hill integrator cache (:func:`vexatlab.models._curve_cache.new_curve_cache`).
CACHE_SIZE = CACHE_VHAT + 1


@njit(cache=True, inline="always")
def solve_damped_equilibrium_warm(v0, afl, fpe_cos, ft, cosA, beta, bank, cache):
    """:func:`solve_damped_equilibrium` by Newton from a nearby solution v0.

    Inside an integration consecutive solves differ by a stage or a finite-difference
    perturbation, so Newton from the previous v̂ converges in one to three iterations instead of
    the bracket search plus ~5 iterations from v̂ = 0. The same stopping rules as the cold solve
    apply (|residual| ≤ 1e-13 normalised force, or a negligible step); every evaluated point
    narrows a bracket, and a step leaving it, a non-increasing residual or slow progress hands
    over to the bracketed cold solve. f^V goes through the curve cache ``cache`` (so its
    Bézier inversion is warm-started too).

    Returns
    -------
    (v̂, residual, f^V(v̂), f^V'(v̂))
        The curve value and slope come from the last evaluation, which is at v̂.
    """
    target = ft - fpe_cos
    lo = -math.inf
    hi = math.inf
    v = v0
    if np.isfinite(v):
        for _ in range(8):
            f, d = cached_pair(bank, CURVE_FV, v, cache)
            r = (afl * f + beta * v) * cosA - target
            dr = (afl * d + beta) * cosA
            if abs(r) <= 1e-13:
                return v, r, f, d
            if not (dr > 0.0 and np.isfinite(r)):
                break
            if r > 0.0:
                hi = v
            else:
                lo = v
            vn = v - r / dr
            if not (lo < vn < hi):
                if not (np.isfinite(lo) and np.isfinite(hi)):
                    break
                vn = 0.5 * (lo + hi)
            if abs(vn - v) <= 1e-15 * max(1.0, abs(v)):
                f, d = cached_pair(bank, CURVE_FV, vn, cache)
                return vn, (afl * f + beta * vn) * cosA - target, f, d
            v = vn
    v, r = solve_damped_equilibrium(afl, fpe_cos, ft, cosA, beta, bank[CURVE_FV])
    f, d = cached_pair(bank, CURVE_FV, v, cache)
    return v, r, f, d


@njit(cache=True)
def hill_evaluate(x, a, lp, dlp, c, bank, dx, out):
    """Hill model derivative (ET: [ℓ̇^M_AT]; RT: nothing) and outputs (:data:`OUTPUT_NAMES`).

    ``a`` must already be clamped to [a_min, 1].
    """
    hill_evaluate_cached(x, a, lp, dlp, c, bank, dx, out, np.empty(0), np.bool_(True), np.int64(0))


@njit(cache=True, _nrt=False)
def hill_evaluate_cached(x, a, lp, dlp, c, bank, dx, out, cache, want_outputs, off):
    """:func:`hill_evaluate` with a curve cache and optional outputs (the integrator's path).

    Parameters
    ----------
    x, a, lp, dlp, c, bank, dx, out
        As :func:`hill_evaluate`.
    cache : float64[:]
        Empty (no caching: exactly :func:`hill_evaluate`) or a cache of :data:`CACHE_SIZE`
        slots, which also warm-starts the velocity solve from the previous solution
        (:func:`solve_damped_equilibrium_warm`; same convergence test, so v̂ agrees with the
        cold solve to the solver tolerance rather than bit for bit).
    want_outputs : bool
        Write ``out``; without it only ``dx`` is computed.
    off : int
        Index of the muscle state in ``x`` and ``dx`` (whole state vector, no slice view).
    """
    fiso = c[H_FISO]
    lo = c[H_LOPT]
    lts = c[H_LTSLK]
    vmax = c[H_VMAX]
    h = c[H_H]
    beta = c[H_BETA]
    elastic = c[H_ELASTIC] > 0.5
    clamped = False
    if elastic:
        lceAT = x[off + 0]
    else:
        lceAT = lp - lts
    # clampFiberStateAlongTendon at 1.5·ℓ_AT,min (≈ 0 m; the effective limit is ℓ^M_min = h)
    if lceAT <= 1.5 * c[H_LATMIN]:
        lceAT = 1.5 * c[H_LATMIN]
        clamped = True
    lce, cosA, sinA = fiber_from_along_tendon(lceAT, h)
    lceN = lce / lo
    lt = lp - lceAT if elastic else lts
    ltN = lt / lts if elastic else 1.0
    fpe, kpe = cached_pair(bank, CURVE_PE, lceN, cache)
    fal, kal = cached_pair(bank, CURVE_FL, lceN, cache)
    if elastic:
        ft, kft = cached_pair(bank, CURVE_FT, ltN, cache)
        if cache.shape[0] > CACHE_VHAT:
            vhat, resid, fv, kfv = solve_damped_equilibrium_warm(
                cache[CACHE_VHAT], a * fal, fpe * cosA, ft, cosA, beta, bank, cache
            )
            if np.isfinite(vhat):
                cache[CACHE_VHAT] = vhat
        else:
            vhat, resid = solve_damped_equilibrium(
                a * fal, fpe * cosA, ft, cosA, beta, bank[CURVE_FV]
            )
            fv, kfv = row_pair(bank[CURVE_FV], vhat)
        dlce = vhat * lo * vmax
        if lce < c[H_LMIN]:
            dlce = 0.0
            clamped = True
        dlceAT = dlce / cosA
        dx[off + 0] = 0.0 if clamped and dlceAT < 0.0 else dlceAT
        if clamped and dlceAT < 0.0:
            dlceAT = 0.0
    else:
        dlceAT = dlp
        dlce = dlp * cosA
        vhat = dlce / (lo * vmax)
        fv, kfv = cached_pair(bank, CURVE_FV, vhat, cache)
        resid = 0.0
    if not want_outputs:
        return
    ffN = a * fal * fv + fpe + beta * vhat
    damping_force_n = beta * vhat
    saturated = False
    if not elastic and ffN < 0.0 and c[H_NO_COMPRESSION] > 0.5:
        # OpenSim: the damper gives at most the force that leaves the fibre at 0
        saturated = True
        damping_force_n = -(a * fal * fv + fpe)
        ffN = 0.0
    if elastic:
        ftN = ft
    else:
        ftN = 0.0 if clamped else ffN * cosA
    dal = dalpha_dlce(lce, cosA, sinA)
    # linearised stiffness and damping (reference l.470-500, 760-850; experiments.md §0)
    kf = fiso * (a * kal * fv + kpe) / lo
    # the reference's rigid-tendon variant omits β from the damping output although its force
    # has β v̂; an OpenSim muscle's does not
    df = fiso * (a * fal * kfv + (beta if elastic or c[H_OPENSIM] > 0.5 else 0.0)) / (lo * vmax)
    kfAT = kf * cosA - fiso * ffN * sinA * dal
    dfAT = df * cosA
    if elastic:
        kt = fiso * kft / lts
        if kt == 0.0 or (kfAT == 0.0 and dfAT == 0.0):
            # a slack tendon (f^T' = 0 below slack) or a fibre with no impedance: the series
            # impedance is 0, not a division by zero
            zm = complex(0.0, 0.0)
        else:
            zm = 1.0 / (1.0 / complex(kfAT, dfAT) + 1.0 / complex(kt, 0.0))
        km = zm.real
        dm = zm.imag
    else:
        kt = math.inf
        km = kfAT
        dm = dfAT
        if saturated:
            km = 0.0
            dm = 0.0
    out[0] = ftN * fiso
    out[1] = ffN * fiso * cosA
    out[2] = ffN * fiso
    out[3] = a * fal * fv * fiso
    out[4] = fpe * fiso
    out[5] = lce
    out[6] = dlce
    out[7] = lceAT
    out[8] = dlceAT
    out[9] = math.atan2(sinA, cosA)
    out[10] = lt
    out[11] = dlp - dlceAT if elastic else 0.0
    out[12] = fal
    out[13] = fv
    out[14] = vhat
    out[15] = damping_force_n * fiso
    out[16] = km
    out[17] = dm
    out[18] = kf
    out[19] = df
    out[20] = kfAT
    out[21] = dfAT
    out[22] = kt
    out[23] = 0.0
    out[24] = resid * fiso
    out[25] = 1.0 if clamped else 0.0


def hill_derivative(
    params,
    state,
    activation: float,
    path_length_m: float,
    path_velocity_m_per_s: float,
    tendon: str | None = None,
    fiber_damping: float = 0.1,
    system: HillSystem | None = None,
):
    """Derivative and outputs of the Hill model at one point (convenience wrapper).

    Returns
    -------
    derivative : numpy.ndarray, shape (1,) ET or (0,) RT
    outputs : dict[str, float]
    """
    sysm = system if system is not None else build_hill_system(params, tendon, fiber_damping)
    x = np.ascontiguousarray(np.asarray(state, dtype=np.float64).reshape(-1))
    if x.shape != (max(sysm.n_states, 0),) and not (sysm.n_states == 0 and x.size == 0):
        raise ModelError(f"state has shape {x.shape}; the Hill model needs {sysm.n_states}")
    if x.size == 0:
        x = np.zeros(1)
    a = min(max(float(activation), float(sysm.constants[H_AMIN])), 1.0)
    dx = np.zeros(1)
    out = np.empty(N_OUTPUTS)
    hill_evaluate(
        x,
        a,
        float(path_length_m),
        float(path_velocity_m_per_s),
        sysm.constants,
        sysm.curves,
        dx,
        out,
    )
    if not np.isfinite(out[0]):
        raise ModelError(
            "Hill damped-equilibrium velocity solve failed (no root of the force balance)"
        )
    return dx[: sysm.n_states].copy(), dict(zip(OUTPUT_NAMES, out.tolist(), strict=True))

