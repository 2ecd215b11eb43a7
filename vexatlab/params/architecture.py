"""Musculotendon architecture: the five Hill-model parameters plus tendon damping (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vexatlab.params.validation import check_finite, check_plausible_lengths, check_range

_EPS = 2.220446049250313e-16


@dataclass(frozen=True)
class Architecture:
    """Architectural parameters of one musculotendon (spec model.md §5.1).

    Attributes
    ----------
    max_isometric_force_N : float
        f_o^M, maximum isometric force, [N].
    optimal_fiber_length_m : float
        ℓ_o^M, optimal fiber length, [m].
    pennation_angle_rad : float
        α_o, pennation angle at ℓ_o, [rad], in [0, π/2).
    max_contraction_velocity_lo_per_s : float
        v_max, maximum shortening velocity, [ℓ_o/s].
    tendon_slack_length_m : float
        ℓ_s^T, tendon slack length, [m] (0 allowed for a rigid-tendon fibril).
    tendon_strain_at_one_norm_force : float
        e_o^T, tendon strain at f^T = 1, [-].
    tendon_damping_linear_s : float
        U, tendon damping scale (damping = U·k̂^T + β^ε), [s].
    tendon_damping_constant : float
        β_CT, constant tendon damping term, [f_o^M/(ℓ_s^T/s)].
    numerical_damping : float
        β^ε, numerical damping, [f_o^M/(ℓ_o/s)].
    """

    max_isometric_force_N: float
    optimal_fiber_length_m: float
    pennation_angle_rad: float
    max_contraction_velocity_lo_per_s: float
    tendon_slack_length_m: float
    tendon_strain_at_one_norm_force: float = 0.04583333333333333
    tendon_damping_linear_s: float = 0.0565
    tendon_damping_constant: float = 0.0
    numerical_damping: float = 0.0001

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            check_finite(self, name)
        check_range(self, "max_isometric_force_N", 0.0, math.inf, low_open=True)
        check_range(self, "optimal_fiber_length_m", 0.0, math.inf, low_open=True)
        check_range(self, "pennation_angle_rad", 0.0, 0.5 * math.pi, high_open=True)
        check_range(self, "max_contraction_velocity_lo_per_s", 0.0, math.inf, low_open=True)
        check_range(self, "tendon_slack_length_m", 0.0, math.inf)
        check_range(self, "tendon_strain_at_one_norm_force", 0.0, 1.0, low_open=True)
        check_range(self, "tendon_damping_linear_s", 0.0, math.inf)
        check_range(self, "tendon_damping_constant", 0.0, math.inf)
        check_range(self, "numerical_damping", 0.0, math.inf)
        check_plausible_lengths(self, "Architecture.")

    @property
    def fixed_width_m(self) -> float:
        """h = ℓ_o sin α_o, the constant fiber-projection width of the pennation model, [m]."""
        return self.optimal_fiber_length_m * math.sin(self.pennation_angle_rad)

    @property
    def minimum_fiber_length_m(self) -> float:
        """ℓ^M_min = sqrt(h² + eps), the fiber length at α → 90°, [m]."""
        return math.sqrt(self.fixed_width_m**2 + _EPS)

    @property
    def minimum_fiber_length_along_tendon_m(self) -> float:
        """ℓ_AT,min = sqrt(eps), the smallest fiber length along the tendon, [m]."""
        return math.sqrt(_EPS)
