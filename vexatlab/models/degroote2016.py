"""The De Groote, Kinney, Rao & Fregly (2016) muscle, as OpenSim's ``DeGrooteFregly2016Muscle``.

A Hill-type musculotendon with closed-form (smooth, invertible) curves: an active fibre, a
passive fibre element and an optional linear fibre damper in parallel, pennated at constant
fibre height, in series with an elastic or a rigid tendon.

Equations, with their source in ``opensim-org/opensim-core`` (commit 0435b08, files
``OpenSim/Actuators/DeGrooteFregly2016Muscle.h`` / ``.cpp``, cited as ``.h``/``.cpp`` l. N);
read there, written here from the equations:

* active force-length (``.h`` l. 414-423, Gaussian-like term l. 901-907, constants b11..b43
  l. 950-961): f^L(ℓ̃) = Σ_i b1i exp(−½ (x − b2i)²/(b3i + b4i x)²) with
  x = (ℓ̃ − 1)/s + 1 and s = ``active_force_width_scale`` (slope l. 430-440, 910-918, × 1/s);
* force-velocity (``.h`` l. 449-455, constants d1..d4 l. 989-992):
  f^V(ṽ) = d1 ln(d2 ṽ + d3 + √((d2 ṽ + d3)² + 1)) + d4, ṽ = ℓ̇^M/(v_max ℓo); its inverse
  (l. 460-466) ṽ = (sinh((f^V − d4)/d1) − d3)/d2;
* passive force-length with OpenSim's offset (``.h`` l. 479-504, kPE = 4 l. 966,
  ℓ̃_min = 0.2 l. 994): f^PE(ℓ̃) = (exp(kPE (ℓ̃ − 1)/e0) − O)/(exp(kPE) − O),
  O = exp(kPE (ℓ̃_min − 1)/e0), e0 = ``passive_fiber_strain_at_one_norm_force`` (default 0.6,
  ``.cpp`` l. 78): zero at ℓ̃ = 0.2 (negative below) and 1 at ℓ̃ = 1 + e0;
* tendon force-length (``.h`` l. 529-539, inverse l. 561-565, c1 = 0.2, c2 = 1, c3 = 0.2
  l. 970-979, kT l. 891-894): f^T(ℓ̃^T) = c1 exp(kT (ℓ̃^T − c2)) − c3 with
  kT = ln((1 + c3)/c1)/(1 + e^T_0 − c2), e^T_0 = ``tendon_strain_at_one_norm_force``
  (default 0.049, ``.cpp`` l. 79), so f^T(1) = 0 and f^T(1 + e^T_0) = 1;
* fibre force (``.h`` l. 583-605): F^M = f_o (a f^L f^V + f^PE + β ṽ), β = ``fiber_damping``;
* constant-height pennation (``.cpp`` l. 286-297): h = ℓo sin α_o, ℓ^M = √(ℓ^M_AT² + h²),
  cos α = ℓ^M_AT/ℓ^M;
* elastic tendon, explicit form (``.cpp`` l. 240-262 and 314-327): the state is the normalised
  tendon force f̃^T; ℓ̃^T = (f^T)⁻¹(f̃^T), ℓ^M_AT = ℓ^P − ℓsT ℓ̃^T, the fibre velocity follows
  from the force balance a f^L f^V(ṽ) + f^PE + β ṽ = f̃^T/cos α, ℓ̇^M_AT = ℓ̇^M/cos α, and
  d f̃^T/dt = (ℓ̇^P − ℓ̇^M_AT)/ℓsT · f^T'(ℓ̃^T);
* rigid tendon (``.cpp`` l. 277-278, 328-344, 396-397): no state; ℓ^M_AT = ℓ^P − ℓsT,
  ℓ̇^M = ℓ̇^P cos α, F^T = F^M cos α.

Impedance outputs: the linearisation of the tendon force about the current state, combined as
the other models do (complex k + i·d at ω = 1 rad/s; fibre in series with the tendon). The fibre
branch is projected onto the *along-tendon* length and velocity, as OpenSim's
``calcFiberStiffnessAlongTendon`` (``.h`` l. 702-721) does: k_fAT = ∂F^M_AT/∂ℓ^M_AT =
k_f cos²α + F^M sin²α/ℓ^M and d_fAT = ∂F^M_AT/∂ℓ̇^M_AT = d_f cos²α, with
k_f = f_o (a f^L' f^V + f^PE')/ℓo and d_f = f_o (a f^L f^V' + β)/(v_max ℓo). Rigid tendon:
k_mt + i d_mt = k_fAT + i d_fAT; elastic: (1/(k_fAT + i d_fAT) + 1/k_T)⁻¹ with
k_T = f_o f^T'/ℓsT. (The Hill and VEXAT outputs differentiate the along-tendon force w.r.t.
the fibre length instead, which is cos α times smaller in the fibre branch; see
``tests/test_impedance_linearisation.py``.) The stiffness is the real part of that complex
series, not OpenSim's ``calcMuscleStiffness`` k_fAT k_T/(k_fAT + k_T), which drops the damping.
Exact at static states (a velocity times the derivative of a velocity coefficient is dropped).

Departures from OpenSim, all stated, and the named options that remove them (a set imported
from an ``.osim`` file by ``muscle from-opensim`` runs OpenSim's forms; the presets keep
vexatlab's):

* activation dynamics, ``activation_dynamics``: ``"first-order"`` (the presets) is the
  simulator's rule shared by every muscle here (Millard et al. 2013) with OpenSim's time
  constants; ``"opensim"`` is OpenSim's tanh-smoothed De Groote rule (``.cpp``
  ``computeStateVariableDerivatives``, :func:`vexatlab.models.activation.
  degroote2016_activation_derivative`) with ``activation_dynamics_smoothing``. At a constant
  excitation both rest at a = u. Either keeps the floor ``minimum_activation`` > 0, which
  OpenSim does not have (the explicit form divides by a f^L);
* fibre damping with the elastic tendon, ``fiber_velocity_solve``: OpenSim's explicit form
  inverts f^V from (f̃^T/cos α − f^PE)/(a f^L), leaving the damping force out of the balance
  (``.cpp`` l. 314-320), so with β > 0 its fibre force along the tendon differs from its tendon
  force and β does not change the tendon force at all (``"without-damping"``; the fibre damping
  output then has no β either, being what the dynamics see). ``"with-damping"`` (the presets)
  includes β ṽ in the balance (solved by a safeguarded Newton iteration; the residual is
  monotone because f^V' > 0 and β ≥ 0), as OpenSim's implicit form and the paper do. With β = 0
  (OpenSim's default) the two are identical and the closed-form inverse is used;
* the tendon, ``tendon``: the set states the tendon it is for (OpenSim's
  ``ignore_tendon_compliance``); a trial may still run the other one when asked;
* OpenSim's bounds on the state ([0, 5], ``.h`` l. 997-998) and its fibre-length domain
  [0.2, 1.8] ℓo are not enforced (OpenSim does not enforce them in forward simulation either);
* ``ignore_passive_fiber_force`` and the potential-energy outputs are not offered; a file's
  ``tendon_compliance_dynamics_mode = "implicit"`` (for direct collocation, Moco) is imported
  as the balance that mode enforces, ``"with-damping"``.

Differences between ``sympy.physics.biomechanics`` (the test oracle) and OpenSim: sympy's
``with_defaults`` constants are the paper's rounded values (b11 = 0.814, d1 = −0.318,
d4 = 0.886, tendon c = (0.2, 0.995, 0.25, 33.93669377311689)) and its passive curve is the
paper's (exp(c1 (ℓ̃ − 1)/c0) − 1)/(exp(c1) − 1), zero at ℓ̃ = 1. The tests build sympy's curves
with OpenSim's constants, and OpenSim's passive curve is sympy's renormalised to 0 at ℓ̃_min and
1 at 1 + e0: f^PE = (f_s(ℓ̃) − f_s(0.2))/(1 − f_s(0.2)).

References
----------
De Groote, F., Kinney, A. L., Rao, A. V., & Fregly, B. J. (2016). Evaluation of direct
collocation optimal control problem formulations for solving the muscle redundancy problem.
Ann. Biomed. Eng. 44(10):2922-2936.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from vexatlab.models import ModelError
from vexatlab.models.activation import ACTIVATION_DEGROOTE2016, ACTIVATION_FIRST_ORDER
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

MODEL_NAME = "degroote2016"

# ---- curve constants (DeGrooteFregly2016Muscle.h l. 950-994) --------------------------------
#: active force-length: (b1i, b2i, b3i, b4i) of the three Gaussian-like terms
B11, B21, B31, B41 = 0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465
B12, B22, B32, B42 = 0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188
B13, B23, B33, B43 = 0.1, 1.0, 0.353553390593274, 0.0
#: passive exponential shape factor and the length where the passive curve is zero [ℓo]
KPE = 4.0
MIN_NORM_FIBER_LENGTH = 0.2
#: tendon curve
C1, C2, C3 = 0.2, 1.0, 0.2
#: force-velocity
D1, D2, D3, D4 = -0.3211346127989808, -8.149, -0.374, 0.8825327733249912

# ---- packed constants ----------------------------------------------------------------------
C_FISO = 0  # f_o [N]
C_LOPT = 1  # ℓo [m]
C_LTS = 2  # ℓsT [m]
C_VMAX = 3  # v_max ℓo [m/s]
C_H = 4  # fibre height h = ℓo sin α_o [m]
C_E0 = 5  # passive strain at one normalised force
C_KT = 6  # tendon kT
C_SCALE = 7  # active force width scale
C_BETA = 8  # fibre damping (normalised)
C_ELASTIC = 9  # 1 elastic tendon, 0 rigid
C_VDAMP = 10  # 1: the elastic-tendon velocity solve includes the damping; 0: OpenSim's explicit
N_CONSTANTS = 11

#: Tendon models, fibre-velocity solves and activation rules a parameter set can name.
TENDONS = ("elastic", "rigid")
#: "with-damping": a f^L f^V(ṽ) + f^PE + β ṽ = f̃^T/cos α (the paper, OpenSim's implicit form);
#: "without-damping": a f^L f^V(ṽ) + f^PE = f̃^T/cos α (OpenSim's explicit form).
FIBER_VELOCITY_SOLVES = ("with-damping", "without-damping")
#: "first-order": the simulator's rule shared by every muscle (Millard et al. 2013);
#: "opensim": OpenSim's DeGrooteFregly2016Muscle rule (tanh-smoothed, both time constants).
ACTIVATION_RULES = ("first-order", "opensim")

OUTPUT_NAMES = (
    "tendon_force_N",
    "musculotendon_stiffness_N_per_m",
    "musculotendon_damping_Ns_per_m",
    "fiber_force_N",
    "fiber_force_along_tendon_N",
    "active_fiber_force_N",
    "passive_fiber_elastic_force_N",
    "passive_fiber_damping_force_N",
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

#: Force-balance tolerance of the initial state [f_o] (the other muscle models' 1e-8).
RESIDUAL_TOLERANCE_NORM = 1e-8
_N_SCAN = 600

# ---- parameter schema ----------------------------------------------------------------------

#: (field, lower bound, lower bound open, upper bound, upper bound open) of every number.
_RANGES: tuple[tuple[str, float, bool, float, bool], ...] = (
    ("max_isometric_force_N", 0.0, True, math.inf, True),
    ("optimal_fiber_length_m", 0.0, True, math.inf, True),
    ("tendon_slack_length_m", 0.0, True, math.inf, True),
    ("pennation_angle_at_optimal_rad", 0.0, False, 0.5 * math.pi, True),
    ("max_contraction_velocity_lo_per_s", 0.0, True, math.inf, True),
    ("tendon_strain_at_one_norm_force", 0.0, True, math.inf, True),
    ("passive_fiber_strain_at_one_norm_force", 0.0, True, math.inf, True),
    ("active_force_width_scale", 1.0, False, math.inf, True),
    ("fiber_damping", 0.0, False, math.inf, True),
    ("activation_time_constant_s", 0.0, True, math.inf, True),
    ("deactivation_time_constant_s", 0.0, True, math.inf, True),
    # the explicit elastic-tendon form divides by a f^L: the activation stays above a floor
    ("minimum_activation", 0.0, True, 1.0, True),
    ("activation_dynamics_smoothing", 0.0, True, math.inf, True),
)
#: Keys a parameter file may omit (added after the format's first files), with their defaults.
_LATER_KEYS = {
    "tendon": "elastic",
    "fiber_velocity_solve": "with-damping",
    "activation_dynamics": "first-order",
    "activation_dynamics_smoothing": 0.1,
}


@dataclass(frozen=True)
class DeGroote2016Parameters(FlatParameterFile):
    """Parameters of the De Groote-Fregly 2016 muscle (SI units; OpenSim property names).

    The defaults are OpenSim's class defaults (``Muscle.cpp`` l. 150-154,
    ``DeGrooteFregly2016Muscle.cpp`` l. 71-83), the ``opensim-defaults`` preset.

    Attributes
    ----------
    name : str
        Human-readable name of the set.
    max_isometric_force_N : float
        f_o > 0, maximum isometric force [N].
    optimal_fiber_length_m : float
        ℓo > 0, optimal fibre length [m].
    tendon_slack_length_m : float
        ℓsT > 0, tendon slack length [m].
    pennation_angle_at_optimal_rad : float
        α_o in [0, π/2), pennation angle at ℓo [rad].
    max_contraction_velocity_lo_per_s : float
        v_max > 0, maximum contraction velocity [ℓo/s].
    tendon_strain_at_one_norm_force : float
        e^T_0 > 0, tendon strain at f^T = 1 [1] (OpenSim default 0.049).
    passive_fiber_strain_at_one_norm_force : float
        e0 > 0, fibre strain at f^PE = 1 [1] (OpenSim default 0.6).
    active_force_width_scale : float
        s ≥ 1, widens the active force-length curve about ℓ̃ = 1 [1].
    fiber_damping : float
        β ≥ 0, normalised fibre damping: the damping force is β ṽ f_o [1] (default 0).
    activation_time_constant_s, deactivation_time_constant_s : float
        > 0, time constants of the activation dynamics [s].
    minimum_activation : float
        In (0, 1), the floor of the activation [1].
    tendon : {"elastic", "rigid"}
        The tendon the set is for (OpenSim's ``ignore_tendon_compliance`` true: rigid).
    fiber_velocity_solve : {"with-damping", "without-damping"}
        Elastic tendon: whether the fibre-velocity solve includes the damping β ṽ
        (:data:`FIBER_VELOCITY_SOLVES`; OpenSim's explicit form leaves it out).
    activation_dynamics : {"first-order", "opensim"}
        :data:`ACTIVATION_RULES`: the simulator's first-order rule, or OpenSim's De Groote rule.
    activation_dynamics_smoothing : float
        > 0, the tanh steepness b of OpenSim's rule (OpenSim's default 0.1) [1].

    A file written before the last four keys existed loads with their defaults (elastic,
    with-damping, first-order, 0.1): the muscle it described then.
    """

    MODEL_NAME: ClassVar[str] = MODEL_NAME
    REQUIRE_ALL_KEYS: ClassVar[bool] = True

    name: str = "OpenSim DeGrooteFregly2016Muscle defaults"
    max_isometric_force_N: float = 1000.0
    optimal_fiber_length_m: float = 0.1
    tendon_slack_length_m: float = 0.2
    pennation_angle_at_optimal_rad: float = 0.0
    max_contraction_velocity_lo_per_s: float = 10.0
    tendon_strain_at_one_norm_force: float = 0.049
    passive_fiber_strain_at_one_norm_force: float = 0.6
    active_force_width_scale: float = 1.0
    fiber_damping: float = 0.0
    activation_time_constant_s: float = 0.015
    deactivation_time_constant_s: float = 0.060
    minimum_activation: float = 0.01
    tendon: str = "elastic"
    fiber_velocity_solve: str = "with-damping"
    activation_dynamics: str = "first-order"
    activation_dynamics_smoothing: float = 0.1

    def __post_init__(self) -> None:
        self.check_ranges(_RANGES)
        for key, allowed in (("tendon", TENDONS), ("fiber_velocity_solve", FIBER_VELOCITY_SOLVES),
                             ("activation_dynamics", ACTIVATION_RULES)):  # fmt: skip
            if getattr(self, key) not in allowed:
                raise ValueError(
                    f"DeGroote2016Parameters.{key} = {getattr(self, key)!r}; allowed "
                    f"{', '.join(allowed)}"
                )

    @classmethod
    def from_dict(cls, data, source: str = "parameters"):
        """As :meth:`FlatParameterFile.from_dict`; a file without the keys added with the
        tendon and the OpenSim forms (``_LATER_KEYS``) takes their defaults."""
        table = data.get("parameters") if isinstance(data, dict) else None
        if isinstance(table, dict):
            data = {**data, "parameters": {**_LATER_KEYS, **table}}
        return super().from_dict(data, source)

    @property
    def tendon_stiffness_parameter(self) -> float:
        """kT = ln((1 + c3)/c1)/(1 + e^T_0 − c2) (``.h`` l. 891-894) [1]."""
        return math.log((1.0 + C3) / C1) / (1.0 + self.tendon_strain_at_one_norm_force - C2)

    @property
    def fiber_width_m(self) -> float:
        """h = ℓo sin α_o, the constant fibre height [m]."""
        return self.optimal_fiber_length_m * math.sin(self.pennation_angle_at_optimal_rad)


# ---- presets -------------------------------------------------------------------------------


def opensim_defaults() -> DeGroote2016Parameters:
    """OpenSim's defaults for a ``DeGrooteFregly2016Muscle`` (the schema's defaults)."""
    return DeGroote2016Parameters()


def cat_soleus_kbr1994() -> DeGroote2016Parameters:
    """The cat soleus of the Kirsch study, on De Groote-Fregly curves.

    The architecture is the one every other cat soleus model here uses,
    :data:`vexatlab.presets.CAT_SOLEUS_ARCHITECTURE` (the reference implementation's
    ``defaultFelineSoleus``, Millard, Franklin & Herzog 2023; spec model.md §1.2 and
    ``tests/fixtures/opensim/README.md``): f_o = 21.498134256437858 N, ℓo = 0.027/0.63 m,
    α_o = 7° = 0.12217304763960307 rad, v_max = 4.65 ℓo/s, ℓsT = 0.027 (0.027/0.63)/0.038 m and
    the tendon strain at one normalised force e^T_0 = 1.375/30 = 0.0458333 (spec model.md
    §2 f^T). The activation time constants are those of the cat soleus presets
    (``vexatlab.presets``: τ_a = 0.113 s, τ_d = 0.142 s).

    Notes
    -----
    The curves are De Groote-Fregly's (not the cat's Bézier curves); the passive strain e0 = 0.6,
    the width scale 1 and the fibre damping 0 are OpenSim's defaults (there is no cat-specific
    value of these), the activation floor 0.01 is Millard2012EquilibriumMuscle's default.
    """
    from vexatlab.presets import CAT_SOLEUS_ARCHITECTURE as arch

    return DeGroote2016Parameters(
        name="cat soleus De Groote-Fregly 2016 (defaultFelineSoleus architecture)",
        max_isometric_force_N=arch.max_isometric_force_N,
        optimal_fiber_length_m=arch.optimal_fiber_length_m,
        tendon_slack_length_m=arch.tendon_slack_length_m,
        pennation_angle_at_optimal_rad=arch.pennation_angle_rad,
        max_contraction_velocity_lo_per_s=arch.max_contraction_velocity_lo_per_s,
        tendon_strain_at_one_norm_force=arch.tendon_strain_at_one_norm_force,
        passive_fiber_strain_at_one_norm_force=0.6,
        active_force_width_scale=1.0,
        fiber_damping=0.0,
        activation_time_constant_s=0.113,
        deactivation_time_constant_s=0.142,
        minimum_activation=0.01,
    )


#: Preset names -> factories (the model's default set is the cat soleus, which the Kirsch study
#: runs).
PRESETS = {
    "cat-soleus-kbr1994": cat_soleus_kbr1994,
    "opensim-defaults": opensim_defaults,
}


def preset(name: str) -> DeGroote2016Parameters:
    """A De Groote-Fregly preset by name (see :data:`PRESETS`)."""
    return named_preset(PRESETS, name)


# ---- curves (compiled; callable from Python) ------------------------------------------------


@njit(cache=True, _nrt=False)
def _gaussian_like(x, b1, b2, b3, b4):
    """(b1 exp(−½ (x − b2)²/(b3 + b4 x)²), its x-derivative)."""
    den = b3 + b4 * x
    d = x - b2
    f = b1 * math.exp(-0.5 * d * d / (den * den))
    return f, f * (-d) * (b3 + b2 * b4) / (den * den * den)


@njit(cache=True, _nrt=False)
def active_force_length(norm_fiber_length, width_scale):
    """(f^L, df^L/dℓ̃) at the normalised fibre length ℓ̃ [ℓo] (width scale s ≥ 1)."""
    x = (norm_fiber_length - 1.0) / width_scale + 1.0
    f1, g1 = _gaussian_like(x, B11, B21, B31, B41)
    f2, g2 = _gaussian_like(x, B12, B22, B32, B42)
    f3, g3 = _gaussian_like(x, B13, B23, B33, B43)
    return f1 + f2 + f3, (g1 + g2 + g3) / width_scale


@njit(cache=True, _nrt=False)
def force_velocity(norm_fiber_velocity):
    """(f^V, df^V/dṽ) at the normalised fibre velocity ṽ [v_max ℓo] (lengthening > 0)."""
    t = D2 * norm_fiber_velocity + D3
    r = math.sqrt(t * t + 1.0)
    return D1 * math.log(t + r) + D4, D1 * D2 / r


@njit(cache=True, _nrt=False)
def force_velocity_inverse(force_velocity_multiplier):
    """ṽ [v_max ℓo] with f^V(ṽ) = the given multiplier."""
    return (math.sinh((force_velocity_multiplier - D4) / D1) - D3) / D2


@njit(cache=True, _nrt=False)
def passive_force_length(norm_fiber_length, strain_at_one):
    """(f^PE, df^PE/dℓ̃) at ℓ̃ [ℓo], OpenSim's offset form (zero at ℓ̃ = 0.2)."""
    offset = math.exp(KPE * (MIN_NORM_FIBER_LENGTH - 1.0) / strain_at_one)
    den = math.exp(KPE) - offset
    e = math.exp(KPE * (norm_fiber_length - 1.0) / strain_at_one)
    return (e - offset) / den, KPE * e / (strain_at_one * den)


