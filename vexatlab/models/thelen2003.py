"""The Thelen (2003) muscle, as OpenSim 4.6's ``Thelen2003Muscle``.

A Hill-type musculotendon: an active fibre and a passive fibre element in parallel, pennated at
constant fibre height (OpenSim's ``MuscleFixedWidthPennationModel``), in series with an
elastic or a rigid tendon. Where OpenSim's code and Thelen's 2003 paper differ, OpenSim's code
is followed; every curve and equilibrium is checked against OpenSim 4.6 itself in
``tests/test_thelen2003_opensim.py`` (skipped without the ``opensim`` package).

Equations (OpenSim ``Thelen2003Muscle.cpp``; symbols: ℓ̃ = ℓ^M/ℓo, ε = (ℓ^T − ℓsT)/ℓsT):

* active force-length: f^L(ℓ̃) = exp(−(ℓ̃ − 1)²/γ), γ = ``KshapeActive`` (default 0.45);
* passive force-length: f^PE(ℓ̃) = (exp(k^PE (ℓ̃ − 1)/ε0^M) − 1)/(exp(k^PE) − 1) for
  ℓ̃ > 1 and 0 below (OpenSim; the paper's formula is negative below ℓo),
  k^PE = ``KshapePassive`` (5), ε0^M = ``FmaxMuscleStrain`` (0.6);
* tendon: an exponential toe up to the toe strain, then linear (k_toe = 3, F_toe = 0.33):
  ε_toe = 99 ε0 e³/(166 e³ − 67) (OpenSim's exact value; the paper's 0.609 ε0 rounds it),
  k_lin = 0.67/(ε0 − ε_toe), ε0 = ``FmaxTendonStrain`` (0.04);
  f^T = F_toe (exp(k_toe ε/ε_toe) − 1)/(exp(k_toe) − 1) for 0 < ε ≤ ε_toe,
  F_toe + k_lin (ε − ε_toe) above, 0 for a slack tendon;
* force-velocity, OpenSim's ``calcdlceN`` (the inverse: fibre velocity from the force): with
  F = a f^L f^V the fibre's active force, a f^L = a·f^L,
  ṽ = s(a) (F − a f^L)/b, b = a f^L + F/A_f when shortening (F ≤ a f^L), b = (2 + 2/A_f)
  (a f^L F_len − F)/(F_len − 1) when lengthening; s(a) = 0.25 + 0.75 a scales the maximum
  shortening speed with activation; outside 0 < F < θ a f^L F_len (θ =
  ``fv_linear_extrap_threshold``, 0.95) ṽ is extrapolated linearly from the end point with
  the end point's slope. ṽ = ℓ̇^M/(v_max ℓo). The forward multiplier f^V(ṽ) (rigid tendon,
  the impedance outputs) is this relation's closed-form inverse on each branch;
* pennation: h = ℓo sin α_o; α = asin(h/ℓ^M) clamped to the ``maximum_pennation_angle``
  (α_max, default acos(0.1)); ℓ^M_AT = ℓ^M cos α;
* elastic tendon (state ℓ^M, as OpenSim): ℓ^T = ℓ^P − ℓ^M cos α, F = f^T/cos α − f^PE,
  ℓ̇^M = v_max ℓo ṽ(F); OpenSim's clamp: at or below the minimum fibre length h/sin α_max
  (``getMinimumFiberLength``) a shortening fibre stops;
* rigid tendon: ℓ^M_AT = ℓ^P − ℓsT, ℓ̇^M = ℓ̇^P cos α, F^T = f_o (a f^L f^V + f^PE) cos α;
* activation: OpenSim's ``MuscleFirstOrderActivationDynamicModel``, ȧ = (u − a)/τ with
  τ = τ_a (0.5 + 1.5 a) if u > a else τ_d/(0.5 + 1.5 a), u and a clamped to [a_min, 1]
  (the simulator's first-order rule, :func:`vexatlab.models.activation.activation_derivative`,
  identical for a in [a_min, 1]). OpenSim's default τ_d = 0.05 s is the paper's; the
  paper has no a_min (OpenSim's default 0.01).

Impedance outputs: as :mod:`vexatlab.models.degroote2016` (the fibre branch projected on the
along-tendon length and velocity, in series with the tendon; complex k + i·d at 1 rad/s).
Thelen's force-velocity relation has a kink at ṽ = 0 (dF/dṽ when lengthening is twice that
when shortening, for every A_f) and its passive curve one at ℓ̃ = 1; at a kink (within
:data:`KINK_TOLERANCE`) the outputs take the mean of the two one-sided slopes of what drives
the fibre, as a central-difference linearisation of the dynamics does: with the rigid tendon
(velocity-driven) the mean dF/dṽ, 1.5 times the shortening slope; with the elastic tendon
(force-driven) the mean dṽ/dF, so 4/3 times the shortening dF/dṽ. (No linearisation is exact
at a kink; these are stated choices.)

References
----------
Thelen, D. G. (2003). Adjustment of muscle mechanics model parameters to simulate dynamic
contractions in older adults. J. Biomech. Eng. 125(1):70-77.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from vexatlab.models import ModelError
from vexatlab.models.activation import ACTIVATION_FIRST_ORDER
from vexatlab.models.contract import (
    CORE_CAPABILITIES,
    ActivationConstants,
    CurveFunction,
    FlatParameterFile,
    Model,
    OperatingPoint,
    PackedModel,
    elementwise,
    grid_roots,
    named_preset,
    velocity_shared_state,
)

MODEL_NAME = "thelen2003"

#: tendon toe: shape factor and the normalised force at the toe's end (Thelen2003Muscle.cpp)
K_TOE = 3.0
F_TOE = 0.33

# ---- packed constants ----------------------------------------------------------------------
C_FISO = 0  # f_o [N]
C_LOPT = 1  # ℓo [m]
C_LTS = 2  # ℓsT [m]
C_VMAX = 3  # v_max ℓo [m/s]
C_H = 4  # fibre height h = ℓo sin α_o [m]
C_MAXPEN = 5  # α_max [rad]
C_LMIN = 6  # minimum fibre length [m]
C_KACT = 7  # γ
C_KPAS = 8  # k^PE
C_E0M = 9  # ε0^M
C_ETOE = 10  # ε_toe
C_KLIN = 11  # k_lin
C_AF = 12  # A_f
C_FLEN = 13  # F_len
C_FVTH = 14  # θ
C_ELASTIC = 15  # 1 elastic tendon, 0 rigid
N_CONSTANTS = 16

TENDONS = ("elastic", "rigid")

OUTPUT_NAMES = (
    "tendon_force_N",
    "musculotendon_stiffness_N_per_m",
    "musculotendon_damping_Ns_per_m",
    "fiber_force_N",
    "fiber_force_along_tendon_N",
    "active_fiber_force_N",
    "passive_fiber_elastic_force_N",
    "fiber_length_m",
    "fiber_velocity_m_per_s",
    "fiber_length_along_tendon_m",
    "fiber_velocity_along_tendon_m_per_s",
    "pennation_angle_rad",
    "tendon_length_m",
    "tendon_velocity_m_per_s",
    "normalized_tendon_force",
    "active_force_length_multiplier",
    "passive_force_multiplier",
    "force_velocity_multiplier",
    "normalized_fiber_velocity",
    "fiber_stiffness_N_per_m",
    "fiber_damping_Ns_per_m",
    "fiber_stiffness_along_tendon_N_per_m",
    "fiber_damping_along_tendon_Ns_per_m",
    "tendon_stiffness_N_per_m",
    "equilibrium_residual_N",
)
N_OUTPUTS = len(OUTPUT_NAMES)
_O = {name: i for i, name in enumerate(OUTPUT_NAMES)}

#: Force-balance tolerance of the initial state [f_o].
RESIDUAL_TOLERANCE_NORM = 1e-8
_N_SCAN = 600
#: |ṽ| and |ℓ̃ − 1| within which the impedance outputs use the mean slope at a kink.
KINK_TOLERANCE = 1e-12

_RANGES: tuple[tuple[str, float, bool, float, bool], ...] = (
    ("max_isometric_force_N", 0.0, True, math.inf, True),
    ("optimal_fiber_length_m", 0.0, True, math.inf, True),
    ("tendon_slack_length_m", 0.0, True, math.inf, True),
    ("pennation_angle_at_optimal_rad", 0.0, False, 0.5 * math.pi, True),
    ("max_contraction_velocity_lo_per_s", 0.0, True, math.inf, True),
    ("fmax_tendon_strain", 0.0, True, math.inf, True),
    ("fmax_muscle_strain", 0.0, True, math.inf, True),
    ("kshape_active", 0.0, True, math.inf, True),
    ("kshape_passive", 0.0, True, math.inf, True),
    ("af", 0.0, True, math.inf, True),
    ("flen", 1.0, True, math.inf, True),
    ("fv_linear_extrap_threshold", 1.0 / 1.4, True, 1.0, True),
    ("maximum_pennation_angle_rad", 0.0, True, 0.5 * math.pi, False),
    ("activation_time_constant_s", 0.0, True, math.inf, True),
    ("deactivation_time_constant_s", 0.0, True, math.inf, True),
    ("minimum_activation", 0.0, True, 1.0, True),
)


@dataclass(frozen=True)
class Thelen2003Parameters(FlatParameterFile):
    """Parameters of OpenSim's ``Thelen2003Muscle`` (SI units; OpenSim property names,
    lower case). The defaults are OpenSim 4.6's class defaults (a default-constructed
    ``Thelen2003Muscle``), the ``opensim-defaults`` preset.

    Attributes
    ----------
    max_isometric_force_N, optimal_fiber_length_m, tendon_slack_length_m : float
        f_o, ℓo, ℓsT > 0.
    pennation_angle_at_optimal_rad : float
        α_o in [0, π/2).
    max_contraction_velocity_lo_per_s : float
        v_max > 0 [ℓo/s] (OpenSim's ``max_contraction_velocity``).
    fmax_tendon_strain : float
        ε0 > 0, tendon strain at f_o (``FmaxTendonStrain``, default 0.04).
    fmax_muscle_strain : float
        ε0^M > 0, passive fibre strain at f_o (``FmaxMuscleStrain``, default 0.6).
    kshape_active, kshape_passive : float
        γ > 0 (``KshapeActive``, 0.45) and k^PE > 0 (``KshapePassive``, 5).
    af, flen : float
        A_f > 0 (``Af``, 0.25), F_len > 1 (``Flen``, 1.4).
    fv_linear_extrap_threshold : float
        θ in (1/1.4, 1) (default 0.95): the lengthening force a f^L θ F_len beyond which f^V
        is extrapolated linearly (the upper bound keeps the extrapolation point below the
        asymptote F_len; the lower bound above the isometric force for the default F_len).
    maximum_pennation_angle_rad : float
        α_max in (0, π/2] (default acos(0.1)).
    activation_time_constant_s, deactivation_time_constant_s : float
        τ_a, τ_d > 0 (OpenSim's 0.015 s and 0.05 s).
    minimum_activation : float
        a_min in (0, 1) (0.01).
    tendon : {"elastic", "rigid"}
        The tendon the set is for (OpenSim's ``ignore_tendon_compliance`` true: rigid).
    """

    MODEL_NAME: ClassVar[str] = MODEL_NAME
    REQUIRE_ALL_KEYS: ClassVar[bool] = True

    name: str = "OpenSim Thelen2003Muscle defaults"
    max_isometric_force_N: float = 1000.0
    optimal_fiber_length_m: float = 0.1
    tendon_slack_length_m: float = 0.2
    pennation_angle_at_optimal_rad: float = 0.0
    max_contraction_velocity_lo_per_s: float = 10.0
    fmax_tendon_strain: float = 0.04
    fmax_muscle_strain: float = 0.6
    kshape_active: float = 0.45
    kshape_passive: float = 5.0
    af: float = 0.25
    flen: float = 1.4
    fv_linear_extrap_threshold: float = 0.95
    maximum_pennation_angle_rad: float = math.acos(0.1)
    activation_time_constant_s: float = 0.015
    deactivation_time_constant_s: float = 0.05
    minimum_activation: float = 0.01
    tendon: str = "elastic"

    def __post_init__(self) -> None:
        self.check_ranges(_RANGES)
        if self.flen * self.fv_linear_extrap_threshold <= 1.0:
            raise ValueError(
                f"Thelen2003Parameters.fv_linear_extrap_threshold = "
                f"{self.fv_linear_extrap_threshold!r}: θ F_len = "
                f"{self.fv_linear_extrap_threshold * self.flen!r} must exceed 1 (F_len = "
                f"{self.flen!r})"
            )
        if self.pennation_angle_at_optimal_rad > self.maximum_pennation_angle_rad:
            raise ValueError(
                f"Thelen2003Parameters.pennation_angle_at_optimal_rad = "
                f"{self.pennation_angle_at_optimal_rad!r} exceeds maximum_pennation_angle_rad "
                f"= {self.maximum_pennation_angle_rad!r}"
            )
        if self.tendon not in TENDONS:
            raise ValueError(
                f"Thelen2003Parameters.tendon = {self.tendon!r}; allowed {', '.join(TENDONS)}"
            )

    @property
    def toe_strain(self) -> float:
        """ε_toe = 99 ε0 e³/(166 e³ − 67), OpenSim's exact toe strain [1]."""
        return toe_strain(self.fmax_tendon_strain)

    @property
    def fiber_width_m(self) -> float:
        """h = ℓo sin α_o, the constant fibre height [m]."""
        return self.optimal_fiber_length_m * math.sin(self.pennation_angle_at_optimal_rad)

    @property
    def minimum_fiber_length_m(self) -> float:
        """h/sin α_max, OpenSim's fibre-length floor (0 without pennation) [m]."""
        return self.fiber_width_m / math.sin(self.maximum_pennation_angle_rad)


def toe_strain(fmax_tendon_strain: float) -> float:
    """ε_toe = 99 ε0 e³/(166 e³ − 67) [1] (Thelen2003Muscle.cpp; 0.609 ε0 rounded)."""
    e3 = math.exp(3.0)
    return 99.0 * fmax_tendon_strain * e3 / (166.0 * e3 - 67.0)


# ---- presets -------------------------------------------------------------------------------


def opensim_defaults() -> Thelen2003Parameters:
    """OpenSim's defaults for a ``Thelen2003Muscle`` (the schema's defaults)."""
    return Thelen2003Parameters()


def cat_soleus_kbr1994() -> Thelen2003Parameters:
    """The cat soleus of the Kirsch study on Thelen curves: the architecture every cat soleus
    model here uses (:data:`vexatlab.presets.CAT_SOLEUS_ARCHITECTURE`), its tendon strain at
    f_o as ``FmaxTendonStrain`` and the cat soleus activation time constants (τ_a = 0.113 s,
    τ_d = 0.142 s); the curve shapes are OpenSim's defaults (no cat-specific value exists)."""
    from vexatlab.presets import CAT_SOLEUS_ARCHITECTURE as arch

    return Thelen2003Parameters(
        name="cat soleus Thelen 2003 (defaultFelineSoleus architecture)",
        max_isometric_force_N=arch.max_isometric_force_N,
        optimal_fiber_length_m=arch.optimal_fiber_length_m,
        tendon_slack_length_m=arch.tendon_slack_length_m,
        pennation_angle_at_optimal_rad=arch.pennation_angle_rad,
        max_contraction_velocity_lo_per_s=arch.max_contraction_velocity_lo_per_s,
        fmax_tendon_strain=arch.tendon_strain_at_one_norm_force,
        activation_time_constant_s=0.113,
        deactivation_time_constant_s=0.142,
    )


PRESETS = {
    "cat-soleus-kbr1994": cat_soleus_kbr1994,
    "opensim-defaults": opensim_defaults,
}


def preset(name: str) -> Thelen2003Parameters:
    """A Thelen 2003 preset by name (see :data:`PRESETS`)."""
    return named_preset(PRESETS, name)


# ---- curves (compiled; callable from Python) ------------------------------------------------


@njit(cache=True, _nrt=False)
def active_force_length(norm_fiber_length, kshape_active):
    """(f^L, df^L/dℓ̃) = exp(−(ℓ̃ − 1)²/γ) and its slope."""
    d = norm_fiber_length - 1.0
    f = math.exp(-d * d / kshape_active)
    return f, -2.0 * d / kshape_active * f


@njit(cache=True, _nrt=False)
def passive_force_length(norm_fiber_length, kshape_passive, fmax_muscle_strain):
    """(f^PE, df^PE/dℓ̃) = (exp(k^PE (ℓ̃ − 1)/ε0^M) − 1)/(exp(k^PE) − 1) and its slope above
    ℓ̃ = 1; zero at and below ℓo (OpenSim's ``calcfpe``; the paper's curve is negative there)."""
    if not norm_fiber_length > 1.0:
        return 0.0, 0.0
    den = math.exp(kshape_passive) - 1.0
    e = math.exp(kshape_passive * (norm_fiber_length - 1.0) / fmax_muscle_strain)
    return (e - 1.0) / den, kshape_passive * e / (fmax_muscle_strain * den)


@njit(cache=True, _nrt=False)
def tendon_force_length(strain, eps_toe, klin):
    """(f^T, df^T/dε) at the tendon strain ε: 0 when slack, exponential toe, then linear."""
    if strain > eps_toe:
        return F_TOE + klin * (strain - eps_toe), klin
    if strain > 0.0:
        g = F_TOE / (math.exp(K_TOE) - 1.0)
        e = math.exp(K_TOE * strain / eps_toe)
        return g * (e - 1.0), g * K_TOE / eps_toe * e
    return 0.0, 0.0


@njit(cache=True, _nrt=False)
def tendon_strain_of_force(norm_force, eps_toe, klin):
    """ε carrying f^T = the given normalised force (0 at or below 0)."""
    if norm_force > F_TOE:
        return eps_toe + (norm_force - F_TOE) / klin
    if norm_force > 0.0:
        return eps_toe / K_TOE * math.log(1.0 + norm_force * (math.exp(K_TOE) - 1.0) / F_TOE)
    return 0.0


@njit(cache=True, _nrt=False)
def velocity_scale(a):
    """s(a) = 0.25 + 0.75 a: the activation scaling of the maximum shortening speed."""
    return 0.25 + 0.75 * a


@njit(cache=True, _nrt=False)
def _branch(a, afl, fm, af, flen):
    """(ṽ, dṽ/dF) of Thelen's eq. 6/7 (no extrapolation) at the active force F = fm."""
    k = velocity_scale(a)
    if fm <= afl:
        b = afl + fm / af
        return k * (fm - afl) / b, k * (b - (fm - afl) / af) / (b * b)
    c = 2.0 + 2.0 / af
    den = c * (afl * flen - fm)
    v = k * (fm - afl) * (flen - 1.0) / den
    return v, k * (flen - 1.0) * c * afl * (flen - 1.0) / (den * den)


@njit(cache=True, _nrt=False)
def fiber_velocity_norm(a, afl, fm, af, flen, threshold):
    """(ṽ, dṽ/dF), OpenSim's ``calcdlceN``: the normalised fibre velocity at which the active
    fibre force is F = fm [f_o] (a f^L = afl), extrapolated linearly outside
    0 < F < θ a f^L F_len."""
    fmax = threshold * afl * flen
    if fm > 0.0 and fm < fmax:
        return _branch(a, afl, fm, af, flen)
    f0 = 0.0 if fm <= 0.0 else fmax
    v0, s0 = _branch(a, afl, f0, af, flen)
    return v0 + (fm - f0) * s0, s0


@njit(cache=True, _nrt=False)
def force_velocity(a, afl, vn, af, flen, threshold):
    """(f^V, df^V/dṽ): the inverse of :func:`fiber_velocity_norm` at the normalised velocity
    ṽ (closed form on each branch), divided by a f^L."""
    k = velocity_scale(a)
    v_lo, s_lo = _branch(a, afl, 0.0, af, flen)
    fmax = threshold * afl * flen
    v_hi, s_hi = _branch(a, afl, fmax, af, flen)
    if vn <= v_lo:
        fm = (vn - v_lo) / s_lo
        slope = 1.0 / s_lo
    elif vn >= v_hi:
        fm = fmax + (vn - v_hi) / s_hi
        slope = 1.0 / s_hi
    elif vn <= 0.0:
        # v (afl + F/A_f) = k (F − afl)
        fm = afl * (k + vn) / (k - vn / af)
        _, s = _branch(a, afl, fm, af, flen)
        slope = 1.0 / s
    else:
        c = 2.0 + 2.0 / af
        fm = afl * (vn * c * flen + k * (flen - 1.0)) / (k * (flen - 1.0) + vn * c)
        _, s = _branch(a, afl, fm, af, flen)
        slope = 1.0 / s
    return fm / afl, slope / afl


@njit(cache=True, _nrt=False)
def pennation(lm, h, maxpen):
    """(cos α, sin α) of the fixed-width model with OpenSim's clamp at α_max."""
    if h <= 0.0:
        return 1.0, 0.0
    phi = math.asin(h / lm) if lm > h else maxpen
    if phi > maxpen:
        phi = maxpen
    return math.cos(phi), math.sin(phi)


# ---- kernels -------------------------------------------------------------------------------


@njit(cache=True, _nrt=False)
def evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off):
    """The model's ``evaluate`` kernel (elastic tendon: state y[off] = ℓ^M [m])."""
    fiso = c[C_FISO]
    lo = c[C_LOPT]
    lts = c[C_LTS]
    vmax = c[C_VMAX]
    h = c[C_H]
    af = c[C_AF]
    flen = c[C_FLEN]
    th = c[C_FVTH]
    elastic = c[C_ELASTIC] > 0.5
    if elastic:
        lm = y[off]
        cos_a, sin_a = pennation(lm, h, c[C_MAXPEN])
        lat = lm * cos_a
    else:
        lat = lp - lts
        lm = math.sqrt(lat * lat + h * h)
        cos_a, sin_a = pennation(lm, h, c[C_MAXPEN])
    lt = lp - lat
    ftn, kt_n = tendon_force_length((lt - lts) / lts, c[C_ETOE], c[C_KLIN])
    if not lm > 0.0:
        # a trial stage outside the model (ℓ^M ≤ 0): NaN, which the integrator rejects
        lm = math.nan
    lmn = lm / lo
    fal, dfal = active_force_length(lmn, c[C_KACT])
    fpe, dfpe = passive_force_length(lmn, c[C_KPAS], c[C_E0M])
    afl = a * fal
    if not afl > 0.0:
        # f^L underflows far from ℓo: NaN (the integrator rejects the stage), not a raise
        afl = math.nan
    if elastic:
        fm = ftn / cos_a - fpe
        vn, dvdf = fiber_velocity_norm(a, afl, fm, af, flen, th)
        dlm = vn * vmax
        if lm <= c[C_LMIN] and dlm < 0.0:
            dlm = 0.0
        fv = fm / afl
        dfv = 1.0 / (dvdf * afl)
        # d(ℓ^M cos α)/dt = ℓ̇^M / cos α at constant height
        dlat = dlm / cos_a
        dlt = dlp - dlat
        dy[off] = dlm
    else:
        dlat = dlp
        dlm = dlp * cos_a
        vn = dlm / vmax
        fv, dfv = force_velocity(a, afl, vn, af, flen, th)
        dlt = 0.0
    if not want_outputs:
        return
    # the f^V and f^PE slopes jump at ṽ = 0 (shortening half as steep as lengthening in F)
    # and at ℓ̃ = 1: there the outputs take the mean of the one-sided slopes of what drives
    # the fibre (the elastic tendon's force: the mean dṽ/dF; the rigid tendon's velocity:
    # the mean dF/dṽ), as a central-difference linearisation of the dynamics measures
    if abs(vn) <= KINK_TOLERANCE:
        mean = 4.0 / 3.0 if elastic else 1.5
        dfv = mean * (1.0 + 1.0 / af) / velocity_scale(a)
    if abs(lmn - 1.0) <= KINK_TOLERANCE:
        dfpe = 0.5 * passive_force_length(1.0 + 2.0 * KINK_TOLERANCE, c[C_KPAS], c[C_E0M])[1]
    ffn = afl * fv + fpe
    fat = ffn * fiso * cos_a
    ft = ftn * fiso if elastic else fat
    kf = fiso * (a * dfal * fv + dfpe) / lo
    df = fiso * afl * dfv / vmax
    kfat = kf * cos_a * cos_a + ffn * fiso * sin_a * sin_a / lm
    dfat = df * cos_a * cos_a
    if elastic:
        ktend = fiso * kt_n / lts
        zf = complex(kfat, dfat)
        if abs(zf) == 0.0 or ktend == 0.0:
            zm = complex(0.0, 0.0)
        else:
            zm = 1.0 / (1.0 / zf + 1.0 / complex(ktend, 0.0))
        km = zm.real
        dm = zm.imag
    else:
        ktend = math.inf
        km = kfat
        dm = dfat
    out[0] = ft
    out[1] = km
    out[2] = dm
    out[3] = ffn * fiso
    out[4] = fat
    out[5] = afl * fv * fiso
    out[6] = fpe * fiso
    out[7] = lm
    out[8] = dlm
    out[9] = lat
    out[10] = dlat
    out[11] = math.atan2(sin_a, cos_a)
    out[12] = lt
    out[13] = dlt
    out[14] = ft / fiso
    out[15] = fal
    out[16] = fpe
    out[17] = fv
    out[18] = vn
    out[19] = kf
    out[20] = df
    out[21] = kfat
    out[22] = dfat
    out[23] = ktend
    out[24] = ft - fat


@njit(cache=True, _nrt=False)
def jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    """No analytic Jacobian (one state at most): the integrator uses finite differences."""
    return False


@njit(cache=True, _nrt=False)
def static_residual(lm, a, lp, c):
    """f^T − cos α (a f^L + f^PE) [f_o] at the elastic-tendon state ℓ^M with ℓ̇^M = 0 (f^V(0)
    = 1): zero at a static equilibrium."""
    cos_a, _ = pennation(lm, c[C_H], c[C_MAXPEN])
    ftn, _ = tendon_force_length((lp - lm * cos_a - c[C_LTS]) / c[C_LTS], c[C_ETOE],
                                 c[C_KLIN])  # fmt: skip
    lmn = lm / c[C_LOPT]
    fal, _ = active_force_length(lmn, c[C_KACT])
    fpe, _ = passive_force_length(lmn, c[C_KPAS], c[C_E0M])
    return ftn - cos_a * (a * fal + fpe)


def tendon_line(params: Thelen2003Parameters) -> tuple[float, float]:
    """(ε_toe, k_lin) of the set's tendon curve."""
    et = params.toe_strain
    return et, 0.67 / (params.fmax_tendon_strain - et)


def pack_constants(params: Thelen2003Parameters, tendon: str) -> np.ndarray:
    """The packed constant vector of a set, for ``tendon``."""
    c = np.zeros(N_CONSTANTS)
    c[C_FISO] = params.max_isometric_force_N
    c[C_LOPT] = params.optimal_fiber_length_m
    c[C_LTS] = params.tendon_slack_length_m
    c[C_VMAX] = params.max_contraction_velocity_lo_per_s * params.optimal_fiber_length_m
    c[C_H] = params.fiber_width_m
    c[C_MAXPEN] = params.maximum_pennation_angle_rad
    c[C_LMIN] = params.minimum_fiber_length_m
    c[C_KACT] = params.kshape_active
    c[C_KPAS] = params.kshape_passive
    c[C_E0M] = params.fmax_muscle_strain
    c[C_ETOE], c[C_KLIN] = tendon_line(params)
    c[C_AF] = params.af
    c[C_FLEN] = params.flen
    c[C_FVTH] = params.fv_linear_extrap_threshold
    c[C_ELASTIC] = 1.0 if tendon == "elastic" else 0.0
    return c


def outputs_at(params: Thelen2003Parameters, tendon: str, activation: float, state,
               path_length_m: float, path_velocity_m_per_s: float):  # fmt: skip
    """(state derivative, outputs by name) at one point (the activation used as given)."""
    c = pack_constants(params, tendon)
    y = np.zeros(2)
    x = np.asarray(state, dtype=float).reshape(-1)
    if x.size:
        y[1] = x[0]
    dy = np.zeros(2)
    out = np.empty(N_OUTPUTS)
    evaluate(y, float(activation), float(path_length_m), float(path_velocity_m_per_s), c,
             np.zeros((1, 1)), dy, out, np.empty(0), True, 1)  # fmt: skip
    return dy[1 : 1 + x.size].copy(), dict(zip(OUTPUT_NAMES, out.tolist(), strict=True))


class Thelen2003(Model):
    """Thelen 2003 (OpenSim ``Thelen2003Muscle``); elastic tendon: one state, the fibre
    length; rigid tendon: none."""

    name = MODEL_NAME
    title = "Thelen 2003"
    description = (
        "Thelen's Hill-type muscle as OpenSim 4.6's Thelen2003Muscle (Thelen 2003, J Biomech "
        "Eng 125:70)"
    )
    tendons = TENDONS
    parameter_type = Thelen2003Parameters
    parameter_file_keys = ("format_version", "model", "parameters")
    has_activation_dynamics = True
    has_analytic_jacobian = False
    output_names = OUTPUT_NAMES
    presets = PRESETS
    capabilities = CORE_CAPABILITIES | {
        "activation", "muscle_architecture", "fiber_length", "fiber_velocity", "fiber_force",
        "active_fiber_force", "force_length_curve", "force_velocity_curve",
        "architecture_scaling",
    }  # fmt: skip
    output_aliases = {"active_force_N": ("active_fiber_force_N",)}

    def state_names(self, tendon: str) -> tuple[str, ...]:
        return ("fiber_length_m",) if tendon == "elastic" else ()

    # ---- capabilities ----------------------------------------------------------------------
    def optimal_fiber_length_m(self, params) -> float:
        return float(params.optimal_fiber_length_m)

    def max_isometric_force_N(self, params) -> float:
        return float(params.max_isometric_force_N)

    def max_contraction_velocity_lo_per_s(self, params) -> float:
        return float(params.max_contraction_velocity_lo_per_s)

    def fiber_length_along_tendon_m(self, params, fiber_length_norm: float) -> tuple[float, float]:
        """Constant fibre height with OpenSim's pennation clamp: (ℓ^M cos α, cos α)."""
        lm = fiber_length_norm * params.optimal_fiber_length_m
        cos_a, _ = pennation(lm, params.fiber_width_m, params.maximum_pennation_angle_rad)
        return lm * cos_a, cos_a

    def tendon_length_m(self, params, tendon_force_norm: float, elastic: bool) -> float:
        lts = params.tendon_slack_length_m
        if not elastic:
            return lts
        return lts * (1.0 + float(tendon_strain_of_force(float(tendon_force_norm),
                                                         *tendon_line(params))))  # fmt: skip

    def isometric_fiber_force_norm(self, params, fiber_length_norm: float) -> float:
        """f^L + f^PE at a = 1 (f^V(0) = 1)."""
        fal, _ = active_force_length(fiber_length_norm, params.kshape_active)
        fpe, _ = passive_force_length(fiber_length_norm, params.kshape_passive,
                                      params.fmax_muscle_strain)  # fmt: skip
        return float(fal + fpe)

    def active_force_length_curve(self, params):
        g = float(params.kshape_active)
        return elementwise(lambda x: active_force_length(x, g)[0])

    def active_force_length_domain_norm(self, params) -> tuple[float, float]:
        """Where f^L ≥ 1 % (1 ± √(γ ln 100)), within [0.2, 1.8] ℓo: the Gaussian never
        reaches zero (with γ = 0.45 it is above 1 % from −0.44 to 2.44 ℓo), so the domain is
        bounded by the fibre-length range OpenSim's other muscles state (as degroote2016)."""
        w = math.sqrt(params.kshape_active * math.log(100.0))
        return max(1.0 - w, 0.2), min(1.0 + w, 1.8)

    def force_velocity_curve(self, params):
        """f^V(ṽ) at full activation (the velocity scaling s(1) = 1)."""
        af, fl, th = float(params.af), float(params.flen), float(params.fv_linear_extrap_threshold)
        return elementwise(lambda v: force_velocity(1.0, 1.0, v, af, fl, th)[0])

    def with_architecture(self, params, *, optimal_fiber_length_m: float,
                          max_isometric_force_N: float, tendon_slack_length_m: float,
                          pennation_angle_rad: float,
                          max_contraction_velocity_lo_per_s: float):  # fmt: skip
        return params.replace(
            optimal_fiber_length_m=float(optimal_fiber_length_m),
            max_isometric_force_N=float(max_isometric_force_N),
            tendon_slack_length_m=float(tendon_slack_length_m),
            pennation_angle_at_optimal_rad=float(pennation_angle_rad),
            max_contraction_velocity_lo_per_s=float(max_contraction_velocity_lo_per_s),
        )

    def curve_functions(self, params) -> tuple[CurveFunction, ...]:
        """The four curves (f^V at full activation)."""
        g, kpe, e0m = params.kshape_active, params.kshape_passive, params.fmax_muscle_strain
        et, kl = tendon_line(params)
        af, fl, th = params.af, params.flen, params.fv_linear_extrap_threshold
        return (
            CurveFunction("active_force_length", "ℓ^M/ℓo [1]", "f^L [1]", (0.2, 1.8),
                          lambda x: active_force_length(x, g)),
            CurveFunction("fiber_force_length", "ℓ^M/ℓo [1]", "f^PE [1]", (1.0, 1.8),
                          lambda x: passive_force_length(x, kpe, e0m)),
            CurveFunction("force_velocity", "v^M/(v_max ℓo) [1]", "f^V [1]", (-1.0, 1.0),
                          lambda v: force_velocity(1.0, 1.0, v, af, fl, th)),
            CurveFunction("tendon_force_length", "ℓ^T/ℓsT [1]", "f^T [1]",
                          (1.0, 1.0 + 2.0 * params.fmax_tendon_strain),
                          lambda x: tendon_force_length(x - 1.0, et, kl)),
        )  # fmt: skip

    def default_parameters(self, tendon: str) -> Thelen2003Parameters:
        """The cat soleus (:func:`cat_soleus_kbr1994`); OpenSim's class defaults are
        ``preset("opensim-defaults")``."""
        return cat_soleus_kbr1994().replace(tendon=tendon)

    def pack(self, params, tendon: str, **options: float) -> PackedModel:
        self.resolve_options(options)
        act = ActivationConstants(
            float(params.activation_time_constant_s),
            float(params.deactivation_time_constant_s),
            float(params.minimum_activation),
            ACTIVATION_FIRST_ORDER,
            0.0,
        )
        n = 1 if tendon == "elastic" else 0
        return PackedModel(pack_constants(params, tendon), np.zeros((1, 1)), n, act)

    def initial_state(self, params, packed, activation, path_length_m, path_velocity_m_per_s,
                      tendon):  # fmt: skip
        """The equilibrium fibre length: no force or state transient at t₀.

        Static: f^T = cos α (a f^L + f^PE). Moving: the path velocity is shared between fibre
        and tendon in proportion to their compliances (as the other muscle models do),
        iterated to a fixed point. Roots are bracketed on a grid of ℓ^M between the minimum
        fibre length and the path's and refined with Brent's method; of several, the one
        nearest ℓo is taken.

        Raises
        ------
        ModelError
            If no equilibrium exists or its residual exceeds :data:`RESIDUAL_TOLERANCE_NORM`.
        """
        lp = float(path_length_m)
        dlp = float(path_velocity_m_per_s)
        if not (math.isfinite(lp) and math.isfinite(dlp)):
            raise ModelError(f"path length {lp!r} m / velocity {dlp!r} m/s must be finite")
        if not lp > params.tendon_slack_length_m:
            raise ModelError(
                f"path length {lp!r} m is not longer than the tendon slack length "
                f"{params.tendon_slack_length_m!r} m: no Thelen 2003 equilibrium"
            )
        if tendon != "elastic":
            return np.empty(0)
        c = packed.constants
        a = min(max(float(activation), float(params.minimum_activation)), 1.0)
        lo = params.optimal_fiber_length_m
        static = abs(dlp) < math.sqrt(np.finfo(float).eps)
        l_lo = max(params.minimum_fiber_length_m * (1.0 + 1e-9), 1e-6 * lo)
        l_hi = math.hypot(lp, params.fiber_width_m)

        def solve(res) -> float:
            roots, values = grid_roots(res, np.linspace(l_lo, l_hi, _N_SCAN))
            if not roots:
                raise ModelError(
                    f"no Thelen 2003 equilibrium for activation {a:.6g}, path length "
                    f"{lp:.9g} m: the residual stays in [{np.nanmin(values):.6g}, "
                    f"{np.nanmax(values):.6g}]"
                )
            return min(roots, key=lambda x: abs(x / lo - 1.0))

        y = np.zeros(2)
        dy = np.zeros(2)
        out = np.empty(N_OUTPUTS)
        bank, cache = np.zeros((1, 1)), np.empty(0)

        def run(lm: float) -> np.ndarray:
            y[1] = lm
            evaluate(y, a, lp, dlp, c, bank, dy, out, cache, np.bool_(True), np.int64(1))
            return out

        if static:
            lm = solve(lambda x: float(static_residual(x, a, lp, c)))
            r = float(static_residual(lm, a, lp, c))
            what = f"force residual {r * params.max_isometric_force_N:.3g} N"
        else:
            lm, target = velocity_shared_state(solve, run, dlp, _O)
            r = (float(run(lm)[_O["fiber_velocity_along_tendon_m_per_s"]]) - target) / (
                params.max_contraction_velocity_lo_per_s * lo)  # fmt: skip
            what = f"velocity residual {r:.3g} v_max ℓo"
        if not abs(r) <= RESIDUAL_TOLERANCE_NORM:
            raise ModelError(
                f"Thelen 2003 initialisation {what} exceeds the tolerance "
                f"{RESIDUAL_TOLERANCE_NORM:.3g} (normalised)"
            )
        return np.array([lm])

    def operating_point(self, params, tendon: str, target_force_N: float) -> OperatingPoint:
        """The Kirsch operating point by the other muscle models' rule: the path length puts
        the fibre at ℓo under passive force alone (f^PE(1) = 0, so ℓ^P_0 = ℓo cos α_o + ℓsT);
        at the target force the tendon stretches to (f^T)⁻¹(F/f_o), the fibre takes the rest
        and a = (F/(f_o cos α) − f^PE)/f^L (0 when the passive force alone carries F).

        Raises
        ------
        ModelError
            For a target force ≤ 0, or one that needs an activation above 1.
        """
        if not (np.isfinite(target_force_N) and target_force_N > 0):
            raise ModelError(f"target_force_N = {target_force_N!r}; allowed range (0, inf) N")
        lo = params.optimal_fiber_length_m
        lts = params.tendon_slack_length_m
        h = params.fiber_width_m
        elastic = tendon == "elastic"
        lp0 = math.sqrt(lo * lo - h * h) + lts
        ftn = float(target_force_N) / params.max_isometric_force_N
        eps = float(tendon_strain_of_force(ftn, *tendon_line(params))) if elastic else 0.0
        lat1 = lp0 - (1.0 + eps) * lts
        lm1 = math.hypot(lat1, h)
        lmn = lm1 / lo
        fpe, _ = passive_force_length(lmn, params.kshape_passive, params.fmax_muscle_strain)
        fal, _ = active_force_length(lmn, params.kshape_active)
        num = ftn / (lat1 / lm1) - fpe
        if num <= 0.0:
            return OperatingPoint(lp0, 0.0)
        a = num / fal
        if not a <= 1.0:
            raise ModelError(
                f"target_force_N = {target_force_N!r}: at path length {lp0!r} m the fibre "
                f"({lmn:.4g} ℓo) needs activation {a:.4g} > 1"
            )
        return OperatingPoint(lp0, float(a))


MODEL = Thelen2003()

__all__ = [
    "MODEL",
    "OUTPUT_NAMES",
    "PRESETS",
    "Thelen2003",
    "Thelen2003Parameters",
    "active_force_length",
    "cat_soleus_kbr1994",
    "evaluate",
    "fiber_velocity_norm",
    "force_velocity",
    "jacobian",
    "opensim_defaults",
    "passive_force_length",
    "pennation",
    "preset",
    "tendon_force_length",
    "tendon_strain_of_force",
    "toe_strain",
]
