"""The extended Hill-type muscle model (EHTM) of Haeufle, Günther, Bayer & Schmitt (2014).

Four elements between the path ends (paper Fig. 1): the contractile element (CE) and the
parallel elastic element (PEE) side by side, in series with the serial elastic element (SEE)
and, beside it, the serial damping element (SDE). The one state is the CE length ℓ_CE; its
velocity follows in closed form from the force equilibrium

    F_SEE + F_SDE = F_CE + F_PEE,

which is quadratic in ℓ̇_CE once the Hill hyperbola of the CE is inserted (paper Eqs. 1-9).
The tendon force is F_MTC = F_SEE + F_SDE.

Equations, with their source in the authors' supplementary code, repository
``daniel-haeufle/macroscopic-muscle-model`` at commit 60230b1 (the version published with the
paper), file ``ElectronicSupplementaryMaterial/mtc_model_matlab.m``:

* CE isometric force-length (l. 52-56): F_isom = exp(−|(ℓ_CE/ℓ_opt − 1)/ΔW|^ν), with ΔW, ν
  of the descending branch for ℓ_CE ≥ ℓ_opt and of the ascending branch below;
* PEE (l. 59-63): F_PEE = K_PEE (ℓ_CE − ℓ_PEE0)^ν_PEE above its rest length ℓ_PEE0, else 0,
  with K_PEE = F_PEE F_max / (ℓ_opt (ΔW_des + 1 − L_PEE0))^ν_PEE
  (``muscle_param_mus01.m`` l. 100);
* SEE (l. 65-73): 0 below ℓ_SEE0, K_SEE,nl (ℓ_SEE − ℓ_SEE0)^ν_SEE up to
  ℓ_SEE,nll = (1 + ΔU_SEE,nll) ℓ_SEE0, then ΔF_SEE0 + K_SEE,l (ℓ_SEE − ℓ_SEE,nll), with
  ν_SEE = ΔU_SEE,nll/ΔU_SEE,l, K_SEE,nl = ΔF_SEE0/(ΔU_SEE,nll ℓ_SEE0)^ν_SEE and
  K_SEE,l = ΔF_SEE0/(ΔU_SEE,l ℓ_SEE0) (``muscle_param_mus01.m`` l. 117-120);
* concentric Hill constants (l. 76-83): A_rel = A_rel0 L_A (1 + 3q)/4 with L_A = 1 below
  ℓ_opt and F_isom above; B_rel = B_rel0 (3 + 4q)/7;
* the quadratic (l. 87-101): D0 = ℓ_opt B_rel d_SE,max (R_SE + (1 − R_SE)(q F_isom +
  F_PEE/F_max)), C2 = d_SE,max (R_SE − (A_rel − F_PEE/F_max)(1 − R_SE)),
  C1 = −C2 ℓ̇_MTC − D0 − F_SEE + F_PEE − F_max A_rel,
  C0 = D0 ℓ̇_MTC + ℓ_opt B_rel (F_SEE − F_PEE − F_max q F_isom), and
  ℓ̇_CE = (−C1 − √(C1² − 4 C2 C0))/(2 C2) (0 if the discriminant is negative);
* eccentric branch (l. 104-128): if that ℓ̇_CE > 0, B_rel ← q F_isom (1 − F_e)/(q F_isom +
  A_rel) B_rel/S_e, A_rel ← −F_e q F_isom, the same coefficients, and the "+" root;
* CE force (l. 131): F_CE = F_max ((q F_isom + A_rel)/(1 − ℓ̇_CE/(ℓ_opt B_rel)) − A_rel);
* SDE (l. 134): F_SDE = d_SE,max ((1 − R_SE)(F_CE + F_PEE)/F_max + R_SE)(ℓ̇_MTC − ℓ̇_CE), with
  d_SE,max = D_SE F_max A_rel0/(ℓ_opt B_rel0) (``muscle_param_mus01.m`` l. 107).

The LS-DYNA implementation (``chriskbach/Extended-Hill-type-Muscle-Model-for-LS-DYNA``, commit
654e1a2, ``sourcecode/dyn21_for_publication.f``, subroutines ``hill_model`` l. 499-605 and
``calc_damping`` l. 754-772) has the same equations.

Departures, all at the level of arithmetic or outside any state reached in practice:

* the two roots of the quadratic are computed in the cancellation-free form
  (q = −(C1 + sign(C1)√D)/2, roots q/C2 and C0/q) and the one the paper's formula names is
  taken; algebraically identical, it stays accurate where C2 is small;
* ℓ_SEE = ℓ_MTC − ℓ_CE (the MATLAB code takes |ℓ_MTC − ℓ_CE|, l. 65, which differs only for
  a CE longer than the whole path; the LS-DYNA code has no abs);
* the LS-DYNA code's numerical restrictions (ℓ̇_CE = 0 below 0.01 ℓ_opt, a rigid-CE rule above
  1.99 ℓ_opt) are not in the paper's code and are left out.

Activation: the simulator's first-order activation dynamics (Millard et al. 2013, the ones
VEXAT and Hill use; :mod:`vexatlab.models.activation`) drive y[0] = a, and the model's activity
is q = a. With a constant excitation u the activation is at rest at a = u, so q = u: the Kirsch
protocol and the Octave oracle see the activity directly. Neither Hatze's dynamics (the
authors' Simulink model) nor the Zajac dynamics of the benchmark's LS-DYNA card are modelled;
the time constants only matter for changing excitations.

Tendon: elastic only (the SEE is the tendon). A rigid variant would remove the SEE and with it
the SDE, which is defined relative to it; that is no longer the EHTM, so none is offered.

References
----------
Haeufle, D. F. B., Günther, M., Bayer, A., & Schmitt, S. (2014). Hill-type muscle model with
serial damping and eccentric force-velocity relation. J. Biomech. 47(6):1531-1536.
Kleinbach, C., Martynenko, O., Promies, J., Haeufle, D. F. B., Fehr, J., & Schmitt, S. (2017).
Biomed. Eng. Online 16:109 (the LS-DYNA implementation, umat41).
Millard, M., Stutzig, N., Fehr, J., & Siebert, T. (2024). A benchmark of muscle models to length
changes great and small. bioRxiv 2024.07.26.605117 (the cat soleus EHTM cards).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from vexatlab.models import ModelError
from vexatlab.models.contract import (
    CORE_CAPABILITIES,
    ActivationConstants,
    CurveFunction,
    FlatParameterFile,
    Model,
    OperatingPoint,
    PackedModel,
    brent_root,
    elementwise,
    named_preset,
)

# ---- packed constants ----------------------------------------------------------------------
C_FMAX = 0  # F_max [N]
C_LOPT = 1  # ℓ_opt [m]
C_DWDES = 2  # ΔW_des
C_NUDES = 3  # ν_CE,des
C_DWASC = 4  # ΔW_asc
C_NUASC = 5  # ν_CE,asc
C_AREL0 = 6  # A_rel0
C_BREL0 = 7  # B_rel0 [1/s]
C_SECC = 8  # S_e
C_FECC = 9  # F_e
C_LPEE0 = 10  # ℓ_PEE0 [m]
C_KPEE = 11  # K_PEE [N/m^ν_PEE]
C_NUPEE = 12  # ν_PEE
C_LSEE0 = 13  # ℓ_SEE0 [m]
C_LSEENLL = 14  # ℓ_SEE,nll [m]
C_NUSEE = 15  # ν_SEE
C_KSEENL = 16  # K_SEE,nl [N/m^ν_SEE]
C_KSEEL = 17  # K_SEE,l [N/m]
C_DFSEE0 = 18  # ΔF_SEE0 [N]
C_DSEMAX = 19  # d_SE,max [N s/m]
C_RSE = 20  # R_SE
N_CONSTANTS = 21

OUTPUT_NAMES = (
    "tendon_force_N",
    "musculotendon_stiffness_N_per_m",
    "musculotendon_damping_Ns_per_m",
    "see_force_N",
    "sde_force_N",
    "ce_force_N",
    "pee_force_N",
    "isometric_force_length_multiplier",
    "ce_length_m",
    "ce_velocity_m_per_s",
    "see_length_m",
    "ce_stiffness_N_per_m",
    "ce_damping_Ns_per_m",
    "pee_stiffness_N_per_m",
    "see_stiffness_N_per_m",
    "sde_damping_Ns_per_m",
    "equilibrium_residual_N",
)
N_OUTPUTS = len(OUTPUT_NAMES)

MODEL_NAME = "ehtm"

#: Force-balance tolerance of the initial state [F_max] (the muscle models' 1e-8).
RESIDUAL_TOLERANCE_NORM = 1e-8
#: Relative step of the central difference for the CE stiffness output [ℓ_opt].
_FD_STEP_NORM = 1e-6
#: CE speed below which the linearisation takes the CE at rest [ℓ_opt B_rel,0]
_REST_VELOCITY_NORM = 1e-12
_N_SCAN = 800


# ---- parameter schema ----------------------------------------------------------------------

#: (field, lower bound, lower bound open, upper bound, upper bound open) of every number.
_RANGES: tuple[tuple[str, float, bool, float, bool], ...] = (
    ("max_isometric_force_N", 0.0, True, math.inf, True),
    ("optimal_ce_length_m", 0.0, True, math.inf, True),
    ("descending_width_norm", 0.0, True, math.inf, True),
    ("descending_exponent", 0.0, True, math.inf, True),
    ("ascending_width_norm", 0.0, True, math.inf, True),
    ("ascending_exponent", 0.0, True, math.inf, True),
    ("hill_a_rel0", 0.0, True, math.inf, True),
    ("hill_b_rel0_per_s", 0.0, True, math.inf, True),
    ("eccentric_slope_factor", 0.0, True, math.inf, True),
    # F_e = 1 makes the eccentric B_rel zero (a division by zero in F_CE)
    ("eccentric_force_factor", 1.0, True, math.inf, True),
    ("pee_rest_length_norm", 0.0, True, math.inf, True),
    ("pee_exponent", 0.0, True, math.inf, True),
    ("pee_force_norm", 0.0, False, math.inf, True),
    ("see_rest_length_m", 0.0, True, math.inf, True),
    ("see_nonlinear_strain", 0.0, True, math.inf, True),
    ("see_linear_strain", 0.0, True, math.inf, True),
    ("see_transition_force_N", 0.0, True, math.inf, True),
    # without serial damping the quadratic degenerates (C2 = D0 = 0): not this model
    ("sde_damping_factor", 0.0, True, math.inf, True),
    ("sde_min_damping_norm", 0.0, False, 1.0, False),
    ("activation_time_constant_s", 0.0, True, math.inf, True),
    ("deactivation_time_constant_s", 0.0, True, math.inf, True),
    # q = 0 makes the eccentric B_rel zero, so the activity stays above a positive floor
    ("minimum_activation", 0.0, True, 1.0, True),
)


@dataclass(frozen=True)
class EhtmParameters(FlatParameterFile):
    """Parameters of the EHTM (SI units; symbols of Haeufle et al. 2014 in brackets).

    The defaults are the ``haeufle2014-mus01`` preset (:func:`haeufle2014_mus01`).

    Attributes
    ----------
    name : str
        Human-readable name of the set.
    max_isometric_force_N : float
        [F_max] > 0, maximum isometric CE force [N].
    optimal_ce_length_m : float
        [ℓ_CE,opt] > 0, optimal CE length [m].
    descending_width_norm, ascending_width_norm : float
        [ΔW_limb,des], [ΔW_limb,asc] > 0, widths of the force-length bell on its descending
        and ascending branch [ℓ_opt].
    descending_exponent, ascending_exponent : float
        [ν_CE,limb,des], [ν_CE,limb,asc] > 0, exponents of the two branches.
    hill_a_rel0 : float
        [A_rel,0] > 0, maximum of the normalised Hill constant A_rel.
    hill_b_rel0_per_s : float
        [B_rel,0] > 0, maximum of the Hill constant B_rel [1/s].
    eccentric_slope_factor : float
        [S_eccentric] > 0, ratio of the eccentric to the concentric F(v) slope at ℓ̇_CE = 0.
    eccentric_force_factor : float
        [F_eccentric] > 1, eccentric force asymptote [q F_isom F_max].
    pee_rest_length_norm : float
        [L_PEE,0] in (0, 1 + ΔW_des), PEE rest length [ℓ_opt].
    pee_exponent : float
        [ν_PEE] > 0, exponent of the PEE force.
    pee_force_norm : float
        [F_PEE] ≥ 0, PEE force at ℓ_CE = (1 + ΔW_des) ℓ_opt [F_max].
    see_rest_length_m : float
        [ℓ_SEE,0] > 0, SEE rest (slack) length [m].
    see_nonlinear_strain : float
        [ΔU_SEE,nll] > 0, SEE strain at the nonlinear-linear transition [ℓ_SEE,0].
    see_linear_strain : float
        [ΔU_SEE,l] > 0, additional strain of the linear part that adds ΔF_SEE,0 [ℓ_SEE,0].
    see_transition_force_N : float
        [ΔF_SEE,0] > 0, SEE force at the transition and force increase of the linear part [N].
    sde_damping_factor : float
        [D_SE] > 0, scales d_SE,max = D_SE F_max A_rel,0/(ℓ_opt B_rel,0).
    sde_min_damping_norm : float
        [R_SE] in [0, 1], SDE damping at zero force [d_SE,max].
    activation_time_constant_s, deactivation_time_constant_s : float
        > 0, time constants of the simulator's first-order activation dynamics [s].
    minimum_activation : float
        In (0, 1), the floor of the activation (activity q) [1].
    """

    MODEL_NAME: ClassVar[str] = MODEL_NAME


    name: str = "haeufle2014-mus01"
    max_isometric_force_N: float = 1420.0
    optimal_ce_length_m: float = 0.092
    descending_width_norm: float = 0.35
    descending_exponent: float = 1.5
    ascending_width_norm: float = 0.35
    ascending_exponent: float = 3.0
    hill_a_rel0: float = 0.25
    hill_b_rel0_per_s: float = 2.25
    eccentric_slope_factor: float = 2.0
    eccentric_force_factor: float = 1.5
    pee_rest_length_norm: float = 0.9
    pee_exponent: float = 2.5
    pee_force_norm: float = 2.0
    see_rest_length_m: float = 0.172
    see_nonlinear_strain: float = 0.0425
    see_linear_strain: float = 0.017
    see_transition_force_N: float = 568.0
    sde_damping_factor: float = 0.3
    sde_min_damping_norm: float = 0.01
    activation_time_constant_s: float = 0.025
    deactivation_time_constant_s: float = 0.05
    minimum_activation: float = 1e-4

    def __post_init__(self) -> None:
        self.check_ranges(_RANGES)
        # K_PEE divides by ℓ_opt (ΔW_des + 1 − L_PEE0): the PEE must be slack at the far end
        # of the descending limb's width, where its force is defined
        top = 1.0 + self.descending_width_norm
        if not self.pee_rest_length_norm < top:
            raise ValueError(
                f"EhtmParameters.pee_rest_length_norm = {self.pee_rest_length_norm!r} is outside "
                f"the allowed range (0.0, 1 + descending_width_norm = {top!r})"
            )

    # ---- derived constants (muscle_param_mus01.m l. 97-120) ---------------------------------
    @property
    def pee_rest_length_m(self) -> float:
        """ℓ_PEE,0 = L_PEE,0 ℓ_opt [m]."""
        return self.pee_rest_length_norm * self.optimal_ce_length_m

    @property
    def pee_stiffness_factor(self) -> float:
        """K_PEE = F_PEE F_max / (ℓ_opt (ΔW_des + 1 − L_PEE,0))^ν_PEE [N/m^ν_PEE]."""
        span = self.optimal_ce_length_m * (
            self.descending_width_norm + 1.0 - self.pee_rest_length_norm
        )
        return self.pee_force_norm * self.max_isometric_force_N / span**self.pee_exponent

    @property
    def sde_max_damping_Ns_per_m(self) -> float:
        """d_SE,max = D_SE F_max A_rel,0 / (ℓ_opt B_rel,0) [N·s/m]."""
        return (
            self.sde_damping_factor * self.max_isometric_force_N * self.hill_a_rel0
            / (self.optimal_ce_length_m * self.hill_b_rel0_per_s)
        )  # fmt: skip

    def see_constants(self) -> tuple[float, float, float, float]:
        """(ℓ_SEE,nll [m], ν_SEE, K_SEE,nl [N/m^ν_SEE], K_SEE,l [N/m])."""
        l0 = self.see_rest_length_m
        nll = (1.0 + self.see_nonlinear_strain) * l0
        nu = self.see_nonlinear_strain / self.see_linear_strain
        k_nl = self.see_transition_force_N / (self.see_nonlinear_strain * l0) ** nu
        k_l = self.see_transition_force_N / (self.see_linear_strain * l0)
        return nll, nu, k_nl, k_l

    # ---- TOML ----------------------------------------------------------------------------

# ---- presets -------------------------------------------------------------------------------


def haeufle2014_mus01() -> EhtmParameters:
    """The example muscle of the paper's supplementary code (a human extensor).

    Repository ``daniel-haeufle/macroscopic-muscle-model`` at commit 60230b1,
    ``ElectronicSupplementaryMaterial/muscle_param_mus01.m``: F_max l. 81, ℓ_CE,opt l. 82,
    ΔW_des/ΔW_asc l. 83-84, ν_des/ν_asc l. 85-86, A_rel,0/B_rel,0 l. 87-88, S_e/F_e l. 90-91,
    L_PEE,0 l. 96, ν_PEE l. 98, F_PEE l. 99, D_SE/R_SE l. 105-106, ℓ_SEE,0 l. 112,
    ΔU_SEE,nll/ΔU_SEE,l l. 113-114, ΔF_SEE,0 l. 115.

    Notes
    -----
    The file has no activation parameters (the authors' Simulink model uses Hatze's
    dynamics). The first-order time constants and the activity floor here are those of the
    benchmark's cat soleus card (:func:`cat_soleus_kbr1994`: τ_q = 0.025 s, τ_q/β_q = 0.05 s,
    q0 = 1e-4), so that a changing excitation has a finite rise time; at constant excitation,
    the only case the oracle comparisons use, they play no part.
    """
    return EhtmParameters()


def cat_soleus_kbr1994() -> EhtmParameters:
    """The cat soleus EHTM of the benchmark (Millard, Stutzig, Fehr & Siebert 2024).

    Repository ``mjhmilla/SingleMuscleSimulationsLSDYNA``, branch ``journal2024`` (commit
    977ff2a; the files are not on ``master``):

    * ``MPP_R931/common/catsoleusKBR1994Umat41.k`` l. 17, 19, 21: the card maps F_max =
      &fceOptAT, ℓ_CE,opt = &lceOptAT, ℓ_SEE,0 = &ltSlk and the curve parameters to the
      ``*PARAMETER`` values below, and sets D_SE = 0.3, R_SE = 0.01 (l. 21); l. 15: activity
      floor q0 = 1.0E-4, Zajac time constant τ_q = 0.025 s, β_q = 0.5;
    * ``MPP_R931/common/catsoleusHL2002Umat41Parameters.k``: fceOptAT l. 7, lceOptAT l. 6,
      ltSlk l. 11, dFSEE0 l. 13, dUSEEnll l. 14, duSEEl l. 15, LPEE0 l. 17, FPEE l. 18,
      nuPEE l. 19, dWasc l. 20, nuCEasc l. 21, dWdes l. 22, nuCEdes l. 23, Arel l. 24,
      Brel l. 25, Secc l. 26, Fecc l. 27.

    Notes
    -----
    * The along-tendon values (fceOptAT, lceOptAT) are used, as the card does: the umat41 has
      no pennation.
    * The card's Zajac activation (ActOpt = 1) is not modelled; the simulator's first-order
      dynamics get τ_act = τ_q = 0.025 s and τ_deact = τ_q/β_q = 0.05 s (the Zajac rise and
      fall rates at low activity) and the floor q0. At constant excitation the activity here is
      the excitation; in the benchmark the Zajac steady state maps STIM to a different q.
    * The card's FMTUlim and FSDElim (l. 15, 21, both 1.0) belong to a later umat41 (EHTM 4.0)
      than the published equations and are not modelled.
    * The benchmark holds its Kirsch trials at lp0K1994 = 0.0837985 m
      (``catsoleusHL2002Umat41Parameters.k`` l. 32: CE at ℓ_opt under 5 N,
      ``fitting/calcKBR1994StartingPathLength.m`` l. 44-75); :meth:`Ehtm.operating_point`
      uses this library's Kirsch rule instead (CE at ℓ_opt under passive force).
    """
    return EhtmParameters(
        name="cat soleus EHTM (benchmark catsoleusKBR1994Umat41)",
        max_isometric_force_N=21.476803,
        optimal_ce_length_m=0.0485957,
        descending_width_norm=0.5852982,
        descending_exponent=1.1680074,
        ascending_width_norm=0.5428657,
        ascending_exponent=2.0901000,
        hill_a_rel0=0.1527178,
        hill_b_rel0_per_s=0.4178035,
        eccentric_slope_factor=20.103283,
        eccentric_force_factor=1.3194354,
        pee_rest_length_norm=0.9984100,
        pee_exponent=1.3604554,
        pee_force_norm=2.0724931,
        see_rest_length_m=0.0345285,
        see_nonlinear_strain=0.0258751,
        see_linear_strain=0.0133751,
        see_transition_force_N=8.6176138,
        sde_damping_factor=0.3,
        sde_min_damping_norm=0.01,
        activation_time_constant_s=0.025,
        deactivation_time_constant_s=0.05,
        minimum_activation=1e-4,
    )


#: Preset names -> factories (the default set of the model is the cat soleus, which the
#: Kirsch study runs).
PRESETS = {
    "cat-soleus-kbr1994": cat_soleus_kbr1994,
    "haeufle2014-mus01": haeufle2014_mus01,
}


def preset(name: str) -> EhtmParameters:
    """An EHTM preset by name (see :data:`PRESETS`)."""
    return named_preset(PRESETS, name)


# ---- compiled kernels ----------------------------------------------------------------------


@njit(cache=True, _nrt=False)
def isometric_force(lce, c):
    """F_isom(ℓ_CE): the asymmetric exponential bell (mtc_model_matlab.m l. 52-56)."""
    x = lce / c[C_LOPT] - 1.0
    if lce >= c[C_LOPT]:
        return math.exp(-(abs(x / c[C_DWDES]) ** c[C_NUDES]))
    return math.exp(-(abs(x / c[C_DWASC]) ** c[C_NUASC]))


@njit(cache=True, _nrt=False)
def pee_force(lce, c):
    """(F_PEE [N], dF_PEE/dℓ_CE [N/m]) (mtc_model_matlab.m l. 59-63)."""
    d = lce - c[C_LPEE0]
    if d >= 0.0:
        nu = c[C_NUPEE]
        f = c[C_KPEE] * d**nu
        k = c[C_KPEE] * nu * d ** (nu - 1.0) if d > 0.0 else (0.0 if nu > 1.0 else math.inf)
        return f, k
    return 0.0, 0.0


@njit(cache=True, _nrt=False)
def see_force(lsee, c):
    """(F_SEE [N], dF_SEE/dℓ_SEE [N/m]) (mtc_model_matlab.m l. 65-73)."""
    l0 = c[C_LSEE0]
    if l0 < lsee < c[C_LSEENLL]:
        nu = c[C_NUSEE]
        d = lsee - l0
        return c[C_KSEENL] * d**nu, c[C_KSEENL] * nu * d ** (nu - 1.0)
    if lsee >= c[C_LSEENLL]:
        return c[C_DFSEE0] + c[C_KSEEL] * (lsee - c[C_LSEENLL]), c[C_KSEEL]
    return 0.0, 0.0


@njit(cache=True, _nrt=False)
def _concentric_hill(lce, q, fisom, c):
    """Concentric (A_rel, B_rel [1/s]) (mtc_model_matlab.m l. 76-83)."""
    la = 1.0 if lce < c[C_LOPT] else fisom
    return c[C_AREL0] * la * 0.25 * (1.0 + 3.0 * q), c[C_BREL0] * (3.0 + 4.0 * q) / 7.0


@njit(cache=True, _nrt=False)
def _eccentric_hill(q, fisom, arel, brel, c):
    """Eccentric (A_rel, B_rel [1/s]) from the concentric ones (mtc_model_matlab.m l. 106-107)."""
    qf = q * fisom
    b = qf * (1.0 - c[C_FECC]) / (qf + arel) * brel / c[C_SECC]
    return -c[C_FECC] * qf, b


@njit(cache=True, _nrt=False)
def _ce_root(q, fisom, fpee, fsee, dlp, arel, brel, plus, c):
    """The CE velocity root of the force-equilibrium quadratic (mtc_model_matlab.m l. 87-101,
    110-124): the "−" root (concentric) or the "+" root (eccentric); 0 for a negative
    discriminant, as the paper's code does."""
    fmax = c[C_FMAX]
    lopt = c[C_LOPT]
    dse = c[C_DSEMAX]
    rse = c[C_RSE]
    d0 = lopt * brel * dse * (rse + (1.0 - rse) * (q * fisom + fpee / fmax))
    c2 = dse * (rse - (arel - fpee / fmax) * (1.0 - rse))
    c1 = -c2 * dlp - d0 - fsee + fpee - fmax * arel
    c0 = d0 * dlp + lopt * brel * (fsee - fpee - fmax * q * fisom)
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        return 0.0
    s = math.sqrt(disc)
    # cancellation-free roots: with h = −(C1 + sign(C1) √D)/2 they are h/C2 and C0/h; which
    # of the two is the paper's (−C1 ∓ √D)/(2 C2) depends on the sign of C1
    if c1 >= 0.0:
        h = -0.5 * (c1 + s)
        if h == 0.0:
            return 0.0
        return c0 / h if plus else h / c2
    h = 0.5 * (s - c1)
    return h / c2 if plus else c0 / h