@njit(cache=True, _nrt=False)
def tendon_force_length(norm_tendon_length, kt):
    """(f^T, df^T/dℓ̃^T) at the normalised tendon length ℓ̃^T [ℓsT]."""
    e = C1 * math.exp(kt * (norm_tendon_length - C2))
    return e - C3, kt * e


@njit(cache=True, _nrt=False)
def tendon_force_length_inverse(norm_tendon_force, kt):
    """ℓ̃^T [ℓsT] carrying the normalised tendon force (NaN at or below −c3)."""
    arg = (norm_tendon_force + C3) / C1
    if not arg > 0.0:
        return math.nan
    return math.log(arg) / kt + C2


@njit(cache=True, _nrt=False)
def solve_velocity(afl, target, beta):
    """ṽ solving a f^L f^V(ṽ) + β ṽ = target (normalised forces), and f^V, f^V' there.

    β = 0: the closed-form inverse. β > 0: Newton on the monotone residual, safeguarded by a
    bracket that is widened until it holds the root; |residual| ≤ 1e-13 at return.
    """
    if beta == 0.0:
        if not afl > 0.0:
            return math.nan, math.nan, math.nan
        v = force_velocity_inverse(target / afl)
        fv, dfv = force_velocity(v)
        return v, fv, dfv
    # start from the undamped root when there is active force, else from the damper alone
    v = force_velocity_inverse(target / afl) if afl > 0.0 else target / beta
    if not math.isfinite(v):
        v = 0.0
    lo, hi = -1.0, 1.0
    for _ in range(200):
        fv, _d = force_velocity(lo)
        if afl * fv + beta * lo - target <= 0.0:
            break
        lo *= 2.0
    for _ in range(200):
        fv, _d = force_velocity(hi)
        if afl * fv + beta * hi - target >= 0.0:
            break
        hi *= 2.0
    if not lo < v < hi:
        v = 0.5 * (lo + hi)
    fv, dfv = force_velocity(v)
    for _ in range(100):
        r = afl * fv + beta * v - target
        if r > 0.0:
            hi = v
        else:
            lo = v
        if abs(r) <= 1e-13 * max(1.0, abs(target)):
            break
        step = r / (afl * dfv + beta)
        vn = v - step
        if not lo < vn < hi:
            vn = 0.5 * (lo + hi)
        if vn == v:
            break
        v = vn
        fv, dfv = force_velocity(v)
    return v, fv, dfv


