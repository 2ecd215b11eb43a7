"""OpenSim's Millard 2012 curve families, built from the properties an ``.osim`` file carries.

OpenSim 4 (``opensim-org/opensim-core``, commit 0435b08) builds the four curves of a
``Millard2012EquilibriumMuscle`` from a handful of properties each, with its own rules:

=================================  ====================================================
OpenSim class                      construction (``SmoothSegmentedFunctionFactory.cpp``)
=================================  ====================================================
``ActiveForceLengthCurve``         ``createFiberActiveForceLengthCurve``, 5 segments
``ForceVelocityCurve``             ``createFiberForceVelocityCurve``, 4 segments
``ForceVelocityInverseCurve``      the same knots with x and y swapped
``FiberForceLengthCurve``          ``createFiberForceLengthCurve``, 2 segments
``TendonForceLengthCurve``         ``createTendonForceLengthCurve``, 2 segments
=================================  ====================================================

Every segment is a quintic Bézier "corner" (``SegmentedQuinticBezierToolkit::
calcQuinticBezierCornerControlPoints``). OpenSim's corner rule is not the 2023 reference's
(:func:`vexatlab.curves.bezier.corner_control_points`): OpenSim doubles the two inner points
(P1 = P2 = P0 + c (C − P0), P3 = P4 = P5 + c (C − P5), C the tangents' intersection), where the
reference spreads them along the tangents. The curves here are ordinary
:class:`~vexatlab.curves.bezier.BezierCurve` objects, so the simulator evaluates them with the
same compiled kernel as every other curve.

The property classes carry OpenSim's names and class defaults; the optional properties of the
fibre and tendon curves are "all set or all empty", and when empty OpenSim fills in fitted
values (``ensureCurveUpToDate``), which :meth:`FiberForceLengthCurve.in_use` and
:meth:`TendonForceLengthCurve.in_use` reproduce.

The ``Millard2012EquilibriumMuscle`` adjusts some curve properties when it is finalised
(``extendFinalizeFromProperties``): with fibre damping, or a rigid tendon, the active curve's
minimum value and both force-velocity slopes at v_max become 0; with an elastic tendon and no
damping the minimum value is raised to at least 0.1 and the slopes at v_max to at least half the
near-v_max slopes. :func:`millard2012_effective_properties` applies those rules and says which
it applied.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vexatlab.curves.bezier import BezierCurve

__all__ = [
    "MIN_NONZERO_DAMPING",
    "OPENSIM_CURVE_NAMES",
    "ActiveForceLengthCurve",
    "FiberForceLengthCurve",
    "ForceVelocityCurve",
    "TendonForceLengthCurve",
    "millard2012_effective_properties",
    "opensim_corner_control_points",
    "scale_curviness",
]

#: The curves an OpenSim Millard muscle has, by the keys of ``MuscleParameters.curves`` (its
#: other keys, the titin, ECM, calibrated and compressive curves, are the VEXAT model's).
OPENSIM_CURVE_NAMES = (
    "active_force_length",
    "force_velocity",
    "force_velocity_inverse",
    "fiber_force_length",
    "tendon_force_length",
)
#: Below this fibre damping OpenSim's Millard muscle switches to the undamped model
#: (``MIN_NONZERO_DAMPING_COEFFICIENT``, Millard2012EquilibriumMuscle.cpp l. 33).
MIN_NONZERO_DAMPING = 0.001
_ROOT_EPS = math.sqrt(float(np.finfo(float).eps))


def scale_curviness(curviness: float) -> float:
    """OpenSim's map of a user curviness in [0, 1] to the corner parameter 0.1 + 0.8 k."""
    return 0.1 + 0.8 * curviness


