"""Muscle curves: quintic Bézier corner curves and their constructors (spec model.md §4).

The curves of a parameter set are reached through ``MuscleParameters.curves``; the
constructors below build them from the parameter values.
"""

from vexatlab.curves.bezier import BezierCurve, corner_control_points, curviness_to_c
from vexatlab.curves.muscle_curves import (
    active_force_length_curve,
    calibrated_force_velocity_curve,
    compressive_curve,
    force_velocity_concentric_curviness,
    force_velocity_curve,
)
from vexatlab.curves.passive_curves import (
    PassiveCurveSettings,
    TitinGeometry,
    ecm_half_curve,
    fiber_force_length_curve,
    titin_curves,
    wlc_extension,
)
from vexatlab.curves.tendon_curves import tendon_force_length_curve, tendon_stiffness_curve

__all__ = [
    "BezierCurve",
    "PassiveCurveSettings",
    "TitinGeometry",
    "active_force_length_curve",
    "calibrated_force_velocity_curve",
    "compressive_curve",
    "corner_control_points",
    "curviness_to_c",
    "ecm_half_curve",
    "fiber_force_length_curve",
    "force_velocity_concentric_curviness",
    "force_velocity_curve",
    "tendon_force_length_curve",
    "tendon_stiffness_curve",
    "titin_curves",
    "wlc_extension",
]