# ---- kernels -------------------------------------------------------------------------------


@njit(cache=True, _nrt=False)
def evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off):
    """The model's ``evaluate`` kernel (elastic tendon: state y[off] = f̃^T)."""
    fiso = c[C_FISO]
    lo = c[C_LOPT]
    lts = c[C_LTS]
    vmax = c[C_VMAX]
    h = c[C_H]
    beta = c[C_BETA]
    # the damping the elastic-tendon velocity solve sees (0: OpenSim's explicit form)
    beta_solve = beta if c[C_VDAMP] > 0.5 else 0.0
    kt = c[C_KT]
    elastic = c[C_ELASTIC] > 0.5
    if elastic:
        ftn = y[off]
        ltn = tendon_force_length_inverse(ftn, kt)
    else:
        ftn = 0.0
        ltn = 1.0
    lt = lts * ltn
    lat = lp - lt
    lm = math.sqrt(lat * lat + h * h)
    cos_a = lat / lm
    sin_a = h / lm
    lmn = lm / lo
    fal, dfal = active_force_length(lmn, c[C_SCALE])
    fpe, dfpe = passive_force_length(lmn, c[C_E0])
    afl = a * fal
    if elastic:
        vn, fv, dfv = solve_velocity(afl, ftn / cos_a - fpe, beta_solve)
        dlm = vn * vmax
        dlat = dlm / cos_a
        dlt = dlp - dlat
        _, kt_n = tendon_force_length(ltn, kt)
        dy[off] = dlt / lts * kt_n
    else:
        dlat = dlp
        dlm = dlp * cos_a
        vn = dlm / vmax
        fv, dfv = force_velocity(vn)
        dlt = 0.0
        kt_n = math.inf
    if not want_outputs:
        return
    ffn = afl * fv + fpe + beta * vn
    fat = ffn * fiso * cos_a
    ft = ftn * fiso if elastic else fat
    kf = fiso * (a * dfal * fv + dfpe) / lo
    # the damping the dynamics see: without β when the velocity solve leaves it out
    df = fiso * (afl * dfv + (beta_solve if elastic else beta)) / vmax
    # along-tendon projection: ∂(F cos α)/∂ℓ_AT with dℓ^M/dℓ_AT = cos α, dα/dℓ^M = −tan α/ℓ^M
    kfat = kf * cos_a * cos_a + ffn * fiso * sin_a * sin_a / lm
    dfat = df * cos_a * cos_a
    if elastic:
        ktend = fiso * kt_n / lts
        zf = complex(kfat, dfat)
        if abs(zf) == 0.0:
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
    out[7] = beta * vn * fiso
    out[8] = lm
    out[9] = dlm
    out[10] = lat
    out[11] = dlat
    out[12] = math.atan2(sin_a, cos_a)
    out[13] = lt
    out[14] = dlt
    out[15] = ft / fiso
    out[16] = fal
    out[17] = fpe
    out[18] = fv
    out[19] = vn
    out[20] = kf
    out[21] = df
    out[22] = kfat
    out[23] = dfat
    out[24] = ktend
    out[25] = ft - fat


