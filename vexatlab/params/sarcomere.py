"""Normalised sarcomere, crossbridge, titin and ECM constants, and activation constants.

Lengths are normalised by the optimal fiber length ℓ_o (equivalently the optimal sarcomere
length), forces by f_o^M, as in the reference (spec model.md §5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vexatlab.params.validation import check_finite, check_range


@dataclass(frozen=True)
class SarcomereParameters:
    """Sarcomere geometry and VEXAT crossbridge/titin/ECM constants (normalised units).

    Attributes
    ----------
    actin_length_norm : float
        L^A, actin filament length, [ℓ_o].
    myosin_half_length_norm : float
        L^M, half myosin length, [ℓ_o].
    myosin_bare_half_length_norm : float
        Half of the myosin bare zone, [ℓ_o].
    z_line_length_norm : float
        Z-line thickness, [ℓ_o].
    zero_force_length_norm : float
        Sarcomere length of zero active force (ascending limb), [ℓ_o].
    t12_length_norm : float
        Rigid Z-line → T12 titin length, [ℓ_o].
    igd_fixed_length_norm : float
        Myosin-bound (rigid) IgD titin length, [ℓ_o].
    ecm_fraction : float
        P, ECM share of the passive force, [-].
    crossbridge_stiffness_norm : float
        k̃_o^X, XE stiffness per half sarcomere, [f_o^M/ℓ_o].
    crossbridge_damping_norm : float
        β̃_o^X, XE damping, [f_o^M/(ℓ_o/s)].
    crossbridge_cycling_damping : float
        D, acceleration damping of Eq. 16, [-].
    sliding_time_constant_s : float
        τ^S, XE attachment acceleration time constant, [s].
    low_activation_threshold : float
        a_L, [-].
    low_activation_gain : float
        G = G_L = G_V, low-activation tracking gain.
    force_velocity_calibration_factor : float
        s^V, v_max scaling of the calibrated f^V, [-].
    titin_actin_damping_passive : float
        β_P^PEVK, passive titin-actin damping (normalised).
    titin_actin_damping_active_max : float
        β_A^PEVK, maximum active titin-actin damping (normalised).
    titin_activation_threshold : float
        A_o, titin activation saturation (0.1 in the code; the paper's tables say 0.05).
    smooth_step_radius : float
        R, smooth-step transition width.
    titin_actin_bond_min_length_norm : float
        ℓ̃_s^M, titin-actin bond length threshold, [ℓ_o].
    pevk_actin_attachment_point : float
        Q as stored in the parameter set (cat: the fitted 0.625, which never reaches the curves).
    titin_curves_attachment_point : float
        Q with which the titin curves are built (cat 0.5: reference bug, spec §8 item 1).
    ecm_damping_norm : float
        β_ECM, ECM damping (0).
    scale_ecm, scale_titin_proximal, scale_titin_distal : float
        Force scale factors of the ECM and titin elements used by the model.
    titin_failure_force_norm : float
        Titin failure force (5.14; the WLC extension ends at twice it), [f_o^M].
    igp_stretch_rate, pevk_stretch_rate, igd_free_stretch_rate : float
        Titin segment elongation per unit sarcomere elongation, [-].
    igp_contour_length_norm, pevk_contour_length_norm, igd_free_contour_length_norm : float
        Titin segment contour lengths, [ℓ_o].
    number_of_igp_domains, number_of_pevk_residues, number_of_igd_domains : float
        Titin domain counts (scaled from human).
    optimal_sarcomere_length_um : float
        Optimal sarcomere length, [µm].
    """

    actin_length_norm: float
    myosin_half_length_norm: float
    myosin_bare_half_length_norm: float
    z_line_length_norm: float
    zero_force_length_norm: float
    t12_length_norm: float
    igd_fixed_length_norm: float
    ecm_fraction: float
    crossbridge_stiffness_norm: float
    crossbridge_damping_norm: float
    titin_actin_damping_active_max: float
    titin_actin_bond_min_length_norm: float
    pevk_actin_attachment_point: float
    titin_curves_attachment_point: float
    igp_stretch_rate: float
    pevk_stretch_rate: float
    igd_free_stretch_rate: float
    igp_contour_length_norm: float
    pevk_contour_length_norm: float
    igd_free_contour_length_norm: float
    number_of_igp_domains: float
    number_of_pevk_residues: float
    number_of_igd_domains: float
    optimal_sarcomere_length_um: float
    crossbridge_cycling_damping: float = 1.0
    sliding_time_constant_s: float = 0.001
    low_activation_threshold: float = 0.05
    low_activation_gain: float = 1000.0
    force_velocity_calibration_factor: float = 0.95
    titin_actin_damping_passive: float = 0.1
    titin_activation_threshold: float = 0.1
    smooth_step_radius: float = 0.01
    ecm_damping_norm: float = 0.0
    scale_ecm: float = 1.0
    scale_titin_proximal: float = 1.0
    scale_titin_distal: float = 1.0
    titin_failure_force_norm: float = 5.14

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            check_finite(self, name)
        positive = (
            "actin_length_norm",
            "myosin_half_length_norm",
            "zero_force_length_norm",
            "crossbridge_stiffness_norm",
            "sliding_time_constant_s",
            "low_activation_threshold",
            "optimal_sarcomere_length_um",
            "titin_failure_force_norm",
            "igp_stretch_rate",
            "igp_contour_length_norm",
            "smooth_step_radius",
            "titin_activation_threshold",
        )
        for name in positive:
            check_range(self, name, 0.0, math.inf, low_open=True)
        non_negative = (
            "myosin_bare_half_length_norm",
            "z_line_length_norm",
            "t12_length_norm",
            "igd_fixed_length_norm",
            "crossbridge_damping_norm",
            "crossbridge_cycling_damping",
            "low_activation_gain",
            "titin_actin_damping_passive",
            "titin_actin_damping_active_max",
            "titin_actin_bond_min_length_norm",
            "ecm_damping_norm",
            "scale_ecm",
            "scale_titin_proximal",
            "scale_titin_distal",
            "pevk_stretch_rate",
            "igd_free_stretch_rate",
            "pevk_contour_length_norm",
            "igd_free_contour_length_norm",
            "number_of_igp_domains",
            "number_of_pevk_residues",
            "number_of_igd_domains",
        )
        for name in non_negative:
            check_range(self, name, 0.0, math.inf)
        check_range(self, "ecm_fraction", 0.0, 1.0, low_open=True, high_open=True)
        check_range(self, "pevk_actin_attachment_point", 0.0, 1.0)
        check_range(self, "titin_curves_attachment_point", 0.0, 1.0)
        check_range(self, "force_velocity_calibration_factor", 0.0, 1.0, low_open=True)
        check_range(
            self, "zero_force_length_norm", 0.0, 2.0 * self.myosin_half_length_norm + 0.5,
            low_open=True,
        )

    @property
    def titin_fixed_length_norm(self) -> float:
        """L^T12 + L^IgD,fixed, the rigid titin length in a half sarcomere, [ℓ_o]."""
        return self.t12_length_norm + self.igd_fixed_length_norm

    @property
    def force_length_offset_norm(self) -> float:
        """Δ^L = −2/k̃_o^X, the f^L calibration shift (spec §7.1), [ℓ_o]."""
        return -2.0 / self.crossbridge_stiffness_norm


@dataclass(frozen=True)
class ActivationParameters:
    """First-order activation dynamics constants (spec model.md §3).

    Attributes
    ----------
    activation_time_constant_s : float
        τ_A, [s].
    deactivation_time_constant_s : float
        τ_D, [s].
    minimum_activation : float
        Lower activation bound (0 for VEXAT), [-].
    """

    activation_time_constant_s: float
    deactivation_time_constant_s: float
    minimum_activation: float = 0.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            check_finite(self, name)
        check_range(self, "activation_time_constant_s", 0.0, math.inf, low_open=True)
        check_range(self, "deactivation_time_constant_s", 0.0, math.inf, low_open=True)
        check_range(self, "minimum_activation", 0.0, 1.0, high_open=True)


@dataclass(frozen=True)
class CurveSettings:
    """Inputs of the curve constructors that are not sarcomere geometry (spec §4.4–4.7).

    Attributes
    ----------
    fv_at_half_vmax : float
        f^V target at v̂ = −½ (Hill hyperbola), [f_o^M].
    fv_at_low_eccentric : float
        Eccentric asymptote intercept at v̂ = 0⁺, [f_o^M].
    fv_at_max_eccentric : float
        f^V at v̂ = 1, [f_o^M].
    fv_eccentric_curviness : float
        Raw curviness of the eccentric f^V segment.
    passive_length_zero_norm, passive_length_toe_norm : float
        f^PE slack and toe lengths, [ℓ_o].
    passive_force_toe_norm : float
        f^PE at the toe, [f_o^M].
    passive_k_zero, passive_k_low, passive_k_toe : float
        f^PE slopes at slack, (unused) low, and toe, [f_o^M/ℓ_o].
    passive_curviness : float
        Raw curviness of f^PE, ECM and titin curves.
    tendon_force_toe_norm : float
        f^T at the end of the toe, [f_o^M].
    tendon_curviness : float
        Raw curviness of f^T.
    tendon_stiffness_curviness : float
        Raw curviness of k̂^T (0.5² = 0.25).
    compressive_c : float
        Corner parameter of f^KE (used raw).
    active_force_length_curviness : float
        Raw curviness of f^L.
    """

    fv_at_half_vmax: float
    fv_at_low_eccentric: float
    fv_at_max_eccentric: float
    passive_length_zero_norm: float
    passive_length_toe_norm: float
    passive_k_toe: float
    passive_force_toe_norm: float = 1.0
    passive_k_zero: float = 0.0001220703125
    passive_k_low: float = 0.2
    passive_curviness: float = 0.75
    fv_eccentric_curviness: float = 0.9
    tendon_force_toe_norm: float = 2.0 / 3.0
    tendon_curviness: float = 0.5
    tendon_stiffness_curviness: float = 0.25
    compressive_c: float = 0.5
    active_force_length_curviness: float = 1.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            check_finite(self, name)
        check_range(self, "fv_at_half_vmax", 0.0, 0.45, low_open=True)
        check_range(self, "fv_at_max_eccentric", 1.0, math.inf, low_open=True)
        check_range(self, "fv_at_low_eccentric", 1.0, self.fv_at_max_eccentric, high_open=True)
        check_range(self, "passive_length_zero_norm", 0.0, math.inf, low_open=True)
        check_range(
            self, "passive_length_toe_norm", self.passive_length_zero_norm, math.inf,
            low_open=True,
        )
        check_range(self, "passive_force_toe_norm", 0.0, math.inf, low_open=True)
        width = self.passive_length_toe_norm - self.passive_length_zero_norm
        check_range(
            self, "passive_k_toe", self.passive_force_toe_norm / width, math.inf, low_open=True
        )
        check_range(self, "passive_k_zero", 0.0, math.inf, low_open=True)
        check_range(self, "passive_k_low", 0.0, math.inf, low_open=True)
        for name in (
            "passive_curviness",
            "fv_eccentric_curviness",
            "tendon_curviness",
            "tendon_stiffness_curviness",
            "compressive_c",
            "active_force_length_curviness",
        ):
            check_range(self, name, 0.0, 1.0)
        check_range(self, "tendon_force_toe_norm", 0.0, 1.0, low_open=True, high_open=True)
