"""Constructors for every muscle curve of the reference implementation (spec model.md §4.3–4.8).

Each constructor computes the knots, slopes and corner parameters from the parameter values by
the reference's construction rules and returns a :class:`~vexatlab.curves.bezier.BezierCurve`.
Nothing here is tabulated: the control-point tables of spec §4.9 are test oracles only.

All lengths are normalised (by the optimal fiber length ℓ_o, or by the tendon slack length for
the tendon curves), all forces by the maximum isometric force f_o^M, velocities by ℓ_o·v_max.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from vexatlab.curves.bezier import BezierCurve, curviness_to_c

#: The reference's "numerically non-zero" small number, eps**(1/4) = 1.220703125e-4.
SMALL_NONZERO = float(np.finfo(float).eps) ** 0.25

__all__ = [
    "SMALL_NONZERO",
    "active_force_length_curve",
    "active_force_length_knots",
    "calibrated_force_velocity_curve",
    "compressive_curve",
    "force_velocity_curve",
    "force_velocity_concentric_curviness",
    "force_velocity_hill_coefficients",
    "segment_second_derivative",
]


# ------------------------------------------------------------------------------------------
# Active force-length (§4.3)
# ------------------------------------------------------------------------------------------


def active_force_length_knots(
    actin_length_norm: float,
    myosin_half_length_norm: float,
    myosin_bare_half_length_norm: float,
    z_line_length_norm: float,
    zero_force_length_norm: float,
    shift_norm: float = 0.0,
) -> list[tuple[float, float, float]]:
    """Knots (x, y, dy/dx) of the 5-segment active force-length curve.

    Parameters
    ----------
    actin_length_norm, myosin_half_length_norm, myosin_bare_half_length_norm,
    z_line_length_norm : float
        Filament lengths normalised by the optimal sarcomere length (L^A, L^M/2, L_B/2, z).
    zero_force_length_norm : float
        Sarcomere length at which active force vanishes on the ascending limb (c0x), [ℓ_opt].
    shift_norm : float
        Offset added to the interior knots p1…p4 only (the Δ^L = −2/k̃_x calibration, §7.1),
        [ℓ_o]. The outer shoulder knots p0, p5 do not move.

    Returns
    -------
    list of (x, y, dy/dx)
        The six knots p0…p5.
    """
    lm = 2.0 * myosin_half_length_norm
    lb = 2.0 * myosin_bare_half_length_norm
    la = actin_length_norm
    z = z_line_length_norm
    c0 = (zero_force_length_norm, 0.0)
    overlap_inner = 2.0 * (la - 0.5 * lm - 0.5 * lb)
    overlap_outer = 2.0 * (lm - la)
    y1 = (overlap_inner * 0.5 + overlap_outer) / (lm - lb)
    c1 = (lm + 2.0 * z, y1)
    c2 = (1.0 - lb, 1.0)
    c3 = (1.0 + lb, 1.0)
    c4 = (2.0 * z + 2.0 * la + lm, 0.0)

    def mid(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float, float]:
        return (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), (b[1] - a[1]) / (b[0] - a[0]))

    p1, p2, p4 = mid(c0, c1), mid(c1, c2), mid(c3, c4)
    s = 0.125 * (c4[0] - c0[0])
    p0 = (c0[0] - 0.5 * s, 0.0, 0.0)
    p5 = (c4[0] + 0.5 * s, 0.0, 0.0)
    p3 = (1.0, 1.0, 0.0)
    inner = [(k[0] + shift_norm, k[1], k[2]) for k in (p1, p2, p3, p4)]
    return [p0, *inner, p5]


def active_force_length_curve(
    actin_length_norm: float,
    myosin_half_length_norm: float,
    myosin_bare_half_length_norm: float,
    z_line_length_norm: float,
    zero_force_length_norm: float,
    shift_norm: float = 0.0,
    curviness: float = 1.0,
    name: str = "active_force_length",
) -> BezierCurve:
    """Active force-length curve f^L (``createFiberActiveForceLengthCurve``, spec §4.3).

    Five corner segments through the midpoints of the filament-overlap polyline, with the
    polyline's slopes, zero value and zero slope at both shoulders, c = 0.1 + 0.8·curviness
    (0.9). With ``shift_norm = -2/k̃_x`` it is the Δ^L-calibrated curve (§7.1).

    Parameters
    ----------
    See :func:`active_force_length_knots`; ``curviness`` is the raw reference value k.

    Returns
    -------
    BezierCurve
        f^L(ℓ̃) over the normalised fiber (sarcomere) length, [f_o^M].
    """
    knots = active_force_length_knots(
        actin_length_norm,
        myosin_half_length_norm,
        myosin_bare_half_length_norm,
        z_line_length_norm,
        zero_force_length_norm,
        shift_norm,
    )
    return BezierCurve.from_knots(knots, curviness_to_c(curviness), name=name)


# ------------------------------------------------------------------------------------------
# Force-velocity (§4.4)
# ------------------------------------------------------------------------------------------


def force_velocity_hill_coefficients(fv_at_half_vmax: float) -> tuple[float, float]:
    """Coefficients (a, b) of the normalised Hill hyperbola y(w) = (b − a w)/(b + w).

    The hyperbola passes through (−1, 0), (0, 1) and (−½, ``fv_at_half_vmax``); w is the
    velocity normalised by v_max (negative = shortening).
    """
    w = -0.5
    v_c = -1.0
    a = -fv_at_half_vmax * w / (v_c * fv_at_half_vmax - v_c + w)
    return a, a * v_c


def _hill(a: float, b: float, w: float) -> float:
    return (b - a * w) / (b + w)


def _hill_slope(a: float, b: float, w: float) -> float:
    return (-a * (b + w) - (b - a * w)) / ((b + w) * (b + w))


@functools.lru_cache(maxsize=64)
def force_velocity_concentric_curviness(
    fv_at_half_vmax: float, n_iterations: int = 10, n_samples: int = 10
) -> float:
    """Corner parameter of the concentric f^V segments (reference search, spec §4.4 step 4).

    A single corner segment from (−0.8, y_Hill) to (0, 1) is compared with the Hill
    hyperbola; starting at c = 0.5 with step 0.25, each of ``n_iterations`` rounds tries c − h,
    then c + h, keeps a candidate only when its summed absolute error over ``n_samples`` samples
    w_j = −j/(n−1) (j = 0…n−1; the segment is extrapolated linearly below −0.8) is lower, and
    halves h. The first reference error uses w_j = −j/n, as the reference does.

    Returns
    -------
    float
        The corner parameter c (used directly, not through ``curviness_to_c``).
    """
    a, b = force_velocity_hill_coefficients(fv_at_half_vmax)
    x_near, x_iso = -0.8, 0.0
    y_near, dydx_near = _hill(a, b, x_near), _hill_slope(a, b, x_near)
    dydx_iso = _hill_slope(a, b, x_iso)

    def segment(c: float) -> BezierCurve:
        return BezierCurve.from_knots([(x_near, y_near, dydx_near), (x_iso, 1.0, dydx_iso)], c)

    def error(c: float, denominator: int) -> float:
        curve = segment(c)
        total = 0.0
        for j in range(n_samples):
            w = -j / denominator
            total += abs(curve(w) - (b - a * w) / (b + w))
        return total

    c_best = 0.5
    f_best = error(c_best, n_samples)
    h = 0.25
    for _ in range(n_iterations):
        c_left, c_right = c_best - h, c_best + h
        f_left = error(c_left, n_samples - 1)
        f_right = error(c_right, n_samples - 1)
        if abs(f_left) < abs(f_best):
            f_best, c_best = f_left, c_left
        if abs(f_right) < abs(f_best):
            f_best, c_best = f_right, c_right
        h *= 0.5
    return c_best


def force_velocity_curve(
    fv_at_half_vmax: float,
    fv_at_low_eccentric: float,
    fv_at_max_eccentric: float,
    eccentric_curviness: float = 0.9,
    small_nonzero: float = SMALL_NONZERO,
    concentric_c: float | None = None,
    name: str = "force_velocity",
) -> BezierCurve:
    """Force-velocity curve f^V(v̂) (``createFiberForceVelocityCurve``, spec §4.4).

    Parameters
    ----------
    fv_at_half_vmax : float
        Target f^V at v̂ = −½ used to fit the Hill hyperbola, [f_o^M] (cat 0.126).
    fv_at_low_eccentric : float
        Intercept at v̂ = 0⁺ of the eccentric asymptote, [f_o^M] (cat 1.40); it only sets the
        terminal eccentric slope.
    fv_at_max_eccentric : float
        f^V at v̂ = +1, [f_o^M] (cat 1.55).
    eccentric_curviness : float
        Raw curviness of the eccentric segment (0.9 → c = 0.82).
    small_nonzero : float
        Value at v̂ = −1 (its slope there is a tenth of it).
    concentric_c : float, optional
        Corner parameter of the two concentric segments; default: the reference search
        :func:`force_velocity_concentric_curviness`.

    Returns
    -------
    BezierCurve
        Three segments over v̂ ∈ [−1, 1] (v̂ = v/v_max, negative = shortening), [f_o^M].
    """
    if not 0.0 < fv_at_half_vmax <= 0.45:
        raise ValueError(
            f"fv_at_half_vmax = {fv_at_half_vmax!r} is outside the allowed range (0, 0.45]"
        )
    if not fv_at_max_eccentric > 1.0:
        raise ValueError(
            f"fv_at_max_eccentric = {fv_at_max_eccentric!r}; allowed range (1, inf)"
        )
    if not fv_at_max_eccentric > fv_at_low_eccentric:
        raise ValueError(
            f"fv_at_low_eccentric = {fv_at_low_eccentric!r} must be below "
            f"fv_at_max_eccentric = {fv_at_max_eccentric!r}"
        )
    a, b = force_velocity_hill_coefficients(fv_at_half_vmax)
    x_near = -0.8
    y_near, dydx_near = _hill(a, b, x_near), _hill_slope(a, b, x_near)
    dydx_iso = _hill_slope(a, b, 0.0)
    c_conc = (
        force_velocity_concentric_curviness(fv_at_half_vmax)
        if concentric_c is None
        else concentric_c
    )
    dydx_ecc = (fv_at_max_eccentric - fv_at_low_eccentric) / 1.0
    knots = [
        (-1.0, small_nonzero, small_nonzero / 10.0),
        (x_near, y_near, dydx_near),
        (0.0, 1.0, dydx_iso),
        (1.0, fv_at_max_eccentric, dydx_ecc),
    ]
    return BezierCurve.from_knots(
        knots, [c_conc, c_conc, curviness_to_c(eccentric_curviness)], name=name
    )


def calibrated_force_velocity_curve(
    force_velocity: BezierCurve,
    calibration_factor: float,
    name: str = "force_velocity_calibrated",
) -> BezierCurve:
    """The s^V-calibrated copy: x scaled by ``calibration_factor`` (0.95), so
    fV_cal(x) = fV(x / s^V) (``createFittedMuscleCurves.m`` l.287–301, spec §4.4, §7.2)."""
    cp = np.array(force_velocity.control_points)
    cp[:, :, 0] *= calibration_factor
    x0, x1 = force_velocity.x_end
    d0, d1 = force_velocity.dydx_end
    return BezierCurve(
        cp,
        name=name,
        x_end=(x0 * calibration_factor, x1 * calibration_factor),
        y_end=force_velocity.y_end,
        dydx_end=(d0 / calibration_factor, d1 / calibration_factor),
    )


# ------------------------------------------------------------------------------------------
# Compressive element (§4.8)
# ------------------------------------------------------------------------------------------


def compressive_curve(
    minimum_length_along_tendon_norm: float,
    pennation_angle_rad: float,
    curviness_c: float = 0.5,
    name: str = "compressive",
) -> BezierCurve:
    """Compressive element f^KE(ℓ^M cos α/ℓ_o) (``createCompressiveForceLengthCurve2022``).

    One corner segment from (x_L, 1) with slope −5/(x_R − x_L) to (x_R, 0) with slope 0,
    x_L = ℓ_AT,min/ℓ_o and x_R = x_L + cos(α_o)/10; the corner parameter 0.5 is used raw
    (spec §8 item 14).
    """
    x_left = minimum_length_along_tendon_norm
    x_right = x_left + math.cos(pennation_angle_rad) / 10.0
    slope = 5.0 * (0.0 - 1.0) / (x_right - x_left)
    return BezierCurve.from_knots([(x_left, 1.0, slope), (x_right, 0.0, 0.0)], curviness_c, name)


def segment_second_derivative(curve: BezierCurve, segment: int, u: float) -> float:
    """d²y/dx² of one segment of ``curve`` at the Bézier parameter u (no extrapolation)."""
    from math import comb

    p = np.asarray(curve.control_points)[segment]

    def bern(pts: np.ndarray, t: float) -> float:
        n = len(pts) - 1
        return float(sum(comb(n, i) * t**i * (1 - t) ** (n - i) * pts[i] for i in range(n + 1)))

    dx = bern(5.0 * np.diff(p[:, 0]), u)
    dy = bern(5.0 * np.diff(p[:, 1]), u)
    ddx = bern(20.0 * np.diff(p[:, 0], n=2), u)
    ddy = bern(20.0 * np.diff(p[:, 1], n=2), u)
    return (ddy / dx - dy * ddx / (dx * dx)) / dx
