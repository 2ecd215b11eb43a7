"""A standard linear solid: a spring k1 in parallel with a Maxwell arm (spring k2 in series
with a damper c), between a prescribed path and a force transducer.

With the path stretch s = ℓ^P − ℓ0 and the damper's extension x (the model's one state), the
Maxwell arm carries F_arm = k2 (s − x) = c ẋ, and the force is F = F0 + k1 s + F_arm. Its
complex stiffness is known in closed form::

    K*(jω) = k1 + k2 jωc / (k2 + jωc)

so a Kirsch study of it checks the identification of a model with states end to end.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from vexatlab.models import ModelError
from vexatlab.models.contract import FlatParameterFile, Model, OperatingPoint, PackedModel

C_K1 = 0  # parallel spring [N/m]
C_K2 = 1  # Maxwell spring [N/m]
C_C = 2  # Maxwell damper [N s/m]
C_F0 = 3  # force at the rest length [N]
C_L0 = 4  # rest path length [m]
N_CONSTANTS = 5

OUTPUT_NAMES = (
    "tendon_force_N",
    "musculotendon_stiffness_N_per_m",
    "musculotendon_damping_Ns_per_m",
    "parallel_spring_force_N",
    "maxwell_arm_force_N",
)


@dataclass(frozen=True)
class SLSParameters(FlatParameterFile):
    """Parameters of the standard linear solid (SI units).

    Attributes
    ----------
    name : str
        Human-readable name of the set.
    parallel_stiffness_N_per_m : float
        k1 > 0, the spring in parallel with the Maxwell arm [N/m].
    maxwell_stiffness_N_per_m : float
        k2 > 0, the Maxwell arm's spring [N/m].
    maxwell_damping_Ns_per_m : float
        c > 0, the Maxwell arm's damper [N·s/m].
    force_offset_N : float
        F0, the force at the rest length with the arm relaxed [N].
    rest_length_m : float
        ℓ0 > 0, the path length at which the parallel spring's force is F0 [m].
    """

    MODEL_NAME: ClassVar[str] = "sls"
    REQUIRE_ALL_KEYS: ClassVar[bool] = False
    #: (field, lo, lo_open, hi, hi_open): the declared ranges (``vexatlab models check``)
    RANGES: ClassVar[tuple[tuple[str, float, bool, float, bool], ...]] = (
        ("parallel_stiffness_N_per_m", 0.0, True, 1e5, False),
        ("maxwell_stiffness_N_per_m", 0.0, True, 1e5, False),
        ("maxwell_damping_Ns_per_m", 0.0, True, 1e3, False),
        ("force_offset_N", -100.0, False, 100.0, False),
        ("rest_length_m", 0.0, True, 1.0, False),
    )

    name: str = "standard linear solid"
    parallel_stiffness_N_per_m: float = 2000.0
    maxwell_stiffness_N_per_m: float = 3000.0
    maxwell_damping_Ns_per_m: float = 20.0
    force_offset_N: float = 0.0
    rest_length_m: float = 0.07

    def __post_init__(self) -> None:
        self.check_ranges(self.RANGES)


@njit(cache=True, _nrt=False)
def evaluate(y, a, lp, dlp, c, bank, dy, out, cache, want_outputs, off):
    """The ``evaluate`` kernel: ẋ = k2 (s − x) / c; outputs F, ∂F/∂ℓ^P, ∂F/∂ℓ̇^P, parts."""
    stretch = lp - c[C_L0]
    arm = c[C_K2] * (stretch - y[off])
    dy[off] = arm / c[C_C]
    if want_outputs:
        parallel = c[C_F0] + c[C_K1] * stretch
        out[0] = parallel + arm
        out[1] = c[C_K1] + c[C_K2]
        out[2] = 0.0
        out[3] = parallel
        out[4] = arm


@njit(cache=True, _nrt=False)
def jacobian(y, a, lp, dlp, c, bank, cache, off, J, dfda, dfdlp, dfddlp):
    """The ``jacobian`` kernel: ∂ẋ/∂x = −k2/c, ∂ẋ/∂ℓ^P = k2/c, nothing else."""
    rate = c[C_K2] / c[C_C]
    J[off, off] = -rate
    dfda[off] = 0.0
    dfdlp[off] = rate
    dfddlp[off] = 0.0
    return True


def complex_stiffness_N_per_m(params: SLSParameters, freq_hz: np.ndarray) -> np.ndarray:
    """The closed-form K*(jω) = k1 + k2 jωc / (k2 + jωc) at ``freq_hz`` [N/m]."""
    jwc = 2j * np.pi * np.asarray(freq_hz, dtype=float) * params.maxwell_damping_Ns_per_m
    k2 = params.maxwell_stiffness_N_per_m
    return params.parallel_stiffness_N_per_m + k2 * jwc / (k2 + jwc)


def sampled_complex_stiffness_N_per_m(
    params: SLSParameters, freq_hz: np.ndarray, sample_interval_s: float
) -> np.ndarray:
    """K* as the samples see it when the path is interpolated linearly between samples
    ``sample_interval_s`` = T apart (vexatlab's input contract): with z = exp(jωT),
    a = exp(−k2 T / c) and g = (1 − a) c / (k2 T),

        K*_T = k1 + k2 g (z − 1) / (z − a)  →  K*(jω) as T → 0

    (the Maxwell arm's exact response to a linear ramp over each interval)."""
    k1, k2 = params.parallel_stiffness_N_per_m, params.maxwell_stiffness_N_per_m
    t_s = float(sample_interval_s)
    a = np.exp(-k2 * t_s / params.maxwell_damping_Ns_per_m)
    g = (1.0 - a) * params.maxwell_damping_Ns_per_m / (k2 * t_s)
    z = np.exp(2j * np.pi * np.asarray(freq_hz, dtype=float) * t_s)
    return k1 + k2 * g * (z - 1.0) / (z - a)


class StandardLinearSolid(Model):
    """k1 in parallel with (k2 in series with c)."""

    name = "sls"
    title = "Standard linear solid"
    description = (
        "standard linear solid: spring k1 in parallel with a Maxwell arm (spring k2 in series "
        "with damper c); K*(jw) = k1 + k2 jwc/(k2 + jwc) (an example model plugin)"
    )
    tendons = ("rigid",)
    parameter_type = SLSParameters
    parameter_file_keys = ("format_version", "model", "parameters")
    has_activation_dynamics = False
    has_analytic_jacobian = True
    output_names = OUTPUT_NAMES

    def state_names(self, tendon: str) -> tuple[str, ...]:
        return ("damper_extension_m",)

    def default_parameters(self, tendon: str) -> SLSParameters:
        return SLSParameters()

    def pack(self, params, tendon: str, **options: float) -> PackedModel:
        self.resolve_options(options)
        c = np.zeros(N_CONSTANTS)
        c[C_K1] = params.parallel_stiffness_N_per_m
        c[C_K2] = params.maxwell_stiffness_N_per_m
        c[C_C] = params.maxwell_damping_Ns_per_m
        c[C_F0] = params.force_offset_N
        c[C_L0] = params.rest_length_m
        return PackedModel(c, np.zeros((1, 1)), 1, None)

    def initial_state(self, params, packed, activation, path_length_m, path_velocity_m_per_s,
                      tendon):  # fmt: skip
        """The arm's steady state under the initial path velocity: ẋ = ℓ̇^P, F_arm = c ℓ̇^P."""
        c = packed.constants
        x = path_length_m - c[C_L0] - c[C_C] * path_velocity_m_per_s / c[C_K2]
        residual = c[C_K2] * (path_length_m - c[C_L0] - x) / c[C_C] - path_velocity_m_per_s
        if not (np.isfinite(x) and abs(residual) <= 1e-9 * max(1.0, abs(path_velocity_m_per_s))):
            raise ModelError(f"sls: no steady initial state (x = {x!r} m, residual {residual!r})")
        return np.array([x])

    def operating_point(self, params, tendon: str, target_force_N: float) -> OperatingPoint:
        """The path length at which the relaxed force is ``target_force_N``; no excitation."""
        stretch = (target_force_N - params.force_offset_N) / params.parallel_stiffness_N_per_m
        return OperatingPoint(params.rest_length_m + stretch, 0.0)


MODEL = StandardLinearSolid()
