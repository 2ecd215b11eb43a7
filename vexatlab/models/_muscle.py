"""What the two Hill-type musculotendon models (VEXAT and Millard 2012) share: the
:class:`~vexatlab.params.MuscleParameters` schema, first-order activation, and the Kirsch
static operating point (spec kirsch1994 §2.2)."""

from __future__ import annotations

import math

import numpy as np

from vexatlab.models import ModelError
from vexatlab.models.contract import Model, OperatingPoint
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

    def default_parameters(self, tendon: str) -> MuscleParameters:
        from vexatlab.presets import cat_soleus

        return cat_soleus(tendon=tendon, model=self.name)

    def operating_point(self, params, tendon: str, target_force_N: float) -> OperatingPoint:
        lp0 = passive_operating_point_m(params, tendon)
        return OperatingPoint(lp0, static_excitation(params, tendon, lp0, target_force_N))