@njit(cache=True, _nrt=False)
def jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    """No analytic Jacobian (one state at most): the integrator uses finite differences."""
    return False


@njit(cache=True, _nrt=False)
def static_residual(ftn, a, lp, c):
    """f̃^T − cos α (a f^L f^V(0) + f^PE) [f_o] at the elastic-tendon state f̃^T, ℓ̇ = 0: zero
    at a static equilibrium, where ṽ and so d f̃^T/dt vanish."""
    ltn = tendon_force_length_inverse(ftn, c[C_KT])
    lat = lp - c[C_LTS] * ltn
    lm = math.sqrt(lat * lat + c[C_H] * c[C_H])
    lmn = lm / c[C_LOPT]
    fal, _ = active_force_length(lmn, c[C_SCALE])
    fpe, _ = passive_force_length(lmn, c[C_E0])
    fv0, _ = force_velocity(0.0)
    return ftn - lat / lm * (a * fal * fv0 + fpe)


# ---- the model -----------------------------------------------------------------------------


def pack_constants(params: DeGroote2016Parameters, tendon: str) -> np.ndarray:
    """The packed constants of a parameter set (layout ``C_*`` of this module)."""
    c = np.zeros(N_CONSTANTS)
    c[C_FISO] = params.max_isometric_force_N
    c[C_LOPT] = params.optimal_fiber_length_m
    c[C_LTS] = params.tendon_slack_length_m
    c[C_VMAX] = params.max_contraction_velocity_lo_per_s * params.optimal_fiber_length_m
    c[C_H] = params.fiber_width_m
    c[C_E0] = params.passive_fiber_strain_at_one_norm_force
    c[C_KT] = params.tendon_stiffness_parameter
    c[C_SCALE] = params.active_force_width_scale
    c[C_BETA] = params.fiber_damping
    c[C_ELASTIC] = 1.0 if tendon == "elastic" else 0.0
    c[C_VDAMP] = 1.0 if params.fiber_velocity_solve == "with-damping" else 0.0
    return c


