"""Build the named curve mapping of a parameter set (spec model.md §4)."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

from vexatlab.curves.bezier import BezierCurve
from vexatlab.curves.muscle_curves import (
    active_force_length_curve,
    calibrated_force_velocity_curve,
    compressive_curve,
    force_velocity_curve,
)
from vexatlab.curves.passive_curves import (
    PassiveCurveSettings,
    TitinGeometry,
    ecm_half_curve,
    fiber_force_length_curve,
    titin_curves,
)
from vexatlab.curves.tendon_curves import tendon_force_length_curve, tendon_stiffness_curve

if TYPE_CHECKING:
    from vexatlab.params.muscle import MuscleParameters

#: The keys of :attr:`MuscleParameters.curves`.
CURVE_NAMES = (
    "active_force_length",
    "active_force_length_calibrated",
    "force_velocity",
    "force_velocity_calibrated",
    "force_velocity_inverse",
    "fiber_force_length",
    "ecm_half",
    "titin_proximal",
    "titin_distal",
    "tendon_force_length",
    "tendon_stiffness",
    "compressive",
)


def passive_settings(p: MuscleParameters) -> PassiveCurveSettings:
    """The f^PE construction settings of a parameter set."""
    s = p.curve_settings
    return PassiveCurveSettings(
        length_zero_norm=s.passive_length_zero_norm,
        length_toe_norm=s.passive_length_toe_norm,
        force_toe_norm=s.passive_force_toe_norm,
        k_zero=s.passive_k_zero,
        k_low=s.passive_k_low,
        k_toe=s.passive_k_toe,
        curviness=s.passive_curviness,
    )


def titin_geometry(p: MuscleParameters) -> TitinGeometry:
    """The titin segment properties of a parameter set (with the curve-building Q)."""
    m = p.sarcomere
    return TitinGeometry(
        igp_stretch_rate=m.igp_stretch_rate,
        pevk_stretch_rate=m.pevk_stretch_rate,
        igd_free_stretch_rate=m.igd_free_stretch_rate,
        igp_contour_length_norm=m.igp_contour_length_norm,
        pevk_contour_length_norm=m.pevk_contour_length_norm,
        igd_free_contour_length_norm=m.igd_free_contour_length_norm,
        t12_length_norm=m.t12_length_norm,
        igd_fixed_length_norm=m.igd_fixed_length_norm,
        attachment_point=m.titin_curves_attachment_point,
    )


def build_curves(p: MuscleParameters) -> Mapping[str, BezierCurve]:
    """All curves of a parameter set, keyed by :data:`CURVE_NAMES` (read-only mapping)."""
    m, s, a = p.sarcomere, p.curve_settings, p.architecture
    geometry = (
        m.actin_length_norm,
        m.myosin_half_length_norm,
        m.myosin_bare_half_length_norm,
        m.z_line_length_norm,
        m.zero_force_length_norm,
    )
    curves: dict[str, BezierCurve] = {}
    curves["active_force_length"] = active_force_length_curve(
        *geometry, curviness=s.active_force_length_curviness
    )
    curves["active_force_length_calibrated"] = active_force_length_curve(
        *geometry,
        shift_norm=m.force_length_offset_norm,
        curviness=s.active_force_length_curviness,
        name="active_force_length_calibrated",
    )
    fv = force_velocity_curve(
        s.fv_at_half_vmax,
        s.fv_at_low_eccentric,
        s.fv_at_max_eccentric,
        eccentric_curviness=s.fv_eccentric_curviness,
    )
    curves["force_velocity"] = fv
    curves["force_velocity_calibrated"] = calibrated_force_velocity_curve(
        fv, m.force_velocity_calibration_factor
    )
    curves["force_velocity_inverse"] = fv.inverse(name="force_velocity_inverse")
    settings = passive_settings(p)
    fpe = fiber_force_length_curve(settings)
    curves["fiber_force_length"] = fpe
    ecm = ecm_half_curve(settings, m.ecm_fraction)
    curves["ecm_half"] = ecm
    curves["titin_proximal"], curves["titin_distal"] = titin_curves(
        fpe,
        settings,
        ecm,
        m.ecm_fraction,
        titin_geometry(p),
        use_wlc=p.use_wlc_titin,
        failure_force_norm=m.titin_failure_force_norm,
    )
    ft = tendon_force_length_curve(
        a.tendon_strain_at_one_norm_force,
        force_toe_norm=s.tendon_force_toe_norm,
        curviness=s.tendon_curviness,
    )
    curves["tendon_force_length"] = ft
    curves["tendon_stiffness"] = tendon_stiffness_curve(ft, curviness=s.tendon_stiffness_curviness)
    curves["compressive"] = compressive_curve(
        a.minimum_fiber_length_along_tendon_m / a.optimal_fiber_length_m,
        a.pennation_angle_rad,
        curviness_c=s.compressive_c,
    )
    if p.opensim is not None:
        # an OpenSim Millard muscle: OpenSim's four curve families replace the reference's
        opensim_curves, _notes = p.opensim.curves(elastic_tendon=p.tendon == "elastic")
        curves.update(opensim_curves)
        curves["tendon_stiffness"] = tendon_stiffness_curve(
            curves["tendon_force_length"], curviness=s.tendon_stiffness_curviness
        )
    return MappingProxyType(curves)
