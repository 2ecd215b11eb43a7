"""Tests of the crossbridge (XE) fit to Kirsch et al. 1994 (issue 6, spec (e) step 4)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from tests.test_fitting import REF, needs_data
from vexatlab.fitting import crossbridge as xb


@needs_data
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


@needs_data
def test_fig3_spring_damper_is_the_minimum_of_the_reference_objective():
    from vexatlab.fitting._data import read_series_blocks

    g = read_series_blocks(REF / xb.FILES["fig3_gain"])["Curve1"]
    p = read_series_blocks(REF / xb.FILES["fig3_phase"])["Curve1"]
    k, d, info = xb.fig3_spring_damper(g, p)
    f = np.arange(4.0, 91.0)
    w = 2 * np.pi * f
    gs, ps = g[np.argsort(g[:, 0])], p[np.argsort(p[:, 0])]
    G = np.interp(f, gs[:, 0], gs[:, 1]) * 1000
    P = np.radians(np.interp(f, ps[:, 0], ps[:, 1]))

    def sse(k, b):
        h = k + 1j * w * b
        return np.mean(((abs(h) - G) / G[-1]) ** 2 + ((np.angle(h) - P) / P[-1]) ** 2)

    best = sse(k, d)
    assert best == pytest.approx(info["passes"][-1]["sse"], rel=1e-9)
    for dk, dd in ((1.01, 1), (0.99, 1), (1, 1.01), (1, 0.99)):
        assert sse(k * dk, d * dd) > best


@needs_data
@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_fig3_fit_close_to_the_paper(tendon):
    fit = xb.fit_crossbridge(REF, tendon=tendon, figure="fig3")
    ek, eb = xb.EXPECTED[(tendon, "fig3")]
    # measured 76.04 / 0.1535 (ET) and 60.07 / 0.1521 (RT): within 2.5 % of the paper
    assert fit.crossbridge_stiffness_norm == pytest.approx(ek, rel=0.025)
    assert fit.crossbridge_damping_norm == pytest.approx(eb, rel=0.015)


@needs_data
@pytest.mark.xfail(
    strict=True,
    reason="the Fig. 3 spring-damper minimum (k_mt 3530 N/m) is not "
    "the reference's (about 3473 N/m); k~x lands 2.1 % above 74.5",
)
def test_fig3_fit_within_one_percent():
    fit = xb.fit_crossbridge(REF, tendon="elastic", figure="fig3")
    assert fit.crossbridge_stiffness_norm == pytest.approx(74.5, rel=1e-2)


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


@needs_data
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
