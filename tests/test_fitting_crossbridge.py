"""Tests of the crossbridge (XE) fit to Kirsch et al. 1994 (issue 6, spec (e) step 4)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.fitting import crossbridge as xb
from vexatlab.refdata import bundled_root

REF = bundled_root()


@pytest.mark.parametrize(
    "tendon, expected",
    [
        ("elastic", (49.1138626, 0.346562816)),
        ("rigid", (41.7974401, 0.338204295)),
    ],
)
def test_fig12_fit_matches_the_reference(tendon, expected):
    fit = xb.fit_crossbridge(REF, tendon=tendon, figure="fig12")
    assert fit.target_stiffness_N_per_m == pytest.approx(2475.0, rel=1e-3)
    assert fit.target_damping_Ns_per_m == pytest.approx(19.8, rel=2e-3)
    assert fit.operating_point["tendon_force_N"] == pytest.approx(5.0, abs=1e-9)
    assert fit.crossbridge_stiffness_norm == pytest.approx(expected[0], rel=1e-2)
    assert fit.crossbridge_damping_norm == pytest.approx(expected[1], rel=1e-2)


def _fig3_data():
    from vexatlab.refdata import read_format_a

    g = read_format_a(REF / xb.FILES["fig3_gain"])["Curve1"]
    p = read_format_a(REF / xb.FILES["fig3_phase"])["Curve1"]
    f = np.arange(4.0, 91.0)
    gs, ps = g[np.argsort(g[:, 0])], p[np.argsort(p[:, 0])]
    G = np.interp(f, gs[:, 0], gs[:, 1]) * 1000
    P = np.radians(np.interp(f, ps[:, 0], ps[:, 1]))

    def errors(k, b):
        h = k + 1j * 2 * np.pi * f * b
        return ((abs(h) - G) / G[-1]) ** 2 + ((np.angle(h) - P) / P[-1]) ** 2

    return g, p, errors


def test_fig3_spring_damper_is_the_minimum_of_the_reference_objective():
    """The reference hands r_i = e_i/N to lsqnonlin, which minimises sum r_i^2 (quartic)."""
    g, p, errors = _fig3_data()
    k, d, info = xb.fig3_spring_damper(g, p)

    def quartic(k, b):
        return np.sum((errors(k, b) / len(errors(k, b))) ** 2)

    best = quartic(k, d)
    assert best == pytest.approx(info["passes"][-1]["objective"], rel=1e-9)
    for dk, dd in ((1.001, 1), (0.999, 1), (1, 1.001), (1, 0.999)):
        assert quartic(k * dk, d * dd) > best
    # the converged minimum's own value (measured 3472.0006 N/m, 9.008651 N·s/m)
    assert k == pytest.approx(3472.0, rel=1e-4)
    assert d == pytest.approx(9.00865, rel=1e-4)
    # ... which is not the minimum of the plain mean squared error (3529.57 N/m, 8.93694)
    assert np.mean(errors(3529.57, 8.93694)) < np.mean(errors(k, d))


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_fig3_fit_within_one_percent(tendon):
    # measured 74.464 / 0.15472 (ET) and 59.072 / 0.15337 (RT); the reference's parameter
    # dumps: 74.4991 / 0.154681 and 59.0778 / 0.153363
    fit = xb.fit_crossbridge(REF, tendon=tendon, figure="fig3")
    ek, eb = xb.EXPECTED[(tendon, "fig3")]
    assert fit.crossbridge_stiffness_norm == pytest.approx(ek, rel=1e-2)
    assert fit.crossbridge_damping_norm == pytest.approx(eb, rel=1e-2)
    assert fit.operating_point["tendon_force_N"] == pytest.approx(5.0, abs=1e-9)


def test_rigid_tendon_inversion_is_affine_in_the_target():
    p = xb.prefit_parameters("rigid")
    k1, d1, _ = xb.crossbridge_from_impedance(p, 1000.0, 10.0)
    k2, d2, _ = xb.crossbridge_from_impedance(p, 2000.0, 20.0)
    k3, d3, _ = xb.crossbridge_from_impedance(p, 3000.0, 30.0)
    assert k3 - k2 == pytest.approx(k2 - k1, rel=1e-9)
    assert d3 - d2 == pytest.approx(d2 - d1, rel=1e-9)
    assert k2 > k1 > 0 and d2 > d1 > 0


def test_target_stiffer_than_the_tendon_is_rejected():
    p = xb.prefit_parameters("elastic")
    with pytest.raises(ValueError, match="must be stiffer"):
        xb.crossbridge_from_impedance(p, 1e6, 10.0)
    with pytest.raises(ValueError, match="stiffness_N_per_m = -1.0"):
        xb.crossbridge_from_impedance(p, -1.0, 10.0)


def test_cli_fit_crossbridge(tmp_path):
    from vexatlab.cli import main
    from vexatlab.params import MuscleParameters
    from vexatlab.presets import cat_soleus

    res = CliRunner().invoke(
        main,
        [
            "fit",
            "crossbridge",
            "--reference-data",
            str(REF),
            "--tendon",
            "rigid",
            "--out",
            str(tmp_path),
        ],
    )
    assert res.exit_code == 0, res.output
    p = MuscleParameters.from_toml(tmp_path / "crossbridge_fig12_RT.toml")
    ref = cat_soleus(tendon="rigid")
    assert p.sarcomere.crossbridge_stiffness_norm == pytest.approx(
        ref.sarcomere.crossbridge_stiffness_norm, rel=1e-2
    )
    # the calibrated f^L follows the new k~x (Delta^L = -2/k~x)
    assert p.sarcomere.force_length_offset_norm == pytest.approx(
        -2.0 / p.sarcomere.crossbridge_stiffness_norm
    )
    rep = json.loads((tmp_path / "crossbridge_fig12_RT.json").read_text())
    assert abs(rep["expected"]["crossbridge_stiffness_norm"]["relative_error"]) < 0.01


def test_cli_fit_crossbridge_fig3_reports_the_objective(tmp_path):
    from vexatlab.cli import main

    args = ["fit", "crossbridge", "--reference-data", str(REF), "--figure", "fig3"]
    res = CliRunner().invoke(main, [*args, "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    rep = json.loads((tmp_path / "crossbridge_fig3_ET.json").read_text())
    for key in ("crossbridge_stiffness_norm", "crossbridge_damping_norm"):
        assert abs(rep["expected"][key]["relative_error"]) < 0.01
    assert "r_i^2" in json.dumps(rep)
