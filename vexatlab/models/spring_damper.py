"""A linear musculotendon impedance: F = F0 + K (ℓ^P − ℓ0) + B ℓ̇^P.

The simplest model the workbench can hold, and the worked example of the model contract
(:mod:`vexatlab.models.contract`): no states, no activation dynamics, no curves. Because its
stiffness K and damping B are known exactly, running it through a whole protocol (the Kirsch
study) checks the identification pipeline end to end: the identified K and B must come back.

The prescribed-path input is (ℓ^P, ℓ̇^P), so there is no inertial term: a mass between a
prescribed path and a force transducer would need the path acceleration, which the input
contract does not carry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from vexatlab.models.contract import FlatParameterFile, Model, OperatingPoint, PackedModel

C_K = 0  # stiffness [N/m]
C_B = 1  # damping [N s/m]
C_F0 = 2  # force at the rest length [N]
C_L0 = 3  # rest path length [m]
N_CONSTANTS = 4

OUTPUT_NAMES = (
    "tendon_force_N",
    "musculotendon_stiffness_N_per_m",
    "musculotendon_damping_Ns_per_m",
    "spring_force_N",
    "damper_force_N",
)


@dataclass(frozen=True)
class SpringDamperParameters(FlatParameterFile):
    """Parameters of the spring-damper model (SI units).

    Attributes
    ----------
    name : str
        Human-readable name of the set.
    stiffness_N_per_m : float
        K > 0 [N/m].
    damping_Ns_per_m : float
        B ≥ 0 [N·s/m].
    force_offset_N : float
        F0, the force at the rest length [N] (any sign).
    rest_length_m : float
        ℓ0 > 0, the path length at which the spring force is F0 [m].
    """

    MODEL_NAME: ClassVar[str] = "spring-damper"
    REQUIRE_ALL_KEYS: ClassVar[bool] = False  # a file may leave fields at defaults


    name: str = "spring-damper"
    stiffness_N_per_m: float = 3712.0
    damping_Ns_per_m: float = 13.7
    force_offset_N: float = 0.0
    rest_length_m: float = 0.07

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ValueError(f"SpringDamperParameters.name = {self.name!r}; allowed: a string")
        for key, lo, lo_open in (
            ("stiffness_N_per_m", 0.0, True),
            ("damping_Ns_per_m", 0.0, False),
            ("force_offset_N", -math.inf, True),
            ("rest_length_m", 0.0, True),
        ):
            v = getattr(self, key)
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            if not ok or v < lo or (lo_open and v == lo):
                bracket = "(" if lo_open else "["
                raise ValueError(
                    f"SpringDamperParameters.{key} = {v!r} is outside the allowed range "
                    f"{bracket}{lo}, inf)"
                )


@njit(cache=True, _nrt=False)
def evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off):
    """The model's ``evaluate`` kernel (no states: only the outputs)."""
    if not want_outputs:
        return
    spring = c[C_F0] + c[C_K] * (lp - c[C_L0])
    damper = c[C_B] * dlp
    out[0] = spring + damper
    out[1] = c[C_K]
    out[2] = c[C_B]
    out[3] = spring
    out[4] = damper


@njit(cache=True, _nrt=False)
def jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    """The model's ``jacobian`` kernel: no states, so nothing to write."""
    return True


class SpringDamper(Model):
    """F = F0 + K (ℓ^P − ℓ0) + B ℓ̇^P."""

    name = "spring-damper"
    title = "Spring-damper"
    description = (
        "linear musculotendon impedance F = F0 + K (lP - l0) + B dlP/dt; no states, no "
        "activation (a known-answer check of the identification pipeline)"
    )
    #: it has no separate tendon: a lumped impedance, listed with the rigid-tendon models
    tendons = ("rigid",)
    parameter_type = SpringDamperParameters
    parameter_file_keys = ("format_version", "model", "parameters")
    has_activation_dynamics = False
    has_analytic_jacobian = True
    output_names = OUTPUT_NAMES
    is_reference = True  # a known answer: listed apart from the muscle models in rankings

    def state_names(self, tendon: str) -> tuple[str, ...]:
        return ()

    def default_parameters(self, tendon: str) -> SpringDamperParameters:
        return SpringDamperParameters()

    def pack(self, params, tendon: str, **options: float) -> PackedModel:
        self.resolve_options(options)
        c = np.zeros(N_CONSTANTS)
        c[C_K] = params.stiffness_N_per_m
        c[C_B] = params.damping_Ns_per_m
        c[C_F0] = params.force_offset_N
        c[C_L0] = params.rest_length_m
        return PackedModel(c, np.zeros((1, 1)), 0, None)

    def initial_state(self, params, packed, activation, path_length_m, path_velocity_m_per_s,
                      tendon):  # fmt: skip
        return np.empty(0)

    def operating_point(self, params, tendon: str, target_force_N: float) -> OperatingPoint:
        """The path length at which the static force is ``target_force_N``; no excitation."""
        k = params.stiffness_N_per_m
        return OperatingPoint(
            params.rest_length_m + (target_force_N - params.force_offset_N) / k, 0.0
        )


MODEL = SpringDamper()