def outputs_at(params: DeGroote2016Parameters, tendon: str, activation: float, state,
               path_length_m: float, path_velocity_m_per_s: float):  # fmt: skip
    """(state derivative, outputs by name) at one point (a convenience for tests and tools;
    the activation is used as given)."""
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


class DeGroote2016(Model):
    """De Groote-Fregly 2016 (OpenSim ``DeGrooteFregly2016Muscle``); elastic tendon: one state,
    the normalised tendon force; rigid tendon: none."""

    name = MODEL_NAME
    title = "De Groote 2016"
    description = (
        "De Groote-Fregly Hill-type muscle with closed-form curves, as OpenSim's "
        "DeGrooteFregly2016Muscle (De Groote, Kinney, Rao & Fregly 2016, Ann Biomed Eng "
        "44:2922)"
    )
    tendons = ("elastic", "rigid")
    parameter_type = DeGroote2016Parameters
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
        return ("normalized_tendon_force",) if tendon == "elastic" else ()

    # ---- capabilities ----------------------------------------------------------------------
    def optimal_fiber_length_m(self, params) -> float:
        return float(params.optimal_fiber_length_m)

    def max_isometric_force_N(self, params) -> float:
        return float(params.max_isometric_force_N)

    def max_contraction_velocity_lo_per_s(self, params) -> float:
        return float(params.max_contraction_velocity_lo_per_s)

    def fiber_length_along_tendon_m(self, params, fiber_length_norm: float) -> tuple[float, float]:
        """Constant fibre height h = ℓo sin α_o: (√(ℓ^M² − h²), cos α)."""
        lm = fiber_length_norm * params.optimal_fiber_length_m
        lat = math.sqrt(max(lm * lm - params.fiber_width_m**2, 0.0))
        return lat, (lat / lm if lm > 0 else 1.0)

    def tendon_length_m(self, params, tendon_force_norm: float, elastic: bool) -> float:
        lts = params.tendon_slack_length_m
        if not elastic or tendon_force_norm <= 0.0:
            return lts
        ltn = float(tendon_force_length_inverse(float(tendon_force_norm),
                                                params.tendon_stiffness_parameter))  # fmt: skip
        return lts * max(1.0, ltn)

    def isometric_fiber_force_norm(self, params, fiber_length_norm: float) -> float:
        """a f^L f^V(0) + f^PE at a = 1."""
        fal, _ = active_force_length(fiber_length_norm, params.active_force_width_scale)
        fpe, _ = passive_force_length(fiber_length_norm,
                                      params.passive_fiber_strain_at_one_norm_force)  # fmt: skip
        fv0, _ = force_velocity(0.0)
        return float(fal * fv0 + fpe)

    def active_force_length_curve(self, params):
        s = float(params.active_force_width_scale)
        return elementwise(lambda x: active_force_length(x, s)[0])

    def active_force_length_domain_norm(self, params) -> tuple[float, float]:
        """OpenSim's fibre-length domain [0.2, 1.8] ℓo, narrowed to where f^L ≥ 1 %."""
        x = np.linspace(MIN_NORM_FIBER_LENGTH, 1.8, 1601)
        on = x[self.active_force_length_curve(params)(x) >= 0.01]
        return float(on[0]), float(on[-1])

    def force_velocity_curve(self, params):
        return elementwise(lambda v: force_velocity(v)[0])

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
        """The four closed-form curves, over OpenSim's fibre-length domain [0.2, 1.8] ℓo,
        v/v_max in [−1, 1] and the tendon from slack to twice its strain at f_o."""
        s = float(params.active_force_width_scale)
        e0 = float(params.passive_fiber_strain_at_one_norm_force)
        kt = float(params.tendon_stiffness_parameter)
        et = float(params.tendon_strain_at_one_norm_force)
        return (
            CurveFunction("active_force_length", "ℓ^M/ℓo [1]", "f^L [1]",
                          (MIN_NORM_FIBER_LENGTH, 1.8), lambda x: active_force_length(x, s)),
            CurveFunction("fiber_force_length", "ℓ^M/ℓo [1]", "f^PE [1]",
                          (MIN_NORM_FIBER_LENGTH, 1.8), lambda x: passive_force_length(x, e0)),
            CurveFunction("force_velocity", "v^M/(v_max ℓo) [1]", "f^V [1]", (-1.0, 1.0),
                          force_velocity),
            CurveFunction("tendon_force_length", "ℓ^T/ℓsT [1]", "f^T [1]",
                          (1.0, 1.0 + 2.0 * et), lambda x: tendon_force_length(x, kt)),
        )  # fmt: skip

    def default_parameters(self, tendon: str) -> DeGroote2016Parameters:
        """The cat soleus (:func:`cat_soleus_kbr1994`), the muscle of the Kirsch study;
        OpenSim's class defaults are ``preset("opensim-defaults")``."""
        return cat_soleus_kbr1994().replace(tendon=tendon)

    def pack(self, params, tendon: str, **options: float) -> PackedModel:
        self.resolve_options(options)
        opensim = params.activation_dynamics == "opensim"
        act = ActivationConstants(
            float(params.activation_time_constant_s),
            float(params.deactivation_time_constant_s),
            float(params.minimum_activation),
            ACTIVATION_DEGROOTE2016 if opensim else ACTIVATION_FIRST_ORDER,
            float(params.activation_dynamics_smoothing),
        )
        n = 1 if tendon == "elastic" else 0
        return PackedModel(pack_constants(params, tendon), np.zeros((1, 1)), n, act)

    def initial_state(self, params, packed, activation, path_length_m, path_velocity_m_per_s,
                      tendon):  # fmt: skip
        """The equilibrium normalised tendon force: no force or state transient at t₀.

        Static (|ℓ̇^P| < √eps): f̃^T = cos α (a f^L f^V(0) + f^PE), so ṽ = 0 and d f̃^T/dt = 0.
        Moving: the path velocity is shared between fibre and tendon in proportion to their
        compliances, ℓ̇^M_AT = ℓ̇^P k_T/(k_T + k_fAT), iterated to a fixed point (as the other
        muscle models' initialisers do). Roots are bracketed on a grid of f̃^T in (−c3, 5] and
        refined with Brent's method; of several, the one whose fibre is nearest ℓo is taken.
        The rigid tendon has no state (its fibre must lie along the tendon, ℓ^P > ℓsT).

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
                f"{params.tendon_slack_length_m!r} m: no De Groote 2016 equilibrium"
            )
        if tendon != "elastic":
            return np.empty(0)
        c = packed.constants
        a = min(max(float(activation), float(params.minimum_activation)), 1.0)
        lo = params.optimal_fiber_length_m
        kt = params.tendon_stiffness_parameter
        static = abs(dlp) < math.sqrt(np.finfo(float).eps)
        # f̃^T above −c3 (the inverse tendon curve's domain) and below the path's whole length
        f_lo = -C3 + 1e-12
        f_hi = min(5.0, float(tendon_force_length(lp / params.tendon_slack_length_m, kt)[0]))

        def fiber_norm(ftn: float) -> float:
            ltn = float(tendon_force_length_inverse(ftn, kt))
            lat = lp - params.tendon_slack_length_m * ltn
            return math.hypot(lat, params.fiber_width_m) / lo

        def solve(res) -> float:
            roots, values = grid_roots(res, np.linspace(f_lo, f_hi, _N_SCAN))
            if not roots:
                raise ModelError(
                    f"no De Groote 2016 equilibrium for activation {a:.6g}, path length "
                    f"{lp:.9g} m: the residual stays in [{np.nanmin(values):.6g}, "
                    f"{np.nanmax(values):.6g}]"
                )
            return min(roots, key=lambda x: abs(fiber_norm(x) - 1.0))

        y = np.zeros(2)
        dy = np.zeros(2)
        out = np.empty(N_OUTPUTS)
        bank, cache = np.zeros((1, 1)), np.empty(0)

        def run(ftn: float) -> np.ndarray:
            y[1] = ftn
            evaluate(y, a, lp, dlp, c, bank, dy, out, cache, np.bool_(True), np.int64(1))
            return out

        if static:
            ftn = solve(lambda x: float(static_residual(x, a, lp, c)))
            r = float(static_residual(ftn, a, lp, c))
            what = f"force residual {r * params.max_isometric_force_N:.3g} N"
        else:
            ftn, target = velocity_shared_state(solve, run, dlp, _O)
            # the velocity mismatch on the fibre's velocity scale v_max ℓo
            r = (float(run(ftn)[_O["fiber_velocity_along_tendon_m_per_s"]]) - target) / (
                params.max_contraction_velocity_lo_per_s * lo)  # fmt: skip
            what = f"velocity residual {r:.3g} v_max ℓo"
        if not abs(r) <= RESIDUAL_TOLERANCE_NORM:
            raise ModelError(
                f"De Groote 2016 initialisation {what} exceeds the tolerance "
                f"{RESIDUAL_TOLERANCE_NORM:.3g} (normalised)"
            )
        return np.array([ftn])

    def operating_point(self, params, tendon: str, target_force_N: float) -> OperatingPoint:
        """The Kirsch operating point, by the rule the other muscle models follow (spec
        kirsch1994 §2.2, :func:`vexatlab.models.muscles.passive_operating_point_m` and
        :func:`~vexatlab.models.muscles.static_excitation`): the path length puts the fibre at
        ℓo under passive force alone, ℓ^P_0 = ℓo cos α_o + ℓsT (f^T)⁻¹(f^PE(1) cos α_o) (rigid:
        ℓsT); at the target force the tendon stretches to (f^T)⁻¹(F/f_o), the fibre takes the
        rest of ℓ^P_0 and the excitation is a = (F/(f_o cos α) − f^PE(ℓ̃))/(f^L(ℓ̃) f^V(0)) (0
        when the passive force alone carries F). The static force is exactly
        f_o (a f^L f^V(0) + f^PE) cos α, so the hold realises the target (above the floor).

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
        kt = params.tendon_stiffness_parameter
        e0 = params.passive_fiber_strain_at_one_norm_force
        elastic = tendon == "elastic"
        lat0 = math.sqrt(lo * lo - h * h)
        cos0 = lat0 / lo
        fpe1, _ = passive_force_length(1.0, e0)
        ltn0 = float(tendon_force_length_inverse(fpe1 * cos0, kt)) if elastic else 1.0
        lp0 = lat0 + ltn0 * lts
        ftn = float(target_force_N) / params.max_isometric_force_N
        ltn1 = float(tendon_force_length_inverse(ftn, kt)) if elastic else 1.0
        lat1 = lp0 - ltn1 * lts
        lm1 = math.hypot(lat1, h)
        lmn = lm1 / lo
        fpe, _ = passive_force_length(lmn, e0)
        fal, _ = active_force_length(lmn, params.active_force_width_scale)
        fv0, _ = force_velocity(0.0)
        num = ftn / (lat1 / lm1) - fpe
        if num <= 0.0:
            return OperatingPoint(lp0, 0.0)
        a = num / (fal * fv0)
        if not a <= 1.0:
            raise ModelError(
                f"target_force_N = {target_force_N!r}: at path length {lp0!r} m the fibre "
                f"({lmn:.4g} ℓo) needs activation {a:.4g} > 1"
            )
        return OperatingPoint(lp0, float(a))


MODEL = DeGroote2016()

__all__ = [
    "MODEL",
    "OUTPUT_NAMES",
    "PRESETS",
    "DeGroote2016",
    "DeGroote2016Parameters",
    "active_force_length",
    "cat_soleus_kbr1994",
    "evaluate",
    "force_velocity",
    "force_velocity_inverse",
    "jacobian",
    "opensim_defaults",
    "passive_force_length",
    "preset",
    "tendon_force_length",
    "tendon_force_length_inverse",
]