def opensim_corner_control_points(
    x0: float, y0: float, dydx0: float, x1: float, y1: float, dydx1: float, c: float
) -> np.ndarray:
    """The six control points of one OpenSim quintic Bézier corner.

    Parameters
    ----------
    x0, y0, dydx0, x1, y1, dydx1 : float
        End knots and the slopes there.
    c : float
        Corner parameter in [0, 1] (already scaled, see :func:`scale_curviness`).

    Returns
    -------
    numpy.ndarray, shape (6, 2)
        P0..P5 as (x, y) rows, with P1 = P2 and P3 = P4.

    Raises
    ------
    ValueError
        If ``c`` is outside [0, 1], or the two tangents do not meet in a C-shaped corner
        (OpenSim's own check: the chord must be longer than either knot's distance to the
        tangents' intersection).
    """
    if not 0.0 <= c <= 1.0:
        raise ValueError(f"corner parameter c = {c!r} is outside the allowed range [0, 1]")
    if abs(dydx0 - dydx1) > _ROOT_EPS:
        xc = (y1 - y0 - x1 * dydx1 + x0 * dydx0) / (dydx0 - dydx1)
    else:
        xc = 0.5 * (x1 + x0)
    yc = (xc - x1) * dydx1 + y1
    a = (xc - x0) ** 2 + (yc - y0) ** 2
    b = (xc - x1) ** 2 + (yc - y1) ** 2
    chord = (x1 - x0) ** 2 + (y1 - y0) ** 2
    if not (chord > a and chord > b):
        raise ValueError(
            f"the tangents at ({x0!r}, {y0!r}) slope {dydx0!r} and ({x1!r}, {y1!r}) slope "
            f"{dydx1!r} do not form a C-shaped corner"
        )
    x0m, y0m = x0 + c * (xc - x0), y0 + c * (yc - y0)
    x1m, y1m = x1 + c * (xc - x1), y1 + c * (yc - y1)
    return np.array([(x0, y0), (x0m, y0m), (x0m, y0m), (x1m, y1m), (x1m, y1m), (x1, y1)])


def _chain(knots, c, name, y_end=None, dydx_end=None) -> BezierCurve:
    segments = [
        opensim_corner_control_points(*knots[i], *knots[i + 1], c[i] if np.ndim(c) else c)
        for i in range(len(knots) - 1)
    ]
    return BezierCurve(
        np.array(segments),
        name=name,
        x_end=(knots[0][0], knots[-1][0]),
        y_end=y_end if y_end is not None else (knots[0][1], knots[-1][1]),
        dydx_end=dydx_end if dydx_end is not None else (knots[0][2], knots[-1][2]),
    )


def _require(ok: bool, cls: str, field_name: str, value: float, allowed: str) -> None:
    if not ok:
        raise ValueError(f"{cls}.{field_name} = {value!r} is outside the allowed range {allowed}")


