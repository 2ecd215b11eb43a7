"""Spec model.md §4.9: every control-point table is reproduced by our constructors.

The tables (tests/data/curve_tables.json, transcribed from the spec) print 9 significant
digits, so a transcribed value v carries a rounding error of up to half a unit in its 9th
digit, ≤ 5e-9·|v|. We therefore compare with |ours − v| ≤ max(1e-8, 5e-9·|v|): 1e-8 absolute
for values of order one, and the rounding bound for the large slopes (e.g. 1109.75709).

Cat passive family (f^PE, ECM half curve, titin f1/f2, ET and RT): the presets use the
full-precision f^PE fit values of the parameter dumps (spec parameters/vexat_et.csv,
vexat_rt.csv), which differ from the fit the spec tables were printed from by ≈1.2e-8
relative (ET k_toe: dump 3.883098493, table 3.88309845; the slack/toe lengths differ by
≈3e-9). That difference propagates proportionally into every slope of those curves, so for
them we allow an extra 2e-8·|v|. ``test_cat_passive_tables_from_spec_fit`` shows that with the
fit values printed in the spec (§4.5, §5.2) the same constructors meet the strict tolerance.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vexatlab.curves.passive_curves import (
    PassiveCurveSettings,
    ecm_half_curve,
    fiber_force_length_curve,
    titin_curves,
    titin_domain_curves,
)
from vexatlab.params.curves import passive_settings, titin_geometry
from vexatlab.presets import cat_soleus, rabbit_psoas_fibril

TABLES = json.loads((Path(__file__).parent / "data" / "curve_tables.json").read_text())["sets"]

PRESETS = {
    "cat_elastic": lambda: cat_soleus("elastic"),
    "cat_rigid": lambda: cat_soleus("rigid"),
    "rabbit": lambda: rabbit_psoas_fibril("linear"),
    "rabbit_linear": lambda: rabbit_psoas_fibril("linear"),
    "rabbit_wlc": lambda: rabbit_psoas_fibril("wlc"),
}
#: IgP / PEVK / IgD titin curves: built by the reference, unused by the model, so not in
#: ``p.curves``; built here with :func:`titin_domain_curves`.
UNUSED = ("titin_igp", "titin_pevk", "titin_igd")
CAT_PASSIVE = {"fiber_force_length", "ecm_half", "titin_proximal", "titin_distal", *UNUSED}

CASES = [(s, c) for s, curves in TABLES.items() for c in curves]


def _flatten(cp, x_end, y_end, dydx_end) -> np.ndarray:
    return np.concatenate([np.ravel(cp), x_end, y_end, dydx_end])


def _check(ours: np.ndarray, ref: np.ndarray, extra_rel: float = 0.0) -> None:
    tol = np.maximum(1e-8, (5e-9 + extra_rel) * np.abs(ref))
    err = np.abs(ours - ref)
    worst = int(np.argmax(err / tol))
    assert np.all(err <= tol), (
        f"entry {worst}: ours {ours[worst]!r}, table {ref[worst]!r}, |diff| {err[worst]:.3e} "
        f"> tol {tol[worst]:.3e}"
    )


@pytest.fixture(scope="module")
def presets():
    return {k: f() for k, f in PRESETS.items()}


@pytest.mark.parametrize(("set_name", "curve_name"), CASES)
def test_control_point_table(presets, set_name, curve_name):
    table = TABLES[set_name][curve_name]
    p = presets[set_name]
    if curve_name in UNUSED:
        c = p.curves
        domains = titin_domain_curves(c["fiber_force_length"], passive_settings(p),
                                      c["ecm_half"], p.sarcomere.ecm_fraction, titin_geometry(p))
        curve = domains[UNUSED.index(curve_name)]
    else:
        curve = p.curves[curve_name]
    assert curve.n_segments == table["n_segments"]
    assert curve.control_points.shape == (table["n_segments"], 6, 2)
    ours = _flatten(curve.control_points, curve.x_end, curve.y_end, curve.dydx_end)
    ref = _flatten(table["control_points"], table["x_end"], table["y_end"], table["dydx_end"])
    extra = 2e-8 if set_name.startswith("cat") and curve_name in CAT_PASSIVE else 0.0
    _check(ours, ref, extra)


@pytest.mark.parametrize(
    ("set_name", "fit"),
    [
        ("cat_elastic", (0.871524586, 1.386577198, 3.883098448)),
        ("cat_rigid", (0.867659554, 1.418979465, 3.558014340)),
    ],
)
def test_cat_passive_tables_from_spec_fit(presets, set_name, fit):
    """With the f^PE fit printed in the spec, the passive family meets the strict tolerance."""
    p = presets[set_name]
    base = passive_settings(p)
    settings = PassiveCurveSettings(
        length_zero_norm=fit[0],
        length_toe_norm=fit[1],
        force_toe_norm=base.force_toe_norm,
        k_zero=base.k_zero,
        k_low=base.k_low,
        k_toe=fit[2],
        curviness=base.curviness,
    )
    fpe = fiber_force_length_curve(settings)
    ecm = ecm_half_curve(settings, p.sarcomere.ecm_fraction)
    f1, f2 = titin_curves(fpe, settings, ecm, p.sarcomere.ecm_fraction, titin_geometry(p))
    for name, curve in (
        ("fiber_force_length", fpe),
        ("ecm_half", ecm),
        ("titin_proximal", f1),
        ("titin_distal", f2),
    ):
        t = TABLES[set_name][name]
        ours = _flatten(curve.control_points, curve.x_end, curve.y_end, curve.dydx_end)
        ref = _flatten(t["control_points"], t["x_end"], t["y_end"], t["dydx_end"])
        # the spec's fit values are themselves rounded to 9-10 digits: allow 2e-9 relative
        _check(ours, ref, 2e-9)


def test_rigid_tendon_shares_et_curves(presets):
    """Curves the spec does not list for RT are the ET ones (spec §4.9, §5.2)."""
    et, rt = presets["cat_elastic"], presets["cat_rigid"]
    for name in ("active_force_length", "force_velocity", "tendon_force_length",
                 "tendon_stiffness", "compressive"):
        np.testing.assert_array_equal(et.curves[name].control_points,
                                      rt.curves[name].control_points)
