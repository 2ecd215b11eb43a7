"""Tabulate a parameter set's curves (long format) and the passive titin + ECM decomposition."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from vexatlab.params.muscle import MuscleParameters

#: x and y quantity/unit of each curve (for axis labels and the manifest).
CURVE_AXES: dict[str, tuple[str, str]] = {
    "active_force_length": ("fiber length ℓ^M/ℓ_o^M [-]", "active force f^L [f_o^M]"),
    "active_force_length_calibrated": (
        "fiber length ℓ^M/ℓ_o^M [-]",
        "active force f^L (Δ^L-calibrated) [f_o^M]",
    ),
    "force_velocity": ("fiber velocity v^M/(ℓ_o^M v_max) [-]", "force-velocity f^V [-]"),
    "force_velocity_calibrated": (
        "fiber velocity v^M/(ℓ_o^M v_max) [-]",
        "force-velocity f^V (s^V-calibrated) [-]",
    ),
    "force_velocity_inverse": ("force-velocity f^V [-]", "fiber velocity v^M/(ℓ_o^M v_max) [-]"),
    "fiber_force_length": ("fiber length ℓ^M/ℓ_o^M [-]", "passive force f^PE [f_o^M]"),
    "ecm_half": ("half fiber length ℓ^M/(2ℓ_o^M) [-]", "ECM force f^ECM [f_o^M]"),
    "titin_proximal": ("titin segment 1 length ℓ^1/ℓ_o^M [-]", "titin force f^1 [f_o^M]"),
    "titin_distal": ("titin segment 2 length ℓ^2/ℓ_o^M [-]", "titin force f^2 [f_o^M]"),
    "tendon_force_length": ("tendon length ℓ^T/ℓ_s^T [-]", "tendon force f^T [f_o^M]"),
    "tendon_stiffness": ("tendon length ℓ^T/ℓ_s^T [-]", "tendon stiffness k̂^T [f_o^M/ℓ_s^T]"),
    "compressive": ("fiber length along tendon ℓ^M cos α/ℓ_o^M [-]", "compressive f^KE [f_o^M]"),
}


def curve_domain(
    x_end: tuple[float, float], n_points: int = 401, margin: float = 0.1
) -> np.ndarray:
    """``n_points`` evenly spaced x over [x_end] widened by ``margin`` × its width each side."""
    lo, hi = sorted(x_end)
    w = hi - lo
    return np.linspace(lo - margin * w, hi + margin * w, n_points)


def tabulate_curves(p: MuscleParameters, n_points: int = 401) -> pd.DataFrame:
    """Long-format table ``curve, x, value, slope`` of every curve of ``p``.

    Each curve is sampled at ``n_points`` points over its knot domain and 10 % beyond (into
    the linear extrapolation) on each side. For an OpenSim muscle (a set with an ``[opensim]``
    table) only the curves it has (:data:`vexatlab.curves.opensim_curves.OPENSIM_CURVE_NAMES`).
    """
    frames = []
    names = list(p.curves)
    if getattr(p, "opensim", None) is not None:
        from vexatlab.curves.opensim_curves import OPENSIM_CURVE_NAMES

        names = list(OPENSIM_CURVE_NAMES)  # an OpenSim muscle's own curves only
    for name in names:
        curve = p.curves[name]
        x = curve_domain(curve.x_end, n_points)
        frames.append(
            pd.DataFrame({"curve": name, "x": x, "value": curve(x), "slope": curve(x, der=1)})
        )
    return pd.concat(frames, ignore_index=True)


def passive_decomposition(p: MuscleParameters, n_points: int = 200) -> pd.DataFrame:
    """Passive fiber force split into ECM and titin (paper Fig. 3 style), vs fiber length.

    For a titin force f, the two series segments have lengths ℓ^1 = f1⁻¹(f), ℓ^2 = f2⁻¹(f),
    so the fiber length is ℓ̃^M = 2(ℓ^1 + ℓ^2 + L^T12 + L^IgD). The ECM force there is
    f^ECM_H(ℓ̃^M/2) and the sum is compared with f^PE(ℓ̃^M).

    Returns
    -------
    pandas.DataFrame
        Columns ``fiber_length_norm, titin_force_norm, ecm_force_norm, total_force_norm,
        fiber_force_length_norm, titin_proximal_length_norm, titin_distal_length_norm``.
    """
    c = p.curves
    f1, f2 = c["titin_proximal"], c["titin_distal"]
    f_max = 1.5 * c["fiber_force_length"].y_end[1] * (1.0 - p.sarcomere.ecm_fraction)
    forces = np.linspace(max(f1.y_end[0], f2.y_end[0]) * 1.001, f_max, n_points)
    l1 = np.array([f1.x_given_y(float(f)) for f in forces])
    l2 = np.array([f2.x_given_y(float(f)) for f in forces])
    lm = 2.0 * (l1 + l2 + p.sarcomere.titin_fixed_length_norm)
    ecm = c["ecm_half"](0.5 * lm)
    return pd.DataFrame(
        {
            "fiber_length_norm": lm,
            "titin_force_norm": forces,
            "ecm_force_norm": ecm,
            "total_force_norm": forces + ecm,
            "fiber_force_length_norm": c["fiber_force_length"](lm),
            "titin_proximal_length_norm": l1,
            "titin_distal_length_norm": l2,
        }
    )