@dataclass(frozen=True)
class ActiveForceLengthCurve:
    """OpenSim ``ActiveForceLengthCurve`` properties (normalised fibre lengths ℓ/ℓo).

    The curve rises from ``minimum_value`` at ``min_norm_active_fiber_length`` through a
    shallow ascending limb of slope ``shallow_ascending_slope`` after
    ``transition_norm_fiber_length``, peaks at 1 at ℓo and falls back to ``minimum_value`` at
    ``max_norm_active_fiber_length``; it is flat outside. OpenSim builds it with curviness 1.
    """

    min_norm_active_fiber_length: float = 0.47 - 0.0259
    transition_norm_fiber_length: float = 0.73
    max_norm_active_fiber_length: float = 1.8123
    shallow_ascending_slope: float = 0.8616
    minimum_value: float = 0.1

    def __post_init__(self) -> None:
        cls = type(self).__name__
        x0 = self.min_norm_active_fiber_length
        x1 = self.transition_norm_fiber_length
        x3 = self.max_norm_active_fiber_length
        _require(x0 >= 0.0, cls, "min_norm_active_fiber_length", x0, "[0, inf)")
        _require(x1 > x0 + _ROOT_EPS and 1.0 > x1 + _ROOT_EPS, cls,
                 "transition_norm_fiber_length", x1,
                 f"(min_norm_active_fiber_length = {x0!r}, 1)")  # fmt: skip
        _require(x3 > 1.0 + _ROOT_EPS, cls, "max_norm_active_fiber_length", x3, "(1, inf)")
        _require(self.minimum_value >= 0.0, cls, "minimum_value", self.minimum_value, "[0, 1)")
        upper = (1.0 - self.minimum_value) / (1.0 - x1)
        _require(0.0 <= self.shallow_ascending_slope < upper, cls, "shallow_ascending_slope",
                 self.shallow_ascending_slope, f"[0, {upper!r})")  # fmt: skip

    def curve(self, name: str = "active_force_length") -> BezierCurve:
        """The curve, as ``SmoothSegmentedFunctionFactory::createFiberActiveForceLengthCurve``
        builds it with x2 = 1 and curviness 1."""
        x0 = self.min_norm_active_fiber_length
        x1 = self.transition_norm_fiber_length
        x2 = 1.0
        x3 = self.max_norm_active_fiber_length
        ylow = self.minimum_value
        dydx = self.shallow_ascending_slope
        c = scale_curviness(1.0)
        x_delta = 0.05 * x2
        xs = x2 - x_delta
        y0 = 0.0
        y1 = 1.0 - dydx * (xs - x1)
        dydx01 = 1.25 * (y1 - y0) / (x1 - x0)
        x01, y01 = x0 + 0.5 * (x1 - x0), y0 + 0.5 * (y1 - y0)
        x1s, y1s = x1 + 0.5 * (xs - x1), y1 + 0.5 * (1.0 - y1)
        y2, y3 = 1.0, 0.0
        x23 = (x2 + x_delta) + 0.5 * (x3 - (x2 + x_delta))
        y23 = y2 + 0.5 * (y3 - y2)
        dydx23 = (y3 - y2) / ((x3 - x_delta) - (x2 + x_delta))
        knots = [(x0, ylow, 0.0), (x01, y01, dydx01), (x1s, y1s, dydx), (x2, y2, 0.0),
                 (x23, y23, dydx23), (x3, ylow, 0.0)]  # fmt: skip
        return _chain(knots, c, name, y_end=(ylow, ylow), dydx_end=(0.0, 0.0))


