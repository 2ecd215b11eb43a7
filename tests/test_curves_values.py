"""Key values of the muscle curves (spec model.md §4.3–4.8 and the §9 "Curve spot values").

Expected values are written as the spec prints them; ``approx_printed`` allows half a unit in
the last printed digit (the spec rounds, it does not truncate).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vexatlab.curves.muscle_curves import (
    force_velocity_concentric_curviness,
    force_velocity_hill_coefficients,
)
from vexatlab.curves.passive_curves import wlc_extension
from vexatlab.params.curves import titin_geometry
from vexatlab.presets import cat_soleus, rabbit_psoas_fibril


def approx_printed(text: str, rel_extra: float = 0.0) -> pytest.approx:
    """pytest.approx for a number printed as ``text``: ±½ unit of its last digit."""
    mantissa = text.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    value = float(text)
    return pytest.approx(value, abs=0.5 * 10.0 ** (exponent - decimals) * (1 + 1e-9),
                         rel=rel_extra)


@pytest.fixture(scope="module")
def et():
    return cat_soleus("elastic")


@pytest.fixture(scope="module")
def rt():
    return cat_soleus("rigid")


# --- force-length -----------------------------------------------------------------------------


def test_active_force_length_peak(et):
    fl = et.curves["active_force_length"]
    assert fl(1.0) == pytest.approx(1.0, abs=1e-15)
    assert fl(1.0, der=1) == pytest.approx(0.0, abs=1e-12)
    assert fl.x_end == (approx_printed("0.454896907"), approx_printed("1.6935567"))


@pytest.mark.parametrize(
    ("x", "expected"),
    [("0.6124", "0.408549"), ("0.7010", "0.790398"), ("0.8330", "0.908423"),
     ("1.0351", "0.990261"), ("1.3299", "0.499995")],
)
def test_active_force_length_spot_values(et, x, expected):
    assert et.curves["active_force_length"](float(x)) == approx_printed(expected)


def test_active_force_length_knot_slopes(et):
    """Knot slopes of spec §4.3. The spec's text prints 0.69405 for p2; its own §4.9 table
    (P4 → P5 of segment 2) gives (0.908415842 − 0.825990099)/(0.832989691 − 0.714226804)
    = 0.694036, which is what the construction (1 − y1)/(c2x − c1x) yields. Likewise p4:
    text −1.69581, table (0.5 − 0.95)/(1.32989691 − 1.06453608) = −1.695804."""
    fl = et.curves["active_force_length"]
    for x, slope in (("0.612371134", "4.60655"), ("0.832989691", "0.694036"),
                     ("1.32989691", "-1.695804")):
        assert fl(float(x), der=1) == approx_printed(slope)


def test_calibrated_force_length(et, rt):
    assert et.curves["active_force_length_calibrated"](1.0) == approx_printed("0.983734")
    for p, peak in ((et, "0.959278"), (rt, "0.952150")):
        x_peak = 1.0 - 2.0 / p.sarcomere.crossbridge_stiffness_norm
        assert x_peak == approx_printed(peak)
        assert p.curves["active_force_length_calibrated"](x_peak) == pytest.approx(1.0, abs=1e-14)
    # shoulders do not move
    assert (et.curves["active_force_length_calibrated"].x_end
            == et.curves["active_force_length"].x_end)


# --- force-velocity ---------------------------------------------------------------------------


def test_force_velocity_hill_fit():
    a, b = force_velocity_hill_coefficients(0.126)
    assert a == approx_printed("0.168449")
    assert b == approx_printed("-0.168449")
    assert -(a + 1.0) / b == approx_printed("6.936508")
    a, b = force_velocity_hill_coefficients(0.1)
    assert -(a + 1.0) / b == pytest.approx(9.0, abs=1e-12)


def test_force_velocity_concentric_curviness_search():
    assert force_velocity_concentric_curviness(0.126) == 0.42724609375
    assert force_velocity_concentric_curviness(0.1) == 0.458984375


def test_force_velocity_values(et):
    fv = et.curves["force_velocity"]
    assert fv(0.0) == pytest.approx(1.0, abs=1e-15)
    assert fv(-0.5) == approx_printed("0.120735")
    assert fv(0.5) == approx_printed("1.473321")
    assert fv(-0.8) == approx_printed("0.0347874")
    assert fv(-0.8, der=1) == approx_printed("0.2098578")
    assert fv(0.0, der=1) == approx_printed("6.936508")
    assert fv(1.0, der=1) == pytest.approx(0.15, abs=1e-12)
    assert fv(-1.0) == pytest.approx(math.sqrt(math.sqrt(2.0**-52)), rel=1e-15)


@pytest.mark.parametrize(
    ("v", "expected"),
    [("-0.9", "0.014360082"), ("-0.5", "0.120734893"), ("-0.2", "0.368792008"),
     ("0.3", "1.437032071"), ("0.8", "1.519935684")],
)
def test_force_velocity_spot_values(et, v, expected):
    assert et.curves["force_velocity"](float(v)) == approx_printed(expected)


def test_calibrated_force_velocity_cancels(et):
    """fV_cal(0.95·v) = fV(v): the two s^V factors cancel (spec §7.2)."""
    fv, fvc = et.curves["force_velocity"], et.curves["force_velocity_calibrated"]
    for v in (-0.9, -0.5, -0.1, 0.0, 0.2, 0.7, 1.2, -1.3):
        assert fvc(0.95 * v) == pytest.approx(fv(v), rel=1e-13, abs=1e-15)
    assert fvc(0.95 * -0.5) == approx_printed("0.120734893")


def test_force_velocity_inverse(et):
    fv, inv = et.curves["force_velocity"], et.curves["force_velocity_inverse"]
    for v in (-0.95, -0.5, -0.1, 0.0, 0.3, 0.9):
        assert inv(fv(v)) == pytest.approx(v, abs=1e-12)


def test_rabbit_force_velocity():
    fv = rabbit_psoas_fibril("linear").curves["force_velocity"]
    assert fv(-0.5) == approx_printed("0.094781")
    assert fv(-0.8) == approx_printed("0.0270270")
    assert fv(-0.8, der=1) == approx_printed("0.164354")


# --- passive ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("x", "expected"),
    [("1.0", "0.008117"), ("1.1", "0.076978"), ("1.2", "0.309212"), ("1.3", "0.665783")],
)
def test_fiber_force_length_spot_values(et, x, expected):
    assert et.curves["fiber_force_length"](float(x)) == approx_printed(expected)


def test_fiber_force_length_through_origin_below_slack(et):
    fpe = et.curves["fiber_force_length"]
    x0 = fpe.x_end[0]
    for x in (0.0, 0.3, x0 * 0.999):
        assert fpe(x) == pytest.approx(fpe.dydx_end[0] * x, abs=1e-18)


def test_ecm_is_scaled_passive_curve(et):
    """fECM_H(x_H) = P·f^PE(2x_H) exactly (affine invariance, spec §4.5)."""
    fpe, ecm, p = et.curves["fiber_force_length"], et.curves["ecm_half"], et.sarcomere.ecm_fraction
    for xh in (0.3, 0.45, 0.5, 0.55, 0.62, 0.69, 0.75):
        assert ecm(xh) == pytest.approx(p * fpe(2 * xh), rel=1e-12, abs=1e-16)


#: The presets use the dumped f^PE fit, ≈1.2e-8 (relative) from the fit the spec's titin
#: numbers were printed from (see tests/test_curves_tables.py), hence rel 3e-8.
FIT_REL = 3e-8


def test_titin_reference_point(et):
    fpe = et.curves["fiber_force_length"]
    l_ref = fpe.x_given_y(0.5)
    assert l_ref == approx_printed("1.255600")
    assert fpe(l_ref, der=1) == approx_printed("3.639916")


@pytest.mark.parametrize(
    ("tendon", "f1", "f2"),
    [
        ("elastic", ("0.073906345", "0.159004220", "5.170516886"),
         ("0.045393989", "0.097661924", "8.418163102")),
        ("rigid", ("0.074491744", "0.165362776", "4.749070203"),
         ("0.045753547", "0.101567410", "7.732002125")),
    ],
)
def test_titin_slack_toe_stiffness(tendon, f1, f2):
    p = cat_soleus(tendon)
    for curve, (slack, toe, k) in ((p.curves["titin_proximal"], f1),
                                   (p.curves["titin_distal"], f2)):
        assert curve.x_end[0] == approx_printed(slack, FIT_REL)
        assert curve.x_end[1] == approx_printed(toe, FIT_REL)
        assert curve.y_end[1] == pytest.approx(0.22, abs=1e-15)  # 0.5(1 − P), not 1 − P
        assert curve.dydx_end[1] == approx_printed(k, FIT_REL)
        # linear beyond the toe
        assert curve(curve.x_end[1] + 0.01) == pytest.approx(0.22 + 0.01 * curve.dydx_end[1])


def test_titin_series_stiffness(et):
    """1/k_P + 1/k_D = 1/k_Ti with k_Ti = 2(1 − P) k^PE(ℓ_ref)."""
    fpe = et.curves["fiber_force_length"]
    k_ti = 2 * (1 - et.sarcomere.ecm_fraction) * fpe(fpe.x_given_y(0.5), der=1)
    kp, kd = et.curves["titin_proximal"].dydx_end[1], et.curves["titin_distal"].dydx_end[1]
    assert 1 / kp + 1 / kd == pytest.approx(1 / k_ti, rel=1e-13)


@pytest.mark.parametrize(
    ("which", "expected"),
    [
        ("proximal", dict(Lc="0.530800", xo="0.200540", L="0.330260", B="0.497554",
                          x_fail="0.493897", k_end="541.43")),
        ("distal", dict(Lc="0.258468", xo="0.097534", L="0.160934", B="0.498662",
                        x_fail="0.240465", k_end="1109.76")),
    ],
)
def test_rabbit_wlc_extension(which, expected):
    p = rabbit_psoas_fibril("wlc")
    lin = rabbit_psoas_fibril("linear").curves[f"titin_{which}"]
    g = titin_geometry(p)
    q = g.attachment_point
    if which == "proximal":
        contour = g.igp_contour_length_norm + q * g.pevk_contour_length_norm
    else:
        contour = (1 - q) * g.pevk_contour_length_norm + g.igd_free_contour_length_norm
    assert contour == approx_printed(expected["Lc"])
    ext = wlc_extension(lin.x_end[1], lin.y_end[1], lin.dydx_end[1], contour, 10.28)
    assert ext.offset_norm == approx_printed(expected["xo"])
    assert ext.contour_length_norm == approx_printed(expected["L"])
    assert ext.scale == approx_printed(expected["B"])
    assert ext.x_fail == approx_printed(expected["x_fail"])
    assert ext.k_fail == approx_printed(expected["k_end"])
    assert ext.y_fail == pytest.approx(10.28, abs=1e-9)
    assert ext.c == 0.55517578125
    curve = p.curves[f"titin_{which}"]
    assert curve.n_segments == 2
    assert curve.x_end[1] == ext.x_fail


@pytest.mark.parametrize(
    ("preset", "contours"),
    [
        # spec §5.1 / §5.3: contour lengths IgP / PEVK / IgD (÷ ℓ_opt)
        (lambda: cat_soleus("elastic"), ("0.623853", "0.303163", "0.201835")),
        (lambda: rabbit_psoas_fibril("wlc"), ("0.458333", "0.107358", "0.223577")),
    ],
    ids=["cat_elastic", "rabbit"],
)
def test_titin_domain_wlc_curves(preset, contours):
    """The WLC IgP/PEVK/IgD curves (``createTitinCurves2022`` with ``flag_useWLCTitinModel``):
    the linear domain curve's segment, then a WLC segment over the domain's own contour length
    to the failure force 2 × 5.14 (spec §4.6), checked against the WLC equations directly."""
    from vexatlab.curves.passive_curves import titin_domain_curves
    from vexatlab.params.curves import passive_settings

    p = preset()
    c, g = p.curves, titin_geometry(p)
    args = (c["fiber_force_length"], passive_settings(p), c["ecm_half"],
            p.sarcomere.ecm_fraction, g)
    linear = titin_domain_curves(*args)
    wlc = titin_domain_curves(*args, use_wlc=True,
                              failure_force_norm=p.sarcomere.titin_failure_force_norm)
    assert [w.name for w in wlc] == ["titin_igp", "titin_pevk", "titin_igd"]
    own = (g.igp_contour_length_norm, g.pevk_contour_length_norm, g.igd_free_contour_length_norm)
    for lin, w, lc, printed in zip(linear, wlc, own, contours, strict=True):
        assert lc == approx_printed(printed)
        assert lin.n_segments == 1 and w.n_segments == 2
        np.testing.assert_array_equal(w.control_points[0], lin.control_points[0])
        x_toe, f_toe, k_toe = lin.x_end[1], lin.y_end[1], lin.dydx_end[1]
        # WLC: x_o the toe tangent's x-intercept (spec §8 item 21), L = L_c − x_o,
        # f_W(z) = B (1/(4(1 − z/L)²) + z/L − ¼) with f_W(x_toe − x_o) = f_toe
        x_o = x_toe - f_toe / k_toe
        big_l = lc - x_o

        def shape(z, big_l=big_l):
            return 1.0 / (4.0 * (1.0 - z / big_l) ** 2) + z / big_l - 0.25

        b = f_toe / shape(x_toe - x_o)
        x_fail, y_fail, k_fail = w.x_end[1], w.y_end[1], w.dydx_end[1]
        assert y_fail == pytest.approx(2 * 5.14, abs=1e-9)
        assert b * shape(x_fail - x_o) == pytest.approx(2 * 5.14, rel=1e-12)
        z_fail = x_fail - x_o
        assert k_fail == pytest.approx(
            b * (1.0 / (2.0 * big_l * (1.0 - z_fail / big_l) ** 3) + 1.0 / big_l), rel=1e-9
        )
        assert x_toe < x_fail < lc  # the WLC singularity is at the contour length
        # C1 join at the toe, knots on the curve, linear beyond x_fail
        np.testing.assert_array_equal(w.control_points[1][0], [x_toe, f_toe])
        assert w(x_toe) == pytest.approx(f_toe, rel=1e-12)
        assert w(x_toe, der=1) == pytest.approx(k_toe, rel=1e-9)
        assert w(x_fail) == pytest.approx(y_fail, rel=1e-12)
        assert w(x_fail + 0.01) == pytest.approx(y_fail + 0.01 * k_fail, rel=1e-12)
        # the corner parameter was searched to match f_W at the segment midpoint
        x_mid = x_toe + 0.5 * (x_fail - x_toe)
        assert w(x_mid) == pytest.approx(b * shape(x_mid - x_o), rel=1e-3)


# --- tendon -----------------------------------------------------------------------------------


def test_tendon_force_length(et):
    ft = et.curves["tendon_force_length"]
    assert ft.x_end[1] == approx_printed("1.034722222")
    assert ft(1.0 + et.architecture.tendon_strain_at_one_norm_force) == pytest.approx(1.0,
                                                                                      abs=1e-14)
    assert ft(1.01) == approx_printed("0.053852")
    assert ft(1.02) == approx_printed("0.250199")
    assert ft(1.01, der=1) == approx_printed("13.439")
    assert ft(1.02, der=1) == approx_printed("24.570")


def test_tendon_at_5N(et):
    """At 5 N: ℓ̃^T = 1.019274, stiffness 16.934 N/mm, damping 0.702 N·s/mm (spec §4.7)."""
    a = et.architecture
    ft, kt = et.curves["tendon_force_length"], et.curves["tendon_stiffness"]
    lt = ft.x_given_y(5.0 / a.max_isometric_force_N)
    assert lt == approx_printed("1.019274")
    stiffness_N_per_mm = ft(lt, der=1) * a.max_isometric_force_N / a.tendon_slack_length_m / 1e3
    assert stiffness_N_per_mm == approx_printed("16.934")
    damping_Ns_per_mm = ((a.tendon_damping_linear_s * kt(lt) + a.numerical_damping)
                         * a.max_isometric_force_N / a.tendon_slack_length_m / 1e3)
    assert damping_Ns_per_mm == approx_printed("0.702")


def test_tendon_stiffness_curve(et):
    kt = et.curves["tendon_stiffness"]
    assert kt(1.01) == approx_printed("5.565024")
    assert kt(1.02) == approx_printed("18.572964")
    assert kt(1.0) == pytest.approx(1.220703125e-5, rel=1e-9)
    assert kt(1.1) == pytest.approx(30.0, rel=1e-12)


# --- compressive ------------------------------------------------------------------------------


def test_compressive(et):
    ke = et.curves["compressive"]
    assert ke.x_end[1] == approx_printed("0.0992549629")
    assert ke.dydx_end[0] == approx_printed("-50.3754913")
    assert ke(0.02) == approx_printed("0.333549")
    assert ke(0.05) == approx_printed("0.059873")
    assert ke(0.2) == 0.0