@njit(cache=True, _nrt=False)
def ce_velocity(lce, q, lp, dlp, c):
    """(ℓ̇_CE [m/s], F_isom, F_PEE [N], k_PEE [N/m], F_SEE [N], k_SEE [N/m], A_rel, B_rel [1/s])
    at CE length ℓ_CE [m], activity q, path length ℓ_MTC [m] and velocity ℓ̇_MTC [m/s]; A_rel,
    B_rel are those of the branch the velocity lies on."""
    fisom = isometric_force(lce, c)
    fpee, kpee = pee_force(lce, c)
    fsee, ksee = see_force(lp - lce, c)
    arel, brel = _concentric_hill(lce, q, fisom, c)
    v = _ce_root(q, fisom, fpee, fsee, dlp, arel, brel, False, c)
    if v > 0.0:
        arel, brel = _eccentric_hill(q, fisom, arel, brel, c)
        v = _ce_root(q, fisom, fpee, fsee, dlp, arel, brel, True, c)
    return v, fisom, fpee, kpee, fsee, ksee, arel, brel


@njit(cache=True, _nrt=False)
def _ce_force(q, fisom, arel, brel, v, c):
    """F_CE [N] on the Hill hyperbola (mtc_model_matlab.m l. 131)."""
    return c[C_FMAX] * ((q * fisom + arel) / (1.0 - v / (c[C_LOPT] * brel)) - arel)


