"""Constructor-level validation errors and construction identities of the muscle curves."""

from __future__ import annotations

import numpy as np
import pytest

from vexatlab.curves import (
    PassiveCurveSettings,
    active_force_length_curve,
    calibrated_force_velocity_curve,
    compressive_curve,
    ecm_half_curve,
    fiber_force_length_curve,
    force_velocity_curve,
    tendon_force_length_curve,
    wlc_extension,
)

SETTINGS = PassiveCurveSettings(0.87, 1.39, 1.0, 2.0**-13, 0.2, 3.9, 0.75)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: force_velocity_curve(0.5, 1.4, 1.55),
         r"fv_at_half_vmax = 0.5 is outside the allowed range \(0, 0.45\]"),
        (lambda: force_velocity_curve(0.126, 1.4, 0.9), "fv_at_max_eccentric = 0.9"),
        (lambda: force_velocity_curve(0.126, 1.6, 1.55),
         "fv_at_low_eccentric = 1.6 must be below fv_at_max_eccentric = 1.55"),
        (lambda: tendon_force_length_curve(0.0), "strain_at_one_norm_force = 0.0"),
        (lambda: tendon_force_length_curve(0.05, force_toe_norm=1.2), "force_toe_norm = 1.2"),
        (lambda: fiber_force_length_curve(PassiveCurveSettings(1.2, 1.0, 1.0, 1e-4, 0.2, 4, 0.75)),
         "length_toe_norm = 1.0 must exceed length_zero_norm = 1.2"),
        (lambda: fiber_force_length_curve(
            PassiveCurveSettings(1.0, 1.5, 1.0, 1e-4, 0.2, 1.5, 0.75)),
         "k_toe = 1.5 must exceed force_toe/"),
        (lambda: ecm_half_curve(SETTINGS, 1.5), r"ecm_fraction = 1.5 is outside the allowed range"),
        (lambda: ecm_half_curve(SETTINGS, 0.0), "ecm_fraction = 0.0"),
        (lambda: wlc_extension(0.26, 0.16, 2.55, 0.1, 10.28), "contour_length_norm = 0.1"),
        (lambda: active_force_length_curve(0.46, 0.33, 0.0175, 0.02, 0.52, shift_norm=-0.5),
         "knot x values"),
    ],
)
def test_constructor_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_compressive_shape():
    ke = compressive_curve(0.0, 0.0)
    assert ke.x_end == (0.0, 0.1)
    assert ke.dydx_end == (-50.0, 0.0)
    assert ke(0.0) == 1.0 and ke(0.1) == 0.0


def test_calibrated_copy_scales_x():
    fv = force_velocity_curve(0.126, 1.4, 1.55)
    cal = calibrated_force_velocity_curve(fv, 0.5)
    xs = np.linspace(-1.2, 1.2, 101)
    np.testing.assert_allclose(cal(0.5 * xs), fv(xs), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(cal(0.5 * xs, der=1), 2.0 * fv(xs, der=1), rtol=1e-11, atol=1e-12)


def test_passive_curve_construction():
    fpe = fiber_force_length_curve(SETTINGS)
    assert fpe(SETTINGS.length_toe_norm) == 1.0
    assert fpe(SETTINGS.length_toe_norm, der=1) == pytest.approx(3.9, rel=1e-12)
    assert fpe(SETTINGS.length_zero_norm) == pytest.approx(2.0**-13 * 0.87, rel=1e-15)
