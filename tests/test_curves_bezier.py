"""Bézier corner-curve machinery: continuity, extrapolation, compiled vs vectorised paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vexatlab.curves.bezier import (
    BezierCurve,
    corner_control_points,
    curve_eval,
    curve_eval_pair,
    curviness_to_c,
)
from vexatlab.curves.muscle_curves import segment_second_derivative
from vexatlab.params.curves import CURVE_NAMES
from vexatlab.presets import cat_soleus, rabbit_psoas_fibril

PRESETS = {
    "cat_elastic": cat_soleus("elastic"),
    "cat_rigid": cat_soleus("rigid"),
    "rabbit_linear": rabbit_psoas_fibril("linear"),
    "rabbit_wlc": rabbit_psoas_fibril("wlc"),
}
ALL = [(s, c) for s in PRESETS for c in CURVE_NAMES]
#: The inverse f^V is the f^V polygon with x and y swapped (tested separately): its slope at
#: the left knot is 1/1.2e-5 ≈ 8e4, where knot-wise floating-point checks are meaningless.
FORWARD = [(s, c) for s, c in ALL if c != "force_velocity_inverse"]


def _domain(curve: BezierCurve, n: int = 801) -> np.ndarray:
    x0, x1 = sorted(curve.x_end)
    w = x1 - x0
    return np.linspace(x0 - 0.1 * w, x1 + 0.1 * w, n)


def _end_slope(p: np.ndarray, end: int) -> float:
    if end == 0:
        return (p[1, 1] - p[0, 1]) / (p[1, 0] - p[0, 0])
    return (p[5, 1] - p[4, 1]) / (p[5, 0] - p[4, 0])


@pytest.mark.parametrize(("set_name", "name"), FORWARD)
def test_c2_at_every_knot(set_name, name):
    """Value, slope and second derivative agree across every shared knot; d²y/dx² = 0 there.

    Both one-sided values are taken on the segments themselves (u = 1 of the left segment,
    u = 0 of the right one). The second derivative is exactly 0 in exact arithmetic (P1, P2
    on the start tangent, P3, P4 on the end tangent); its rounding is measured against the
    curve's curvature scale max|dy/dx| / segment width.
    """
    curve = PRESETS[set_name].curves[name]
    cp = curve.control_points
    for i in range(cp.shape[0] - 1):
        left, right = cp[i], cp[i + 1]
        assert left[5, 0] == right[0, 0] and left[5, 1] == right[0, 1]
        s_left, s_right = _end_slope(left, 1), _end_slope(right, 0)
        assert s_left == pytest.approx(s_right, rel=1e-9, abs=1e-12)
    slopes = [abs(_end_slope(p, e)) for p in cp for e in (0, 1)]
    for i in range(cp.shape[0]):
        width = abs(cp[i, 5, 0] - cp[i, 0, 0])
        scale = max(1.0, *slopes) / width
        for u in (0.0, 1.0):
            assert abs(segment_second_derivative(curve, i, u)) <= 1e-10 * scale


@pytest.mark.parametrize(("set_name", "name"), FORWARD)
def test_ends_and_linear_extrapolation(set_name, name):
    """At the end knots the curve meets y_end with slope dydx_end; outside it is the line
    y_end + dydx_end·(x − x_end) with zero second derivative (spec §4.2)."""
    curve = PRESETS[set_name].curves[name]
    (x0, x1), (y0, y1), (d0, d1) = curve.x_end, curve.y_end, curve.dydx_end
    cp = curve.control_points
    assert (cp[0, 0, 0], cp[0, 0, 1]) == (x0, y0)
    assert (cp[-1, 5, 0], cp[-1, 5, 1]) == (x1, y1)
    assert _end_slope(cp[0], 0) == pytest.approx(d0, rel=1e-9, abs=1e-12)
    assert _end_slope(cp[-1], 1) == pytest.approx(d1, rel=1e-9, abs=1e-12)
    w = x1 - x0
    for dx in (1e-3 * w, 0.1 * w, 3.0 * w):
        assert curve(x0 - dx) == pytest.approx(y0 - d0 * dx, rel=1e-14, abs=1e-15)
        assert curve(x1 + dx) == pytest.approx(y1 + d1 * dx, rel=1e-14, abs=1e-15)
        assert curve(x0 - dx, der=1) == d0 and curve(x1 + dx, der=1) == d1
        assert curve(x0 - dx, der=2) == 0.0 and curve(x1 + dx, der=2) == 0.0
    xs = np.array([x0 - 2 * w, x0 - 0.5 * w, x1 + 0.5 * w, x1 + 2 * w])
    np.testing.assert_allclose(curve(xs), np.where(xs < x0, y0 + d0 * (xs - x0),
                                                   y1 + d1 * (xs - x1)), rtol=1e-14)
    # continuity of value and slope at the ends (from inside)
    h = 1e-7 * w
    assert curve(x0 + h) == pytest.approx(y0 + d0 * h, abs=1e-9 * max(1, abs(y1)))
    assert curve(x1 - h) == pytest.approx(y1 - d1 * h, abs=1e-9 * max(1, abs(y1)))


@pytest.mark.parametrize(("set_name", "name"), ALL)
def test_compiled_matches_vectorised(set_name, name):
    """Scalar compiled kernel vs the independent numpy path, ≥ 400 points over the domain
    and 10 % beyond. Value and slope: 1e-12 relative to max(1, |y|). The second derivative,
    (y''/x' − y' x''/x'²)/x', amplifies the last-bit difference in u between the two solvers
    by the curvature; measured worst ≈3e-11 relative (tendon stiffness curve) → test 1e-10."""
    curve = PRESETS[set_name].curves[name]
    xs = _domain(curve)
    for der, rtol in ((0, 1e-12), (1, 1e-12), (2, 1e-10)):
        vec = curve(xs, der=der)
        scalar = np.array([curve(float(x), der=der) for x in xs])
        compiled = curve.evaluate_compiled(xs, der=der)
        scale = np.maximum(1.0, np.abs(scalar))
        assert np.max(np.abs(vec - scalar) / scale) <= rtol
        np.testing.assert_array_equal(compiled, scalar)
    row = curve.packed
    for x in xs[::37]:
        v, s = curve_eval_pair(row, float(x))
        assert v == curve_eval(row, float(x), 0) and s == curve_eval(row, float(x), 1)


def test_inverse_is_swapped_polygon():
    p = PRESETS["cat_elastic"]
    fv, inv = p.curves["force_velocity"], p.curves["force_velocity_inverse"]
    np.testing.assert_array_equal(inv.control_points, fv.control_points[:, :, ::-1])
    assert inv.x_end == fv.y_end and inv.y_end == fv.x_end
    assert inv.dydx_end == pytest.approx([1 / d for d in fv.dydx_end], rel=1e-15)
    for v in np.linspace(-0.99, 0.99, 41):
        y = fv(float(v))
        assert inv(y) == pytest.approx(v, abs=1e-11)
        assert inv(y, der=1) == pytest.approx(1 / fv(float(v), der=1), rel=1e-9)


def test_array_shapes_preserved():
    fl = PRESETS["cat_elastic"].curves["active_force_length"]
    x = np.linspace(0.5, 1.5, 12).reshape(3, 4)
    assert fl(x).shape == (3, 4) and fl(x, der=2).shape == (3, 4)
    assert isinstance(fl(1.0), float)
    assert fl.control_points.shape == (5, 6, 2)
    assert not fl.control_points.flags.writeable


def test_corner_construction_rules():
    """Spec §4.1 on a hand example: tangent intersection, P1/P4 at c, P2/P3 on the tangents."""
    p = corner_control_points(0.0, 0.0, 0.0, 2.0, 2.0, 2.0, 0.5)
    xc = 1.0  # y = 0 meets y = 2 + 2(x − 2) at x = 1
    np.testing.assert_allclose(p[0], (0, 0))
    np.testing.assert_allclose(p[5], (2, 2))
    np.testing.assert_allclose(p[1], (0.5 * xc, 0.0))
    np.testing.assert_allclose(p[2], (0.5 * xc + 0.5 * (xc - 0.5 * xc), 0.0))
    np.testing.assert_allclose(p[4], (2 + 0.5 * (xc - 2), 2 + 0.5 * (0 - 2)))
    assert (p[3, 1] - p[4, 1]) == pytest.approx(2.0 * (p[3, 0] - p[4, 0]))
    # parallel tangents: midpoint rule
    q = corner_control_points(0.0, 0.0, 1.0, 1.0, 0.5, 1.0, 1.0)
    np.testing.assert_allclose(q[1], (0.5, 0.5))
    np.testing.assert_allclose(q[4], (0.5, 0.0))
    assert curviness_to_c(0.75) == pytest.approx(0.7)


def test_inversion_is_deterministic_and_accurate():
    fv = PRESETS["cat_elastic"].curves["force_velocity"]
    xs = np.linspace(-1, 1, 2001)
    a = np.array([fv(float(x)) for x in xs])
    b = np.array([fv(float(x)) for x in xs])
    np.testing.assert_array_equal(a, b)
    for y in (0.001, 0.12, 0.5, 1.0, 1.3, 1.54):
        assert fv(fv.x_given_y(y)) == pytest.approx(y, abs=1e-14)


def test_x_given_y_in_extrapolation():
    ft = PRESETS["cat_elastic"].curves["tendon_force_length"]
    x = ft.x_given_y(2.0)  # beyond the toe: linear
    assert x == pytest.approx(ft.x_end[1] + (2.0 - ft.y_end[1]) / ft.dydx_end[1], rel=1e-14)
    with pytest.raises(ValueError, match="not reached"):
        PRESETS["cat_elastic"].curves["active_force_length"].x_given_y(2.0)


def test_integral():
    fpe = PRESETS["cat_elastic"].curves["fiber_force_length"]
    xs = np.linspace(0.8, 1.5, 200001)
    ys = fpe(xs)
    trap = float(np.sum(0.5 * (ys[1:] + ys[:-1]) * np.diff(xs)))
    assert fpe.integral(0.8, 1.5) == pytest.approx(trap, rel=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(control_points=np.zeros((1, 5, 2))), "shape"),
        (dict(control_points=np.zeros((6, 6, 2))), "n_segments"),
        (dict(control_points=np.full((1, 6, 2), math.nan)), "finite"),
        (dict(control_points=np.zeros((1, 6, 2))), "not strictly increasing"),
    ],
)
def test_curve_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BezierCurve(**kwargs)


def test_knots_not_increasing_names_values():
    with pytest.raises(ValueError, match=r"knot x values \[1.0, 0.5\]"):
        BezierCurve.from_knots([(1.0, 0.0, 1.0), (0.5, 1.0, 1.0)], 0.5, name="bad")


def test_bad_corner_parameter_and_der():
    with pytest.raises(ValueError, match=r"c = 1.5 is outside the allowed range \[0, 1\]"):
        corner_control_points(0, 0, 0, 1, 1, 1, 1.5)
    fl = PRESETS["cat_elastic"].curves["active_force_length"]
    with pytest.raises(ValueError, match="der = 3"):
        fl(1.0, der=3)