@dataclass(frozen=True)
class ForceVelocityCurve:
    """OpenSim ``ForceVelocityCurve`` properties (normalised fibre velocity v/v_max, from −1,
    shortening at v_max, to +1).

    The same properties, with OpenSim's other defaults (slopes at v_max 0.1), are a
    ``ForceVelocityInverseCurve``; see :meth:`inverse_curve`.
    """

    concentric_slope_at_vmax: float = 0.0
    concentric_slope_near_vmax: float = 0.25
    isometric_slope: float = 5.0
    eccentric_slope_at_vmax: float = 0.0
    eccentric_slope_near_vmax: float = 0.15
    max_eccentric_velocity_force_multiplier: float = 1.4
    concentric_curviness: float = 0.6
    eccentric_curviness: float = 0.9

    def __post_init__(self) -> None:
        cls = type(self).__name__
        fmax = self.max_eccentric_velocity_force_multiplier
        _require(fmax > 1.0, cls, "max_eccentric_velocity_force_multiplier", fmax, "(1, inf)")
        dc, dnc = self.concentric_slope_at_vmax, self.concentric_slope_near_vmax
        _require(0.0 <= dc < 1.0, cls, "concentric_slope_at_vmax", dc, "[0, 1)")
        _require(dc < dnc <= 1.0, cls, "concentric_slope_near_vmax", dnc,
                 f"(concentric_slope_at_vmax = {dc!r}, 1]")  # fmt: skip
        _require(self.isometric_slope > 1.0, cls, "isometric_slope", self.isometric_slope,
                 "(1, inf)")  # fmt: skip
        de, dne = self.eccentric_slope_at_vmax, self.eccentric_slope_near_vmax
        _require(
            0.0 <= de < fmax - 1.0,
            cls,
            "eccentric_slope_at_vmax",
            de,
            f"[0, max_eccentric_velocity_force_multiplier - 1 = {fmax - 1.0!r})",
        )
        _require(de <= dne < fmax - 1.0, cls, "eccentric_slope_near_vmax", dne,
                 f"[eccentric_slope_at_vmax = {de!r}, {fmax - 1.0!r})")  # fmt: skip
        for f in ("concentric_curviness", "eccentric_curviness"):
            _require(0.0 <= getattr(self, f) <= 1.0, cls, f, getattr(self, f), "[0, 1]")

    def _knots(self):
        fmax = self.max_eccentric_velocity_force_multiplier
        dc, dnc = self.concentric_slope_at_vmax, self.concentric_slope_near_vmax
        de, dne = self.eccentric_slope_at_vmax, self.eccentric_slope_near_vmax
        xc, yc, x_near_c = -1.0, 0.0, -0.9
        y_near_c = yc + 0.5 * dnc * (x_near_c - xc) + 0.5 * dc * (x_near_c - xc)
        xe, ye, x_near_e = 1.0, fmax, 0.9
        y_near_e = ye + 0.5 * dne * (x_near_e - xe) + 0.5 * de * (x_near_e - xe)
        knots = [(xc, yc, dc), (x_near_c, y_near_c, dnc), (0.0, 1.0, self.isometric_slope),
                 (x_near_e, y_near_e, dne), (xe, ye, de)]  # fmt: skip
        cc = scale_curviness(self.concentric_curviness)
        ce = scale_curviness(self.eccentric_curviness)
        return knots, [cc, cc, ce, ce]

    def curve(self, name: str = "force_velocity") -> BezierCurve:
        """f^V(v/v_max), as ``createFiberForceVelocityCurve`` builds it."""
        knots, c = self._knots()
        return _chain(knots, c, name)

    def inverse_curve(self, name: str = "force_velocity_inverse") -> BezierCurve:
        """v/v_max(f^V), as ``createFiberForceVelocityInverseCurve`` builds it from these
        properties (which then need slopes at v_max above 0)."""
        for f in ("concentric_slope_at_vmax", "eccentric_slope_at_vmax"):
            _require(getattr(self, f) > 0.0, "ForceVelocityInverseCurve", f, getattr(self, f),
                     "(0, ...) (the inverse curve needs finite end slopes)")  # fmt: skip
        return self.curve(name=name).inverse(name=name)


