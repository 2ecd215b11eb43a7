"""Tendon force-length f^T and the tendon stiffness (damping) curve k̂^T (spec §4.7).

Lengths are normalised by the tendon slack length ℓ_s^T, forces by f_o^M.
"""

from __future__ import annotations

from vexatlab.curves.bezier import BezierCurve, curviness_to_c
from vexatlab.curves.muscle_curves import SMALL_NONZERO, segment_second_derivative

__all__ = ["tendon_force_length_curve", "tendon_stiffness_curve"]


def tendon_force_length_curve(
    strain_at_one_norm_force: float,
    force_toe_norm: float = 2.0 / 3.0,
    curviness: float = 0.5,
    small_nonzero: float = SMALL_NONZERO,
    name: str = "tendon_force_length",
) -> BezierCurve:
    """Tendon force-length curve f^T(ℓ̃^T) (``createTendonForceLengthCurve2021``).

    k_iso = 1.375/e_o (per tendon strain), x_toe = (f_toe − 1)/k_iso + 1 + e_o. One corner
    segment (1, y_0) with slope y_0/10 → (x_toe, f_toe) with slope k_iso, c = 0.1 + 0.8·0.5;
    linear beyond, so f^T(1 + e_o) = 1.

    Parameters
    ----------
    strain_at_one_norm_force : float
        Tendon strain e_o at which f^T = 1 (cat 0.0458333 = 1.375/30).
    force_toe_norm : float
        Force at the end of the toe region, [f_o^M].
    """
    if not strain_at_one_norm_force > 0.0:
        raise ValueError(
            f"strain_at_one_norm_force = {strain_at_one_norm_force!r}; allowed range (0, inf)"
        )
    if not 0.0 < force_toe_norm < 1.0:
        raise ValueError(f"force_toe_norm = {force_toe_norm!r}; allowed range (0, 1)")
    e_o = strain_at_one_norm_force
    k_iso = 1.375 / e_o
    x_toe = (force_toe_norm - 1.0) / k_iso + 1.0 + e_o
    knots = [(1.0, small_nonzero, small_nonzero / 10.0), (x_toe, force_toe_norm, k_iso)]
    return BezierCurve.from_knots(knots, curviness_to_c(curviness), name=name)


def tendon_stiffness_curve(
    tendon_force_length: BezierCurve,
    curviness: float = 0.25,
    name: str = "tendon_stiffness",
) -> BezierCurve:
    """Tendon stiffness curve k̂^T(ℓ̃^T) used for tendon damping (``createTendonStiffnessCurve2021``).

    The knots are the segment starts of f^T plus its end; the values are f^T'(x) and the end
    slopes f^T''(x) (≈ 0, evaluated on the segments), c = 0.1 + 0.8·0.25 = 0.3. The result is a
    smooth S from ≈0 to k_iso that is *not* f^T' inside the toe (spec §4.7, §8 item 10).
    """
    cp = tendon_force_length.control_points
    n = cp.shape[0]
    knots = []
    for i in range(n + 1):
        seg, u = (i, 0.0) if i < n else (n - 1, 1.0)
        x = float(cp[seg, 0 if u == 0.0 else 5, 0])
        p = cp[seg]
        dydx = (
            (p[1, 1] - p[0, 1]) / (p[1, 0] - p[0, 0])
            if u == 0.0
            else (p[5, 1] - p[4, 1]) / (p[5, 0] - p[4, 0])
        )
        knots.append((x, float(dydx), segment_second_derivative(tendon_force_length, seg, u)))
    return BezierCurve.from_knots(knots, curviness_to_c(curviness), name=name)