@njit(cache=True, _nrt=False)
def _ce_force_at(lce, q, v, c):
    """F_CE [N] at ℓ_CE and a fixed CE velocity v, on the branch of v's sign."""
    fisom = isometric_force(lce, c)
    arel, brel = _concentric_hill(lce, q, fisom, c)
    if v > 0.0:
        arel, brel = _eccentric_hill(q, fisom, arel, brel, c)
    return _ce_force(q, fisom, arel, brel, v, c)


@njit(cache=True, _nrt=False)
def static_residual(lce, q, lp, c):
    """F_SEE − F_max q F_isom − F_PEE [N] at ℓ̇ = 0 (init_muscle_force_equilib.m): zero at a
    static equilibrium, where the quadratic's C0 and so ℓ̇_CE vanish."""
    fsee, _ = see_force(lp - lce, c)
    fpee, _ = pee_force(lce, c)
    return fsee - c[C_FMAX] * q * isometric_force(lce, c) - fpee


@njit(cache=True, _nrt=False)
def evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off):
    """The model's ``evaluate`` kernel: ℓ̇_CE from the force equilibrium; the activity q is
    the clamped activation ``a``."""
    lce = y[off]
    q = a
    v, fisom, fpee, kpee, fsee, ksee, arel, brel = ce_velocity(lce, q, lp, dlp, c)
    dy[off] = v
    if not want_outputs:
        return
    fmax = c[C_FMAX]
    lopt = c[C_LOPT]
    fce = _ce_force(q, fisom, arel, brel, v, c)
    d_sde = c[C_DSEMAX] * ((1.0 - c[C_RSE]) * (fce + fpee) / fmax + c[C_RSE])
    fsde = d_sde * (dlp - v)
    # linearised element impedances about this state. A CE velocity at round-off level (a
    # hold) counts as 0, where the paper's code takes the concentric branch: the hold's
    # damping must not flip by the factor S_e with the sign of round-off
    v_lin = v if abs(v) > _REST_VELOCITY_NORM * lopt * c[C_BREL0] else 0.0
    # the CE stiffness at fixed velocity by a central difference (A_rel, B_rel depend on
    # F_isom on the eccentric and descending branches; a difference is simpler than their
    # chain rule and accurate to ~1e-10)
    h = _FD_STEP_NORM * lopt
    kce = (_ce_force_at(lce + h, q, v_lin, c) - _ce_force_at(lce - h, q, v_lin, c)) / (2.0 * h)
    arel_l, brel_l = _concentric_hill(lce, q, fisom, c)
    if v_lin > 0.0:
        arel_l, brel_l = _eccentric_hill(q, fisom, arel_l, brel_l, c)
    den = 1.0 - v_lin / (lopt * brel_l)
    dce = fmax * (q * fisom + arel_l) / (lopt * brel_l) / (den * den)
    # the musculotendon impedance as VEXAT and Hill report it (complex k + i d, the
    # reference's convention): CE ∥ PEE in series with SEE ∥ SDE
    z_fiber = complex(kce + kpee, dce)
    z_tendon = complex(ksee, d_sde)
    if abs(z_fiber) == 0.0 or abs(z_tendon) == 0.0:
        zm = complex(0.0, 0.0)
    else:
        zm = 1.0 / (1.0 / z_fiber + 1.0 / z_tendon)
    out[0] = fsee + fsde
    out[1] = zm.real
    out[2] = zm.imag
    out[3] = fsee
    out[4] = fsde
    out[5] = fce
    out[6] = fpee
    out[7] = fisom
    out[8] = lce
    out[9] = v
    out[10] = lp - lce
    out[11] = kce
    out[12] = dce
    out[13] = kpee
    out[14] = ksee
    out[15] = d_sde
    out[16] = fsee + fsde - fce - fpee