@dataclass(frozen=True)
class FiberForceLengthCurve:
    """OpenSim ``FiberForceLengthCurve`` properties (fibre strain ℓ/ℓo − 1).

    ``stiffness_at_low_force``, ``stiffness_at_one_norm_force`` and ``curviness`` are optional
    in OpenSim: all three given, or all three None (OpenSim then uses 0.2, 2/(e1 − e0), 0.75).
    """

    strain_at_zero_force: float = 0.0
    strain_at_one_norm_force: float = 0.7
    stiffness_at_low_force: float | None = None
    stiffness_at_one_norm_force: float | None = None
    curviness: float | None = None

    def in_use(self) -> tuple[float, float, float]:
        """(stiffness at low force, stiffness at one normalised force, curviness) as OpenSim
        uses them."""
        optional = (self.stiffness_at_low_force, self.stiffness_at_one_norm_force,
                    self.curviness)  # fmt: skip
        if all(v is None for v in optional):
            e0, e1 = self.strain_at_zero_force, self.strain_at_one_norm_force
            return 0.2, 2.0 / (e1 - e0), 0.75
        if any(v is None for v in optional):
            raise ValueError(
                "FiberForceLengthCurve: stiffness_at_low_force, stiffness_at_one_norm_force and "
                f"curviness must be all set or all empty; got {optional!r}"
            )
        return optional  # type: ignore[return-value]

    def __post_init__(self) -> None:
        cls = type(self).__name__
        e0, e1 = self.strain_at_zero_force, self.strain_at_one_norm_force
        _require(e1 > e0, cls, "strain_at_one_norm_force", e1,
                 f"(strain_at_zero_force = {e0!r}, inf)")  # fmt: skip
        k_low, k_iso, curviness = self.in_use()
        _require(k_iso > 1.0 / (e1 - e0), cls, "stiffness_at_one_norm_force", k_iso,
                 f"(1/(e1 - e0) = {1.0 / (e1 - e0)!r}, inf)")  # fmt: skip
        _require(0.0 < k_low < 1.0 / (e1 - e0), cls, "stiffness_at_low_force", k_low,
                 f"(0, {1.0 / (e1 - e0)!r})")  # fmt: skip
        _require(0.0 <= curviness <= 1.0, cls, "curviness", curviness, "[0, 1]")

    def curve(self, name: str = "fiber_force_length") -> BezierCurve:
        """f^PE(ℓ/ℓo), as ``createFiberForceLengthCurve`` builds it."""
        k_low, k_iso, curviness = self.in_use()
        c = scale_curviness(curviness)
        x_zero = 1.0 + self.strain_at_zero_force
        x_iso = 1.0 + self.strain_at_one_norm_force
        delta = min(0.1 * (1.0 / k_iso), 0.1 * (x_iso - x_zero))
        x_low = x_zero + delta
        x_foot = x_zero + 0.5 * (x_low - x_zero)
        y_low = k_low * (x_low - x_foot)
        knots = [(x_zero, 0.0, 0.0), (x_low, y_low, k_low), (x_iso, 1.0, k_iso)]
        return _chain(knots, c, name)


@dataclass(frozen=True)
class TendonForceLengthCurve:
    """OpenSim ``TendonForceLengthCurve`` properties (normalised tendon length ℓ/ℓsT).

    ``stiffness_at_one_norm_force``, ``norm_force_at_toe_end`` and ``curviness`` are optional:
    all three given, or all three None (OpenSim then uses 1.375/e0, 2/3, 0.5).
    """

    strain_at_one_norm_force: float = 0.049
    stiffness_at_one_norm_force: float | None = None
    norm_force_at_toe_end: float | None = None
    curviness: float | None = None

    def in_use(self) -> tuple[float, float, float]:
        """(stiffness at one normalised force, force at the toe's end, curviness) in use."""
        optional = (self.stiffness_at_one_norm_force, self.norm_force_at_toe_end,
                    self.curviness)  # fmt: skip
        if all(v is None for v in optional):
            return 1.375 / self.strain_at_one_norm_force, 2.0 / 3.0, 0.5
        if any(v is None for v in optional):
            raise ValueError(
                "TendonForceLengthCurve: stiffness_at_one_norm_force, norm_force_at_toe_end and "
                f"curviness must be all set or all empty; got {optional!r}"
            )
        return optional  # type: ignore[return-value]

    def __post_init__(self) -> None:
        cls = type(self).__name__
        e = self.strain_at_one_norm_force
        _require(e > 0.0, cls, "strain_at_one_norm_force", e, "(0, inf)")
        k_iso, f_toe, curviness = self.in_use()
        _require(0.0 < f_toe < 1.0, cls, "norm_force_at_toe_end", f_toe, "(0, 1)")
        _require(k_iso > 1.0 / e, cls, "stiffness_at_one_norm_force", k_iso,
                 f"(1/strain_at_one_norm_force = {1.0 / e!r}, inf)")  # fmt: skip
        _require(0.0 <= curviness <= 1.0, cls, "curviness", curviness, "[0, 1]")

    def curve(self, name: str = "tendon_force_length") -> BezierCurve:
        """f^T(ℓ/ℓsT), as ``createTendonForceLengthCurve`` builds it (linear beyond the toe)."""
        k_iso, f_toe, curviness = self.in_use()
        c = scale_curviness(curviness)
        x_iso = 1.0 + self.strain_at_one_norm_force
        x_toe = (f_toe - 1.0) / k_iso + x_iso
        x_foot = 1.0 + (x_toe - 1.0) / 10.0
        y_toe_mid = 0.5 * f_toe
        x_toe_mid = (y_toe_mid - 1.0) / k_iso + x_iso
        dydx_toe_mid = y_toe_mid / (x_toe_mid - x_foot)
        x_ctrl = x_foot + 0.5 * (x_toe_mid - x_foot)
        y_ctrl = dydx_toe_mid * (x_ctrl - x_foot)
        knots = [(1.0, 0.0, 0.0), (x_ctrl, y_ctrl, dydx_toe_mid), (x_toe, f_toe, k_iso)]
        return _chain(knots, c, name)


