"""Passive curves: fiber f^PE, ECM half curve, titin f1/f2 and the WLC extension (spec §4.5–4.6).

Lengths are normalised by ℓ_o (the ECM and titin curves take *half*-fiber lengths), forces by
f_o^M.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from vexatlab.curves.bezier import BezierCurve, corner_control_points, curviness_to_c

__all__ = [
    "PassiveCurveSettings",
    "TitinGeometry",
    "ecm_half_curve",
    "fiber_force_length_curve",
    "TitinReference",
    "titin_curves",
    "titin_domain_curves",
    "titin_reference",
    "WlcExtension",
    "wlc_extension",
    "wlc_force",
    "wlc_force_slope",
]


@dataclass(frozen=True)
class PassiveCurveSettings:
    """Shape of a passive force-length curve (``createFiberForceLengthCurve2021`` inputs).

    Attributes
    ----------
    length_zero_norm : float
        Length at which the curve leaves its small-slope foot (slack), [ℓ_o].
    length_toe_norm : float
        End of the toe region; linear beyond, [ℓ_o].
    force_toe_norm : float
        Force at the toe, [f_o^M].
    k_zero : float
        Slope at and below slack, [f_o^M/ℓ_o]; the curve passes through the origin below slack.
    k_low : float
        Accepted but unused by the construction (kept for the titin stiffness scaling).
    k_toe : float
        Slope at the toe, [f_o^M/ℓ_o].
    curviness : float
        Raw curviness k (0.75 → c = 0.7).
    """

    length_zero_norm: float
    length_toe_norm: float
    force_toe_norm: float
    k_zero: float
    k_low: float
    k_toe: float
    curviness: float = 0.75


def fiber_force_length_points(
    length_zero_norm: float,
    length_toe_norm: float,
    force_toe_norm: float,
    k_zero: float,
    k_toe: float,
    c: float,
) -> np.ndarray:
    """Control points (6, 2) of the one-segment passive curve (slack → toe)."""
    if not length_toe_norm > length_zero_norm:
        raise ValueError(
            f"length_toe_norm = {length_toe_norm!r} must exceed length_zero_norm = "
            f"{length_zero_norm!r}"
        )
    if not k_toe > force_toe_norm / (length_toe_norm - length_zero_norm):
        raise ValueError(
            f"k_toe = {k_toe!r} must exceed force_toe/(toe - zero) = "
            f"{force_toe_norm / (length_toe_norm - length_zero_norm)!r}"
        )
    return corner_control_points(
        length_zero_norm,
        k_zero * length_zero_norm,
        k_zero,
        length_toe_norm,
        force_toe_norm,
        k_toe,
        c,
    )


def fiber_force_length_curve(
    settings: PassiveCurveSettings, name: str = "fiber_force_length"
) -> BezierCurve:
    """Passive fiber force-length curve f^PE(ℓ̃^M) (``createFiberForceLengthCurve2021``).

    One corner segment from (ℓ_0, k_0 ℓ_0) with slope k_0 to (ℓ_toe, f_toe) with slope
    k_toe, c = 0.1 + 0.8·curviness; linear outside (through the origin below slack).
    """
    s = settings
    p = fiber_force_length_points(
        s.length_zero_norm,
        s.length_toe_norm,
        s.force_toe_norm,
        s.k_zero,
        s.k_toe,
        curviness_to_c(s.curviness),
    )
    return BezierCurve(
        p[None],
        name=name,
        x_end=(s.length_zero_norm, s.length_toe_norm),
        y_end=(s.k_zero * s.length_zero_norm, s.force_toe_norm),
        dydx_end=(s.k_zero, s.k_toe),
    )


def ecm_half_settings(settings: PassiveCurveSettings, ecm_fraction: float) -> PassiveCurveSettings:
    """Settings of the ECM half curve: lengths halved, force × P, slopes × 2P (spec §4.5)."""
    s = settings
    p = ecm_fraction
    return PassiveCurveSettings(
        length_zero_norm=0.5 * s.length_zero_norm,
        length_toe_norm=0.5 * s.length_toe_norm,
        force_toe_norm=p * s.force_toe_norm,
        k_zero=2.0 * p * s.k_zero,
        k_low=2.0 * p * s.k_low,
        k_toe=2.0 * p * s.k_toe,
        curviness=s.curviness,
    )


def ecm_half_curve(
    settings: PassiveCurveSettings, ecm_fraction: float, name: str = "ecm_half"
) -> BezierCurve:
    """ECM force-length curve in half-fiber coordinates, f^ECM_H(x_H) = P·f^PE(2 x_H).

    Built by the same construction with halved lengths and scaled forces/slopes
    (``createFittedMuscleCurves.m`` l.599–611); evaluated at ℓ^M/(2ℓ_o).
    """
    if not 0.0 <= ecm_fraction <= 1.0:
        raise ValueError(f"ecm_fraction = {ecm_fraction!r} is outside the allowed range [0, 1]")
    if ecm_fraction == 0.0:
        raise ValueError("ecm_fraction = 0.0: the ECM curve needs P in the range (0, 1]")
    return fiber_force_length_curve(ecm_half_settings(settings, ecm_fraction), name=name)


# ------------------------------------------------------------------------------------------
# Worm-like chain (§4.6)
# ------------------------------------------------------------------------------------------


def wlc_force(z: float, contour_length: float, scale: float) -> float:
    """WLC force B·(1/(4(1 − z/L)²) + z/L − ¼) at end-to-end extension z (L = contour)."""
    zl = z / contour_length
    t = 1.0 - zl
    return scale * (1.0 / (4.0 * t * t) + zl - 0.25)


def wlc_force_slope(z: float, contour_length: float, scale: float) -> float:
    """dF/dz of :func:`wlc_force`."""
    t = 1.0 - z / contour_length
    return scale * (1.0 / (2.0 * contour_length * t**3) + 1.0 / contour_length)


@dataclass(frozen=True)
class WlcExtension:
    """The worm-like-chain extension segment of a titin curve and its WLC model.

    Attributes
    ----------
    points : numpy.ndarray, shape (6, 2)
        Control points of the segment (x_toe, f_toe) → (x_fail, f_fail).
    offset_norm : float
        x_o, the toe tangent's x-intercept (WLC zero), [ℓ_o].
    contour_length_norm : float
        L = L_contour − x_o, the WLC contour length measured from x_o, [ℓ_o].
    scale : float
        B, the WLC force scale with f_W(x_toe) = f_toe, [f_o^M].
    x_fail, y_fail, k_fail : float
        End knot (f_W = failure force), its force and the WLC slope there.
    c : float
        Corner parameter from the reference's search (used raw).
    """

    points: np.ndarray
    offset_norm: float
    contour_length_norm: float
    scale: float
    x_fail: float
    y_fail: float
    k_fail: float
    c: float


@functools.lru_cache(maxsize=64)
def wlc_extension(
    length_toe_norm: float,
    force_toe_norm: float,
    k_toe: float,
    contour_length_norm: float,
    failure_force_norm: float,
    n_iterations: int = 10,
) -> WlcExtension:
    """Second (WLC) segment of a titin curve (``createWLCForceLengthCurve2022``, spec §4.6).

    The WLC offset is the toe tangent's x-intercept x_o = x_toe − f_toe/k_toe (spec §8 item
    21); the WLC scale B makes f_W(x_toe) = f_toe; x_fail solves f_W = ``failure_force_norm``
    (a bracketed root replaces the reference's clamped Newton, §8 item 16). The segment runs
    (x_toe, f_toe, k_toe) → (x_fail, f_fail, f_W'(x_fail)) with a corner parameter from the
    reference's 10-step search (start 0.5, step 0.25) matching f_W at the segment midpoint.

    Parameters
    ----------
    length_toe_norm, force_toe_norm, k_toe : float
        End knot of the linear titin segment, [ℓ_o], [f_o^M], [f_o^M/ℓ_o].
    contour_length_norm : float
        Titin segment contour length L_contour, [ℓ_o].
    failure_force_norm : float
        Force at which the WLC segment ends (2 × 5.14), [f_o^M].
    """
    x_o = length_toe_norm - force_toe_norm / k_toe
    length = contour_length_norm - x_o
    if not length > length_toe_norm - x_o:
        raise ValueError(
            f"contour_length_norm = {contour_length_norm!r} must exceed the toe length "
            f"{length_toe_norm!r}"
        )
    scale = force_toe_norm / wlc_force(length_toe_norm - x_o, length, 1.0)
    z_fail = brentq(
        lambda z: wlc_force(z, length, scale) - failure_force_norm,
        length_toe_norm - x_o,
        length * (1.0 - 1e-12),
        xtol=1e-15,
        rtol=4.0 * np.finfo(float).eps,
        maxiter=500,
    )
    x_fail = z_fail + x_o
    y_fail = wlc_force(z_fail, length, scale)
    k_fail = wlc_force_slope(z_fail, length, scale)
    x_mid = length_toe_norm + 0.5 * (x_fail - length_toe_norm)
    f_mid = wlc_force(x_mid - x_o, length, scale)

    def seg(c: float) -> np.ndarray:
        return corner_control_points(
            length_toe_norm, force_toe_norm, k_toe, x_fail, y_fail, k_fail, c
        )

    def err(c: float) -> float:
        return abs(BezierCurve(seg(c)[None])(x_mid) - f_mid)

    c_best = 0.5
    e_best = err(c_best)
    delta = 0.25
    for _ in range(n_iterations):
        c_left, c_right = c_best - delta, c_best + delta
        e_left, e_right = err(c_left), err(c_right)
        if e_left < e_right and e_left < e_best:
            c_best, e_best = c_left, e_left
        if e_right < e_left and e_right < e_best:
            c_best, e_best = c_right, e_right
        delta *= 0.5
    points = seg(c_best)
    points.setflags(write=False)  # shared through the lru_cache
    return WlcExtension(
        points=points,
        offset_norm=float(x_o),
        contour_length_norm=float(length),
        scale=float(scale),
        x_fail=float(x_fail),
        y_fail=float(y_fail),
        k_fail=float(k_fail),
        c=float(c_best),
    )


# ------------------------------------------------------------------------------------------
# Titin (§4.5)
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TitinGeometry:
    """Titin segment properties used to split the passive stiffness (all normalised by ℓ_o).

    Attributes
    ----------
    igp_stretch_rate, pevk_stretch_rate, igd_free_stretch_rate : float
        Elongation of each segment per unit sarcomere elongation (Trombitás, scaled).
    igp_contour_length_norm, pevk_contour_length_norm, igd_free_contour_length_norm : float
        Contour lengths, [ℓ_o].
    t12_length_norm, igd_fixed_length_norm : float
        Rigid Z-line→T12 length and the myosin-bound IgD length, [ℓ_o].
    attachment_point : float
        Fraction Q of the PEVK segment proximal to the titin-actin bond *as used to build the
        curves*.
    """

    igp_stretch_rate: float
    pevk_stretch_rate: float
    igd_free_stretch_rate: float
    igp_contour_length_norm: float
    pevk_contour_length_norm: float
    igd_free_contour_length_norm: float
    t12_length_norm: float
    igd_fixed_length_norm: float
    attachment_point: float


@dataclass(frozen=True)
class TitinReference:
    """Reference point of the titin curves (``createTitinCurves2022``, spec §4.5 steps 1–2, 5–6).

    Attributes
    ----------
    fiber_length_norm : float
        ℓ_ref with f^PE(ℓ_ref) = ½ f_toe, [ℓ_o].
    passive_stiffness : float
        k^PE(ℓ_ref), [f_o^M/ℓ_o].
    titin_stiffness : float
        Half-fiber titin stiffness k_Ti = 2 k^PE(ℓ_ref) − f^ECM_H'(ℓ_ref/2), [f_o^M/ℓ_o].
    titin_length_norm : float
        Elastic titin length ℓ_Ti,ref = ℓ_ref/2 − (L^IgD,fixed + L^T12), [ℓ_o].
    force_norm : float
        Titin force at the reference point, ½ f_toe (1 − P), [f_o^M].
    low_strain_width : float
        (w − 1/k_toe)/(1/k_toe) of the f^PE curve (w its toe width), [-].
    """

    fiber_length_norm: float
    passive_stiffness: float
    titin_stiffness: float
    titin_length_norm: float
    force_norm: float
    low_strain_width: float


def titin_reference(
    fiber_force_length: BezierCurve,
    settings: PassiveCurveSettings,
    ecm_half: BezierCurve,
    ecm_fraction: float,
    geometry: TitinGeometry,
    reference_force_fraction: float = 0.5,
) -> TitinReference:
    """The titin reference point shared by all titin segment curves (see :func:`titin_curves`)."""
    s = settings
    g = geometry
    l_ref = fiber_force_length.x_given_y(reference_force_fraction * s.force_toe_norm)
    k_pe = fiber_force_length(l_ref, der=1)
    width = s.length_toe_norm - s.length_zero_norm
    return TitinReference(
        fiber_length_norm=l_ref,
        passive_stiffness=k_pe,
        titin_stiffness=2.0 * k_pe - ecm_half(0.5 * l_ref, der=1),
        titin_length_norm=0.5 * l_ref - (g.igd_fixed_length_norm + g.t12_length_norm),
        force_norm=reference_force_fraction * s.force_toe_norm * (1.0 - ecm_fraction),
        low_strain_width=(width - 1.0 / s.k_toe) / (1.0 / s.k_toe),
    )


def _titin_segment(
    name: str,
    stiffness: float,
    length_ref_norm: float,
    ref: TitinReference,
    settings: PassiveCurveSettings,
    wlc_contour_length_norm: float | None = None,
    failure_force_norm: float = 5.14,
) -> BezierCurve:
    s = settings
    f_ref = ref.force_norm
    l_zero = length_ref_norm - (f_ref / stiffness) * (1.0 + ref.low_strain_width)
    k_zero = stiffness * s.k_zero / s.k_toe
    seg1 = fiber_force_length_points(
        l_zero, length_ref_norm, f_ref, k_zero, stiffness, curviness_to_c(s.curviness)
    )
    if wlc_contour_length_norm is not None:
        ext = wlc_extension(
            length_ref_norm, f_ref, stiffness, wlc_contour_length_norm, 2.0 * failure_force_norm
        )
        cp = np.stack([seg1, ext.points])
        x_end, y_end, k_end = ext.x_fail, ext.y_fail, ext.k_fail
    else:
        cp, x_end, y_end, k_end = seg1[None], length_ref_norm, f_ref, stiffness
    return BezierCurve(
        cp,
        name=name,
        x_end=(l_zero, x_end),
        y_end=(k_zero * l_zero, y_end),
        dydx_end=(k_zero, k_end),
    )


def titin_curves(
    fiber_force_length: BezierCurve,
    settings: PassiveCurveSettings,
    ecm_half: BezierCurve,
    ecm_fraction: float,
    geometry: TitinGeometry,
    use_wlc: bool = False,
    failure_force_norm: float = 5.14,
    reference_force_fraction: float = 0.5,
) -> tuple[BezierCurve, BezierCurve]:
    """Proximal (f1) and distal (f2) titin curves (``createTitinCurves2022``, spec §4.5).

    1. ℓ_ref solves f^PE(ℓ_ref) = ½·f_toe (the code's reference point, not 1).
    2. Half-fiber titin stiffness k_Ti = 2 f^PE'(ℓ_ref) − f^ECM_H'(ℓ_ref/2).
    3. Series split by stretch rates: A = s_D/s_P, k_D = k_Ti (A+1)/A, k_P = A k_D, with
       s_P = s_IgP + Q s_PEVK and s_D = (1−Q) s_PEVK + s_IgD (elastic IgD).
    4. ℓ_Ti,ref = ℓ_ref/2 − (L^IgD,fixed + L^T12), split in proportion to compliance.
    5. f_ref = ½ f_toe (1−P); slack ℓ_0 = ℓ_ref − (f_ref/k)(1 + w_low) with
       w_low = (w − 1/k_toe)/(1/k_toe), w the f^PE toe width.
    6. One corner segment (ℓ_0, k_0' ℓ_0, k_0') → (ℓ_ref, f_ref, k), k_0' = k k_0/k_toe,
       c = 0.1 + 0.8·curviness; linear beyond, or a WLC extension to the failure force
       2 × ``failure_force_norm`` (§4.6).

    Returns
    -------
    (BezierCurve, BezierCurve)
        f1(ℓ̃_1) and f2(ℓ̃_2) over half-fiber segment lengths, [ℓ_o] → [f_o^M].
    """
    g = geometry
    ref = titin_reference(
        fiber_force_length, settings, ecm_half, ecm_fraction, g, reference_force_fraction
    )
    q = g.attachment_point
    rate_p = g.igp_stretch_rate + q * g.pevk_stretch_rate
    rate_d = (1.0 - q) * g.pevk_stretch_rate + g.igd_free_stretch_rate
    contour_p = g.igp_contour_length_norm + q * g.pevk_contour_length_norm
    contour_d = (1.0 - q) * g.pevk_contour_length_norm + g.igd_free_contour_length_norm
    ratio = rate_d / rate_p
    k_d = ref.titin_stiffness * (ratio + 1.0) / ratio
    k_p = ratio * k_d
    l_p_ref = ref.titin_length_norm / (1.0 + k_p / k_d)
    l_d_ref = ref.titin_length_norm / (1.0 + k_d / k_p)
    return (
        _titin_segment("titin_proximal", k_p, l_p_ref, ref, settings,
                       contour_p if use_wlc else None, failure_force_norm),
        _titin_segment("titin_distal", k_d, l_d_ref, ref, settings,
                       contour_d if use_wlc else None, failure_force_norm),
    )


def titin_domain_curves(
    fiber_force_length: BezierCurve,
    settings: PassiveCurveSettings,
    ecm_half: BezierCurve,
    ecm_fraction: float,
    geometry: TitinGeometry,
    reference_force_fraction: float = 0.5,
    use_wlc: bool = False,
    failure_force_norm: float = 5.14,
) -> tuple[BezierCurve, BezierCurve, BezierCurve]:
    """IgP, PEVK and free-IgD titin curves (built by the reference, unused by the model).

    The half-fiber titin stiffness is split over the three series segments in inverse
    proportion to their stretch rates: k_i = k_Ti·Σs/s_i and ℓ_i,ref = ℓ_Ti,ref·s_i/Σs; each
    curve then follows the same construction as :func:`titin_curves`: linear beyond the toe,
    or with ``use_wlc`` a WLC extension (§4.6) to the failure force 2 × ``failure_force_norm``
    over the segment's own contour length (IgP, PEVK, free IgD), as ``createTitinCurves2022``
    builds them when ``flag_useWLCTitinModel = 1``.
    """
    g = geometry
    ref = titin_reference(
        fiber_force_length, settings, ecm_half, ecm_fraction, g, reference_force_fraction
    )
    rates = (g.igp_stretch_rate, g.pevk_stretch_rate, g.igd_free_stretch_rate)
    contours = (
        g.igp_contour_length_norm,
        g.pevk_contour_length_norm,
        g.igd_free_contour_length_norm,
    )
    total = sum(rates)
    return tuple(  # type: ignore[return-value]
        _titin_segment(
            name, ref.titin_stiffness * total / rate, ref.titin_length_norm * rate / total,
            ref, settings, contour if use_wlc else None, failure_force_norm,
        )
        for name, rate, contour in zip(
            ("titin_igp", "titin_pevk", "titin_igd"), rates, contours, strict=True
        )
    )
