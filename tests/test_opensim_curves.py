"""OpenSim's Millard 2012 curve families (issue 12) against OpenSim 4.6's own curve classes.

The oracle is ``tests/fixtures/opensim/opensim_curves.json``: values and slopes computed by
OpenSim itself (``generate_opensim_curves.py`` in that folder), for the class defaults and for
non-default properties, on grids that run into the linear extrapolation.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vexatlab.curves import bezier
from vexatlab.curves import opensim_curves as oc

FIXTURE = Path(__file__).parent / "fixtures" / "opensim" / "opensim_curves.json"
CASES = json.loads(FIXTURE.read_text())["cases"]


def _build(case: dict):
    cls, props = case["class"], case["properties"]
    if cls == "ForceVelocityInverseCurve":
        # OpenSim's ForceVelocityInverseCurve takes a ForceVelocityCurve's properties, with its
        # own class defaults for the slopes at v_max (0.1)
        props = {"concentric_slope_at_vmax": 0.1, "eccentric_slope_at_vmax": 0.1, **props}
        return oc.ForceVelocityCurve(**props).inverse_curve()
    return getattr(oc, cls)(**props).curve()


@pytest.mark.parametrize("case", CASES, ids=[f"{c['class']}-{c['case']}" for c in CASES])
def test_curve_matches_opensim(case):
    curve = _build(case)
    x = np.array(case["x"])
    value = np.array(case["value"])
    slope = np.array(case["slope"])
    assert np.max(np.abs(curve(x) - value)) < 1e-12
    # OpenSim solves x(u) = x to a tolerance of its own, which shows in the slope
    assert np.max(np.abs(curve(x, der=1) - slope) / np.maximum(1.0, np.abs(slope))) < 1e-10
    # the scalar path (the compiled kernel the simulator uses) agrees with the array path
    for i in range(0, x.size, 37):
        assert abs(curve(float(x[i])) - value[i]) < 1e-12


def test_the_corner_rule_is_not_the_reference_rule():
    """OpenSim doubles the inner control points; the 2023 reference spreads them. On the
    force-velocity knots the two rules give curves up to 0.086 apart (issue 12)."""
    fv = oc.ForceVelocityCurve()
    knots, c = fv._knots()
    ref = bezier.BezierCurve(
        np.array([bezier.corner_control_points(*knots[i], *knots[i + 1], c[i]) for i in range(4)])
    )
    x = np.linspace(-1.0, 1.0, 4001)
    gap = np.max(np.abs(fv.curve()(x) - ref(x)))
    assert 0.08 < gap < 0.09
    points = oc.opensim_corner_control_points(*knots[0], *knots[1], c[0])
    assert np.array_equal(points[1], points[2]) and np.array_equal(points[3], points[4])


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: oc.ActiveForceLengthCurve(transition_norm_fiber_length=0.3),
         "transition_norm_fiber_length = 0.3 is outside"),
        (lambda: oc.ActiveForceLengthCurve(shallow_ascending_slope=4.0),
         "shallow_ascending_slope = 4.0 is outside the allowed range"),
        (lambda: oc.ForceVelocityCurve(max_eccentric_velocity_force_multiplier=0.9),
         "max_eccentric_velocity_force_multiplier = 0.9"),
        (lambda: oc.ForceVelocityCurve(isometric_slope=0.5), "isometric_slope = 0.5"),
        (lambda: oc.FiberForceLengthCurve(strain_at_one_norm_force=-0.1),
         "strain_at_one_norm_force = -0.1"),
        (lambda: oc.FiberForceLengthCurve(curviness=0.5), "all set or all empty"),
        (lambda: oc.TendonForceLengthCurve(strain_at_one_norm_force=0.0),
         "strain_at_one_norm_force = 0.0"),
        (lambda: oc.TendonForceLengthCurve(strain_at_one_norm_force=0.05,
                                           stiffness_at_one_norm_force=10.0,
                                           norm_force_at_toe_end=0.5, curviness=0.5),
         "stiffness_at_one_norm_force = 10.0"),
        (lambda: oc.ForceVelocityCurve().inverse_curve(), "needs finite end slopes"),
    ],
)  # fmt: skip
def test_bad_properties_name_the_property(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()


def test_millard_parameter_updates():
    """OpenSim's Millard muscle zeroes the active minimum and the v_max slopes when damped, and
    raises them when undamped with an elastic tendon; the inverse curve uses half the near
    slopes."""
    afl = oc.ActiveForceLengthCurve(minimum_value=0.05)
    fv = oc.ForceVelocityCurve(concentric_slope_at_vmax=0.05, eccentric_slope_at_vmax=0.01)
    a, v, inv, notes = oc.millard2012_effective_properties(afl, fv, 0.1, True)
    assert a.minimum_value == 0.0
    assert v.concentric_slope_at_vmax == 0.0 and v.eccentric_slope_at_vmax == 0.0
    assert inv.concentric_slope_at_vmax == 0.125 and inv.eccentric_slope_at_vmax == 0.075
    assert len(notes) == 3
    a, v, inv, notes = oc.millard2012_effective_properties(afl, fv, 0.0005, True)
    assert a.minimum_value == 0.1
    assert v.concentric_slope_at_vmax == 0.125 and v.eccentric_slope_at_vmax == 0.075
    a, v, _, _ = oc.millard2012_effective_properties(afl, fv, 0.0, False)
    assert a.minimum_value == 0.0 and v.concentric_slope_at_vmax == 0.0