@njit(cache=True, _nrt=False)
def jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    """No analytic Jacobian (one state; the branch switch at ℓ̇_CE = 0 makes the vector field
    non-smooth there): the integrator uses finite differences."""
    return False


# ---- the model -----------------------------------------------------------------------------


def pack_constants(params: EhtmParameters) -> np.ndarray:
    """The packed constants of a parameter set (layout ``C_*`` of this module)."""
    c = np.zeros(N_CONSTANTS)
    c[C_FMAX] = params.max_isometric_force_N
    c[C_LOPT] = params.optimal_ce_length_m
    c[C_DWDES] = params.descending_width_norm
    c[C_NUDES] = params.descending_exponent
    c[C_DWASC] = params.ascending_width_norm
    c[C_NUASC] = params.ascending_exponent
    c[C_AREL0] = params.hill_a_rel0
    c[C_BREL0] = params.hill_b_rel0_per_s
    c[C_SECC] = params.eccentric_slope_factor
    c[C_FECC] = params.eccentric_force_factor
    c[C_LPEE0] = params.pee_rest_length_m
    c[C_KPEE] = params.pee_stiffness_factor
    c[C_NUPEE] = params.pee_exponent
    c[C_LSEE0] = params.see_rest_length_m
    nll, nu, k_nl, k_l = params.see_constants()
    c[C_LSEENLL] = nll
    c[C_NUSEE] = nu
    c[C_KSEENL] = k_nl
    c[C_KSEEL] = k_l
    c[C_DFSEE0] = params.see_transition_force_N
    c[C_DSEMAX] = params.sde_max_damping_Ns_per_m
    c[C_RSE] = params.sde_min_damping_norm
    return c


