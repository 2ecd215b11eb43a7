"""The two Hill-type musculotendon models, VEXAT and Millard 2012, as the registry sees them.

They share one parameter schema (:class:`~vexatlab.params.MuscleParameters`), first-order
activation dynamics and the Kirsch static operating point (spec kirsch1994 §2.2); their compiled
kernels live in :mod:`vexatlab.models.vexat` and :mod:`vexatlab.models.hill`, their analytic
Jacobians in :mod:`vexatlab.models.jacobians` and their equilibrium initial states in
:mod:`vexatlab.models.initialisation`. This module states the rest of the model contract for
both (a new model that shares nothing with them is one module, like
:mod:`vexatlab.models.spring_damper`)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vexatlab.models import ModelError
from vexatlab.models import hill as _hill
from vexatlab.models import vexat as _vx
from vexatlab.models._curve_cache import STRIDE
from vexatlab.models.contract import (
    CORE_CAPABILITIES,
    ActivationConstants,
    Model,
    OperatingPoint,
    PackedModel,
)
from vexatlab.models.initialisation import hill_initial_state, vexat_initial_state
from vexatlab.models.kinematics import fiber_from_along_tendon, fixed_width_m
from vexatlab.params.muscle import MuscleParameters


def _fixed_width(params: MuscleParameters) -> float:
    arch = params.architecture
    return fixed_width_m(float(arch.optimal_fiber_length_m), float(arch.pennation_angle_rad))


def passive_operating_point_m(params: MuscleParameters, tendon: str) -> float:
    """Path length ℓ^P_0 [m] with the fiber at ℓo under passive force alone (spec kirsch1994
    §2.2 steps 1-4): ℓ^M_AT = ℓo cos α, the passive force f^PE(1) cos α stretches the tendon
    (inverse tendon curve; a rigid tendon stays at ℓsT), and ℓ^P_0 = ℓ^M_AT + ℓ̃^T ℓsT."""
    arch = params.architecture
    lo = float(arch.optimal_fiber_length_m)
    h = _fixed_width(params)
    lat0 = math.sqrt(lo * lo - h * h)
    cos_a = lat0 / lo
    if tendon == "elastic":
        ft0 = params.curves["fiber_force_length"](1.0) * cos_a
        ltN0 = params.curves["tendon_force_length"].x_given_y(ft0)
    else:
        ltN0 = 1.0
    return lat0 + ltN0 * float(arch.tendon_slack_length_m)


def static_excitation(
    params: MuscleParameters, tendon: str, path_length_m: float, target_force_N: float
) -> float:
    """Excitation for a nominal tendon force at a path length (spec kirsch1994 §2.2 steps 5-6).

    Closed-form static Hill equilibrium with the *uncalibrated* f^L and f^V of the parameter set
    (as the reference does for both models): the target force fixes the tendon length, the path
    length then fixes the fiber, and a = max((f_T/cos α − f^PE(ℓ̃^M)) / (f^L(ℓ̃^M) f^V(0)), 0).
    """
    if not (np.isfinite(target_force_N) and target_force_N > 0):
        raise ModelError(f"target_force_N = {target_force_N!r}; allowed range (0, inf) N")
    arch = params.architecture
    lo = float(arch.optimal_fiber_length_m)
    fiso = float(arch.max_isometric_force_N)
    ft1 = float(target_force_N) / fiso
    if tendon == "elastic":
        ltN1 = params.curves["tendon_force_length"].x_given_y(ft1)
    else:
        ltN1 = 1.0
    lat1 = float(path_length_m) - ltN1 * float(arch.tendon_slack_length_m)
    lce1, cos_a, _ = fiber_from_along_tendon(lat1, _fixed_width(params))
    lceN = lce1 / lo
    cv = params.curves
    num = ft1 / cos_a - cv["fiber_force_length"](lceN)
    den = cv["active_force_length"](lceN) * cv["force_velocity"](0.0)
    if num <= 0.0:
        return 0.0
    if not den > 0.0:
        raise ModelError(
            f"target_force_N = {target_force_N!r}: at path length {path_length_m!r} m the fiber "
            f"({lceN:.4g} ℓo) develops no active force, so no activation reaches the target"
        )
    return num / den


class MuscleModel(Model):
    """A Hill-type musculotendon model on :class:`~vexatlab.params.MuscleParameters`."""

    tendons = ("elastic", "rigid")
    parameter_type = MuscleParameters
    parameter_file_keys = ("format_version", "muscle", "architecture", "sarcomere", "activation",
                           "curve_settings")  # fmt: skip
    has_activation_dynamics = True
    capabilities = CORE_CAPABILITIES | {
        "activation", "muscle_architecture", "fiber_length", "fiber_velocity", "fiber_force",
        "active_fiber_force", "force_length_curve", "force_velocity_curve",
    }  # fmt: skip
    #: Which cat soleus set of :func:`vexatlab.presets.cat_soleus` is the model's default:
    #: ``"fitted"`` (the VEXAT's Kirsch crossbridge fit, calibrated curves) or
    #: ``"default-feline-soleus"`` (``defaultFelineSoleus``, uncalibrated curves).
    cat_soleus_set: str = "fitted"

    def default_parameters(self, tendon: str) -> MuscleParameters:
        from vexatlab.presets import cat_soleus

        return cat_soleus(tendon=tendon, model=self.name, cat_set=self.cat_soleus_set)

    # ---- capabilities ----------------------------------------------------------------------
    def optimal_fiber_length_m(self, params) -> float:
        return float(params.architecture.optimal_fiber_length_m)

    def max_isometric_force_N(self, params) -> float:
        return float(params.architecture.max_isometric_force_N)

    def max_contraction_velocity_lo_per_s(self, params) -> float:
        return float(params.architecture.max_contraction_velocity_lo_per_s)

    def fiber_length_along_tendon_m(self, params, fiber_length_norm: float) -> tuple[float, float]:
        """Fixed-width pennation: (ℓ^M cos α [m], cos α)."""
        arch = params.architecture
        lce_m = fiber_length_norm * arch.optimal_fiber_length_m
        h_m = arch.optimal_fiber_length_m * math.sin(arch.pennation_angle_rad)
        lat_m = math.sqrt(max(lce_m**2 - h_m**2, 0.0))
        return lat_m, (lat_m / lce_m if lce_m > 0 else 1.0)

    def tendon_length_m(self, params, tendon_force_norm: float, elastic: bool) -> float:
        """ℓ_s^T ℓ̃^T(f) with ℓ̃^T ≥ 1 (elastic), or ℓ_s^T (rigid)."""
        lst = params.architecture.tendon_slack_length_m
        if not elastic or tendon_force_norm <= 0.0:
            return lst
        lt_norm = params.curves["tendon_force_length"].x_given_y(float(tendon_force_norm))
        return lst * max(1.0, lt_norm)

    def isometric_fiber_force_norm(self, params, fiber_length_norm: float) -> float:
        """f^L + f^PE at the fibre length (the uncalibrated f^L)."""
        f_norm = params.curves["active_force_length"](fiber_length_norm)
        f_norm += params.curves["fiber_force_length"](fiber_length_norm)
        return f_norm

    def active_force_length_curve(self, params):
        """The uncalibrated f^L of the set (the Bézier curve ``curves["active_force_length"]``)."""
        return params.curves["active_force_length"]

    def active_force_length_domain_norm(self, params) -> tuple[float, float]:
        """From the filament geometry: the zero-force length and 2(L^A + L^M + z)."""
        sm = params.sarcomere
        upper = 2.0 * (sm.actin_length_norm + sm.myosin_half_length_norm + sm.z_line_length_norm)
        return float(sm.zero_force_length_norm), float(upper)

    def force_velocity_curve(self, params):
        """The raw f^V of the set (the Bézier curve ``curves["force_velocity"]``)."""
        return params.curves["force_velocity"]

    def operating_point(self, params, tendon: str, target_force_N: float) -> OperatingPoint:
        lp0 = passive_operating_point_m(params, tendon)
        return OperatingPoint(lp0, static_excitation(params, tendon, lp0, target_force_N))

    @staticmethod
    def _packed(system, tau_act: int, tau_deact: int, a_min: int) -> PackedModel:
        """A packed VEXAT/Hill system with its activation constants at those indices."""
        c = system.constants
        act = ActivationConstants(float(c[tau_act]), float(c[tau_deact]), float(c[a_min]))
        return PackedModel(c, system.curves, system.n_states, act)


class Vexat(MuscleModel):
    """The VEXAT model (Millard, Franklin & Herzog 2023)."""

    name = "vexat"
    title = "VEXAT"
    description = (
        "VEXAT: viscoelastic crossbridge and active titin musculotendon model "
        "(Millard, Franklin & Herzog 2023, eLife 12:RP88344)"
    )
    has_analytic_jacobian = True
    output_names = _vx.OUTPUT_NAMES
    cache_size = STRIDE * _vx.N_CURVES
    capabilities = MuscleModel.capabilities | {"titin_actin", "curve_calibration"}
    #: the reference implementation's tolerances (spec experiments.md (a), (c))
    solver_tolerances = {
        "herzog-leonard-2002/elastic": (1e-5, 1e-6),
        "herzog-leonard-2002/rigid": (1e-6, 1e-7),
        "force-length": (1e-8, 1e-10),
        "force-velocity": (1e-8, 1e-10),
    }
    _state_names = {
        "elastic": (
            "fiber_length_m",
            "sliding_velocity_half_m_per_s",
            "sliding_length_half_m",
            "titin1_length_half_m",
        ),
        "rigid": (
            "sliding_velocity_half_m_per_s",
            "sliding_length_half_m",
            "titin1_length_half_m",
        ),
    }

    def state_names(self, tendon: str) -> tuple[str, ...]:
        return self._state_names[tendon]

    def titin_actin_lengths_norm(self, params) -> tuple[float, float]:
        return float(params.sarcomere.actin_length_norm), float(params.sarcomere.t12_length_norm)

    def uncalibrated(self, params):
        """The raw f^L with f^V at 0.95 ṽ (``use_calibrated_curves = False``, model.md §7.2)."""
        return params.replace(use_calibrated_curves=False)

    def pack(self, params, tendon: str, **options: float) -> PackedModel:
        self.resolve_options(options)
        system = _vx.build_vexat_system(params, tendon)
        return self._packed(system, _vx.C_TAUA, _vx.C_TAUD, _vx.C_AMIN)

    def initial_state(self, params, packed, activation, path_length_m, path_velocity_m_per_s,
                      tendon):  # fmt: skip
        system = _vx.VexatSystem(packed.constants, packed.curves, tendon == "elastic",
                                 packed.n_states)  # fmt: skip
        return vexat_initial_state(params, activation, path_length_m, path_velocity_m_per_s,
                                   tendon=tendon, system=system)  # fmt: skip


class Hill(MuscleModel):
    """The Millard 2012 damped-equilibrium Hill model."""

    name = "hill"
    title = "Hill"
    description = (
        "Millard 2012 damped-equilibrium Hill-type musculotendon model (Millard et al. 2013, "
        "J Biomech Eng 135:021005)"
    )
    has_analytic_jacobian = True
    #: an OpenSim Millard muscle adds the optional [opensim] table (vexatlab.params.opensim)
    parameter_file_keys = (*MuscleModel.parameter_file_keys, "opensim")
    output_names = _hill.OUTPUT_NAMES
    cache_size = _hill.CACHE_SIZE
    #: normalised fiber damping β (0.1 Kirsch ET, 0 Kirsch RT; β = 0 sets a_min = 0.001)
    options = {"fiber_damping": 0.1}
    _state_names = {"elastic": ("fiber_length_along_tendon_m",), "rigid": ()}
    cat_soleus_set = "default-feline-soleus"

    def state_names(self, tendon: str) -> tuple[str, ...]:
        return self._state_names[tendon]

    def check_parameters(self, params, tendon: str) -> None:
        super().check_parameters(params, tendon)
        if params.opensim is not None and tendon != params.tendon:
            raise ValueError(
                f"{params.name}: an OpenSim muscle's curves depend on its tendon model (OpenSim "
                f"updates them when it finalises the muscle); this set is for the "
                f"{params.tendon} tendon, not {tendon!r} (import it again with --tendon {tendon})"
            )

    def effective_fiber_damping(self, params, options: dict[str, float]) -> float:
        """β the set runs with: an OpenSim muscle's own ``fiber_damping`` (OpenSim's rule:
        below 0.001 it is 0), else the ``fiber_damping`` option (the protocol's)."""
        if params.opensim is not None:
            own = params.opensim.effective_fiber_damping
            given = options.get("fiber_damping")
            if given is not None and given != own:
                raise ValueError(
                    f"fiber_damping = {given!r} differs from this OpenSim muscle's own "
                    f"fiber_damping = {params.opensim.fiber_damping!r} (effective {own!r}); the "
                    "muscle's damping is part of its parameter set: edit its [opensim] table"
                )
            return own
        return self.resolve_options(options)["fiber_damping"]

    def pack(self, params, tendon: str, **options: float) -> PackedModel:
        self.resolve_options(options)
        damping = self.effective_fiber_damping(params, options)
        system = _hill.build_hill_system(params, tendon, damping)
        packed = self._packed(system, _hill.H_TAUA, _hill.H_TAUD, _hill.H_AMIN)
        if params.opensim is not None and params.opensim.ignore_activation_dynamics:
            # OpenSim's ignore_activation_dynamics: the activation is the clamped excitation
            packed = dataclasses.replace(packed, activation_dynamics=False)
        return packed

    def initial_state(self, params, packed, activation, path_length_m, path_velocity_m_per_s,
                      tendon):  # fmt: skip
        system = _hill.HillSystem(packed.constants, packed.curves, tendon == "elastic",
                                  packed.n_states)  # fmt: skip
        damping = float(packed.constants[_hill.H_BETA])
        return hill_initial_state(params, activation, path_length_m, path_velocity_m_per_s,
                                  tendon=tendon, fiber_damping=damping, system=system)  # fmt: skip


VEXAT = Vexat()
HILL = Hill()