def millard2012_effective_properties(
    active: ActiveForceLengthCurve,
    velocity: ForceVelocityCurve,
    fiber_damping: float,
    elastic_tendon: bool,
) -> tuple[ActiveForceLengthCurve, ForceVelocityCurve, ForceVelocityCurve, list[str]]:
    """The curve properties a ``Millard2012EquilibriumMuscle`` actually uses.

    Parameters
    ----------
    active, velocity : the properties as the file states them.
    fiber_damping : float
        The muscle's ``fiber_damping`` [1]; below :data:`MIN_NONZERO_DAMPING` OpenSim uses the
        undamped model.
    elastic_tendon : bool
        ``not ignore_tendon_compliance``.

    Returns
    -------
    (active, velocity, velocity_for_inverse, notes)
        ``velocity_for_inverse`` holds the properties of OpenSim's ``fvInvCurve`` (slopes at
        v_max half the near-v_max slopes), which the undamped elastic model inverts to get the
        fibre velocity; ``notes`` says which of OpenSim's parameter updates were applied.
    """
    notes: list[str] = []
    damped = fiber_damping >= MIN_NONZERO_DAMPING
    dc, de = velocity.concentric_slope_at_vmax, velocity.eccentric_slope_at_vmax
    dnc, dne = velocity.concentric_slope_near_vmax, velocity.eccentric_slope_near_vmax
    if elastic_tendon and not damped:
        if active.minimum_value < 0.1:
            notes.append(f"ActiveForceLengthCurve minimum_value {active.minimum_value!r} -> 0.1")
            active = dataclasses.replace(active, minimum_value=0.1)
        if dc < 0.5 * dnc:
            notes.append(f"ForceVelocityCurve concentric_slope_at_vmax {dc!r} -> {0.5 * dnc!r}")
            dc = 0.5 * dnc
        if de < 0.5 * dne:
            notes.append(f"ForceVelocityCurve eccentric_slope_at_vmax {de!r} -> {0.5 * dne!r}")
            de = 0.5 * dne
    else:
        if active.minimum_value > 0.0:
            notes.append(f"ActiveForceLengthCurve minimum_value {active.minimum_value!r} -> 0")
            active = dataclasses.replace(active, minimum_value=0.0)
        if dc > 0.0:
            notes.append(f"ForceVelocityCurve concentric_slope_at_vmax {dc!r} -> 0")
            dc = 0.0
        if de > 0.0:
            notes.append(f"ForceVelocityCurve eccentric_slope_at_vmax {de!r} -> 0")
            de = 0.0
    velocity = dataclasses.replace(
        velocity, concentric_slope_at_vmax=dc, eccentric_slope_at_vmax=de
    )
    for_inverse = dataclasses.replace(
        velocity, concentric_slope_at_vmax=0.5 * dnc, eccentric_slope_at_vmax=0.5 * dne
    )
    return active, velocity, for_inverse, notes