def see_length_m(params: EhtmParameters, force_N: float) -> float:
    """The inverse SEE force-length relation: ℓ_SEE [m] carrying ``force_N`` (ℓ_SEE,0 for a
    force ≤ 0)."""
    nll, nu, k_nl, k_l = params.see_constants()
    f = float(force_N)
    if f <= 0.0:
        return params.see_rest_length_m
    if f < params.see_transition_force_N:
        return params.see_rest_length_m + (f / k_nl) ** (1.0 / nu)
    return nll + (f - params.see_transition_force_N) / k_l


class Ehtm(Model):
    """The EHTM of Haeufle et al. (2014): CE, PEE, SEE and SDE; one state, ℓ_CE."""

    name = MODEL_NAME
    title = "EHTM"
    description = (
        "extended Hill-type model with serial damping and eccentric force-velocity relation "
        "(Haeufle, Günther, Bayer & Schmitt 2014, J Biomech 47:1531)"
    )
    tendons = ("elastic",)
    parameter_type = EhtmParameters
    parameter_file_keys = ("format_version", "model", "parameters")
    has_activation_dynamics = True
    has_analytic_jacobian = False
    output_names = OUTPUT_NAMES
    presets = PRESETS
    capabilities = CORE_CAPABILITIES | {
        "activation", "muscle_architecture", "fiber_length", "fiber_velocity", "fiber_force",
        "active_fiber_force", "force_length_curve", "force_velocity_curve",
    }  # fmt: skip
    #: the fibre of the experiments is the CE with the PEE beside it (no pennation)
    output_aliases = {
        "fiber_length_m": ("ce_length_m",),
        "fiber_velocity_m_per_s": ("ce_velocity_m_per_s",),
        "fiber_force_N": ("ce_force_N", "pee_force_N"),
        "active_force_N": ("ce_force_N",),
    }

    def state_names(self, tendon: str) -> tuple[str, ...]:
        return ("ce_length_m",)

    # ---- capabilities: the CE is the fibre (ℓ_CE,opt, F_max; no pennation), the SEE the tendon
    def optimal_fiber_length_m(self, params) -> float:
        return float(params.optimal_ce_length_m)

    def max_isometric_force_N(self, params) -> float:
        return float(params.max_isometric_force_N)

    def max_contraction_velocity_lo_per_s(self, params) -> float:
        """v_max = B_rel,0/A_rel,0 [ℓ_CE,opt/s]: the concentric hyperbola's zero at q = 1."""
        return float(params.hill_b_rel0_per_s / params.hill_a_rel0)

    def fiber_length_along_tendon_m(self, params, fiber_length_norm: float) -> tuple[float, float]:
        return float(fiber_length_norm * params.optimal_ce_length_m), 1.0

    def tendon_length_m(self, params, tendon_force_norm: float, elastic: bool) -> float:
        """The SEE length at the force (:func:`see_length_m`); ℓ_SEE,0 if not ``elastic``."""
        if not elastic:
            return float(params.see_rest_length_m)
        return see_length_m(params, tendon_force_norm * params.max_isometric_force_N)

    def isometric_fiber_force_norm(self, params, fiber_length_norm: float) -> float:
        """F_isom + F_PEE/F_max at q = 1."""
        c = pack_constants(params)
        lce = fiber_length_norm * params.optimal_ce_length_m
        return float(isometric_force(lce, c) + pee_force(lce, c)[0] / params.max_isometric_force_N)

    def active_force_length_curve(self, params):
        """F_isom(ℓ_CE/ℓ_CE,opt)."""
        c = pack_constants(params)
        lopt = params.optimal_ce_length_m
        return elementwise(lambda x: float(isometric_force(x * lopt, c)))

    def active_force_length_domain_norm(self, params) -> tuple[float, float]:
        """F_isom never vanishes: the lengths where it falls to 1 % of F_max, within the range
        of :meth:`curve_functions` (0.4-1.6 ℓ_CE,opt)."""
        ln100 = math.log(100.0)
        lo = 1.0 - params.ascending_width_norm * ln100 ** (1.0 / params.ascending_exponent)
        hi = 1.0 + params.descending_width_norm * ln100 ** (1.0 / params.descending_exponent)
        return max(lo, 0.4), min(hi, 1.6)

    def force_velocity_curve(self, params):
        """F_CE/F_max at ℓ_CE,opt and q = 1 against v_CE/v_max (:meth:`curve_functions`)."""
        fv = next(f for f in self.curve_functions(params) if f.name == "force_velocity")
        return elementwise(lambda v: fv.evaluate(float(v))[0])

    def curve_functions(self, params) -> tuple[CurveFunction, ...]:
        """The CE's isometric force-length F_isom, the PEE and SEE forces and the CE's
        force-velocity relation at ℓ_opt and full activity, normalised by F_max, ℓ_CE,opt,
        ℓ_SEE,0 and v_max = ℓ_CE,opt B_rel,0/A_rel,0 (the concentric hyperbola's zero). Slopes
        are analytic (the paper's equations differentiated)."""
        c = pack_constants(params)
        fmax, lopt, lsee0 = c[C_FMAX], c[C_LOPT], c[C_LSEE0]
        arel0, brel0 = c[C_AREL0], c[C_BREL0]
        vmax = lopt * brel0 / arel0  # m/s: F_CE = 0 on the concentric branch at q = 1

        def active(x: float) -> tuple[float, float]:
            f = isometric_force(x * lopt, c)
            u = x - 1.0
            width, nu = (c[C_DWDES], c[C_NUDES]) if u >= 0.0 else (c[C_DWASC], c[C_NUASC])
            r = abs(u / width)
            slope = 0.0 if u == 0.0 else -f * nu * r ** (nu - 1.0) * math.copysign(1.0, u) / width
            return f, slope

        def passive(x: float) -> tuple[float, float]:
            f, k = pee_force(x * lopt, c)
            return f / fmax, k * lopt / fmax

        def tendon_curve(x: float) -> tuple[float, float]:
            f, k = see_force(x * lsee0, c)
            return f / fmax, k * lsee0 / fmax

        def velocity(x: float) -> tuple[float, float]:
            v = x * vmax
            arel, brel = _concentric_hill(lopt, 1.0, 1.0, c)
            if v > 0.0:
                arel, brel = _eccentric_hill(1.0, 1.0, arel, brel, c)
            den = 1.0 - v / (lopt * brel)
            value = (1.0 + arel) / den - arel
            slope = (1.0 + arel) / (lopt * brel * den * den) * vmax
            return value, slope

        see_end = float(c[C_LSEENLL]) / lsee0
        return (
            CurveFunction("active_force_length", "ℓ_CE/ℓ_CE,opt [1]", "F_isom [1]",
                          (0.4, 1.6), active),
            CurveFunction("fiber_force_length", "ℓ_CE/ℓ_CE,opt [1]", "F_PEE/F_max [1]",
                          (float(c[C_LPEE0]) / lopt, 1.6), passive),
            CurveFunction("force_velocity", "v_CE/v_max [1]", "F_CE/F_max at ℓ_opt, q = 1 [1]",
                          (-1.0, 1.0), velocity),
            CurveFunction("tendon_force_length", "ℓ_SEE/ℓ_SEE,0 [1]", "F_SEE/F_max [1]",
                          (1.0, 1.0 + 2.0 * (see_end - 1.0)), tendon_curve),
        )  # fmt: skip

    def default_parameters(self, tendon: str) -> EhtmParameters:
        """The benchmark's cat soleus (:func:`cat_soleus_kbr1994`), the muscle of the Kirsch
        study; the paper's own example is ``preset("haeufle2014-mus01")``."""
        return cat_soleus_kbr1994()

    def pack(self, params, tendon: str, **options: float) -> PackedModel:
        self.resolve_options(options)
        act = ActivationConstants(
            float(params.activation_time_constant_s),
            float(params.deactivation_time_constant_s),
            float(params.minimum_activation),
        )
        return PackedModel(pack_constants(params), np.zeros((1, 1)), 1, act)

    def initial_state(self, params, packed, activation, path_length_m, path_velocity_m_per_s,
                      tendon):  # fmt: skip
        """The equilibrium CE length: no force or velocity transient at t₀.

        Static (|ℓ̇^P| < √eps): F_SEE = F_max q F_isom + F_PEE (the paper's
        ``init_muscle_force_equilib.m``), so ℓ̇_CE = 0. Moving: the path velocity is shared
        between CE and SEE in proportion to their compliances, ℓ̇_CE = ℓ̇^P k_SEE/(k_SEE +
        k_CE + k_PEE) (as the muscle models' initialisers do), iterated to a fixed point. The
        roots of the residual are bracketed on a grid of ℓ_CE and refined with Brent's method;
        of several, the one nearest ℓ_opt is taken.

        Raises
        ------
        ModelError
            If no equilibrium exists or its residual exceeds :data:`RESIDUAL_TOLERANCE_NORM`.
        """
        c = packed.constants
        q = min(max(float(activation), float(params.minimum_activation)), 1.0)
        lp = float(path_length_m)
        dlp = float(path_velocity_m_per_s)
        if not (math.isfinite(lp) and math.isfinite(dlp)):
            raise ModelError(f"path length {lp!r} m / velocity {dlp!r} m/s must be finite")
        lopt = params.optimal_ce_length_m
        fmax = params.max_isometric_force_N
        static = abs(dlp) < math.sqrt(np.finfo(float).eps)
        out = np.empty(N_OUTPUTS)
        dy = np.empty(2)
        y = np.zeros(2)
        bank, cache = np.zeros((1, 1)), np.empty(0)

        def outputs(lce: float) -> np.ndarray:
            y[1] = lce
            evaluate(y, q, lp, dlp, c, bank, dy, out, cache, np.bool_(True), np.int64(1))
            return out

        # the CE cannot be longer than the path less the slack SEE, where F_SEE = 0 and the
        # residual is negative; 1e-3 ℓ_opt keeps F_isom's exponent finite
        lo, hi = 1e-3 * lopt, lp - params.see_rest_length_m
        if not hi > lo:
            raise ModelError(
                f"path length {lp!r} m is shorter than the SEE rest length "
                f"{params.see_rest_length_m!r} m: no EHTM equilibrium"
            )
        target_v = 0.0
        lce = math.nan
        for _ in range(1 if static else 50):
            if static:

                def res(x: float) -> float:
                    return float(static_residual(x, q, lp, c)) / fmax
            else:

                def res(x: float, target: float = target_v) -> float:
                    return float(ce_velocity(x, q, lp, dlp, c)[0]) - target

            grid = np.linspace(lo, hi, _N_SCAN)
            values = np.array([res(x) for x in grid])
            roots = []
            for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0.0):
                if values[i] == 0.0:
                    roots.append(float(grid[i]))
                elif values[i + 1] != 0.0:
                    roots.append(brent_root(res, float(grid[i]), float(grid[i + 1])))
            if not roots:
                raise ModelError(
                    f"no EHTM equilibrium for activity {q:.6g}, path length {lp:.9g} m: the "
                    f"residual stays in [{values.min():.6g}, {values.max():.6g}]"
                )
            lce = min(roots, key=lambda x: abs(x - lopt))
            if static:
                break
            o = outputs(lce)
            k_fiber = o[OUTPUT_NAMES.index("ce_stiffness_N_per_m")] + o[
                OUTPUT_NAMES.index("pee_stiffness_N_per_m")]  # fmt: skip
            k_see = o[OUTPUT_NAMES.index("see_stiffness_N_per_m")]
            share = k_see / (k_see + k_fiber) if abs(k_see + k_fiber) > 0.0 else 0.0
            new = dlp * min(max(share, 0.0), 1.0)
            if abs(new - target_v) <= 1e-12 * max(abs(dlp), 1e-12):
                break
            target_v = new
        if static:
            r = float(static_residual(lce, q, lp, c)) / fmax
            what = f"force residual {r * fmax:.3g} N"
        else:
            # the velocity mismatch on the CE's own velocity scale ℓ_opt B_rel,0
            r = (float(ce_velocity(lce, q, lp, dlp, c)[0]) - target_v) / (
                lopt * params.hill_b_rel0_per_s)  # fmt: skip
            what = f"velocity residual {r:.3g} ℓ_opt B_rel,0"
        if not abs(r) <= RESIDUAL_TOLERANCE_NORM:
            raise ModelError(
                f"EHTM initialisation {what} exceeds the tolerance {RESIDUAL_TOLERANCE_NORM:.3g} "
                f"(normalised)"
            )
        return np.array([lce])

    def operating_point(self, params, tendon: str, target_force_N: float) -> OperatingPoint:
        """The Kirsch operating point, by the rule the muscle models follow (spec kirsch1994
        §2.2, :func:`vexatlab.models.muscles.passive_operating_point_m` and
        :func:`~vexatlab.models.muscles.static_excitation`): the path length puts the CE at
        ℓ_opt under the PEE force alone (ℓ^P_0 = ℓ_opt + ℓ_SEE(F_PEE(ℓ_opt))); at the target
        force the SEE stretches to ℓ_SEE(F), the CE takes the rest of ℓ^P_0, and the activity
        is q = (F − F_PEE(ℓ_CE))/(F_max F_isom(ℓ_CE)) (0 when the PEE alone carries F).
        The EHTM's static force is exactly F_max q F_isom + F_PEE, so the hold realises the
        target force (above the activity floor).

        Raises
        ------
        ModelError
            For a target force ≤ 0, or one that needs an activity above 1.
        """
        if not (np.isfinite(target_force_N) and target_force_N > 0):
            raise ModelError(f"target_force_N = {target_force_N!r}; allowed range (0, inf) N")
        c = pack_constants(params)
        lopt = params.optimal_ce_length_m
        fpee0, _ = pee_force(lopt, c)
        lp0 = lopt + see_length_m(params, fpee0)
        f = float(target_force_N)
        lce = lp0 - see_length_m(params, f)
        fpee, _ = pee_force(lce, c)
        num = f - fpee
        if num <= 0.0:
            return OperatingPoint(lp0, 0.0)
        q = num / (params.max_isometric_force_N * isometric_force(lce, c))
        if not q <= 1.0:
            raise ModelError(
                f"target_force_N = {target_force_N!r}: at path length {lp0!r} m the CE "
                f"({lce / lopt:.4g} ℓ_opt) needs activity {q:.4g} > 1"
            )
        return OperatingPoint(lp0, float(q))


MODEL = Ehtm()

__all__ = [
    "MODEL",
    "OUTPUT_NAMES",
    "PRESETS",
    "Ehtm",
    "EhtmParameters",
    "cat_soleus_kbr1994",
    "evaluate",
    "haeufle2014_mus01",
    "jacobian",
    "preset",
]
