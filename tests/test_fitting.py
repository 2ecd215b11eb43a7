"""Tests of the data-only fits (issue 6): tendon damping, titin geometry, passive f^PE."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.refdata import bundled_root, reference_data_record

#: the bundled reference data (the fits' default)
REF = bundled_root()


# ---------------------------------------------------------------------------- tendon damping


def _write_netti(root: Path, ratio: float) -> None:
    """A synthetic Netti folder in which E'' = ratio * E' at every load and frequency."""
    d = root / "netti1996"
    d.mkdir(parents=True)
    loads = (5, 10, 20, 30, 40, 60)
    f = np.array([0.5, 1.0, 5.0, 10.0, 20.0])
    fig5, fig9 = [], []
    for L in loads:
        e1 = 10.0 * L + 3.0 * f
        fig5 += [f"x,{L}"] + [f"{a},{b}" for a, b in zip(f, e1, strict=True)] + [""]
        fig9 += [f"x,{L}"] + [f"{a},{ratio * b}" for a, b in zip(f, e1, strict=True)] + [""]
    (d / "Netti1996Figure5.csv").write_text("\n".join(fig5))
    (d / "Netti1996Figure9.csv").write_text("\n".join(fig9))
    (d / "Netti1996Figure7.csv").write_text("x,10Hz\n5,100\n60,700\n\nx,1Hz\n5,90\n60,650\n")


def test_tendon_damping_recovers_synthetic_ratio(tmp_path):
    from vexatlab.fitting.tendon_damping import fit_tendon_damping

    _write_netti(tmp_path, 0.0731)
    fit = fit_tendon_damping(tmp_path)
    assert fit.tendon_damping_linear_s == pytest.approx(0.0731, rel=1e-12)
    assert fit.relative_residual < 1e-12


def test_tendon_damping_missing_load_is_reported(tmp_path):
    from vexatlab.fitting.tendon_damping import fit_tendon_damping

    _write_netti(tmp_path, 0.05)
    with pytest.raises(ValueError, match="static load 15 N"):
        fit_tendon_damping(tmp_path, loads_N=(5.0, 15.0))


def test_tendon_damping_netti():
    from vexatlab.fitting.tendon_damping import fit_tendon_damping

    fit = fit_tendon_damping(REF)
    assert fit.tendon_damping_linear_s == pytest.approx(0.05658, rel=1e-3)
    assert fit.relative_residual == pytest.approx(0.200, abs=0.002)
    assert fit.modulus_scale_MPa == pytest.approx(815.76)
    # spec (d) table of interpolated moduli (MPa, 1 decimal / 2 decimals)
    e1 = [
        [82.9, 124.8],
        [188.7, 226.8],
        [355.7, 394.0],
        [504.0, 551.7],
        [605.7, 662.9],
        [734.7, 806.1],
    ]
    e2 = [
        [11.95, 15.48],
        [19.27, 20.80],
        [29.65, 25.39],
        [31.77, 28.00],
        [36.01, 31.91],
        [40.70, 36.92],
    ]
    np.testing.assert_allclose(fit.storage_modulus_MPa, e1, atol=0.06)
    np.testing.assert_allclose(fit.loss_modulus_MPa, e2, atol=0.006)


# ---------------------------------------------------------------------------- titin geometry


def test_titin_geometry_table2_and_scaling():
    from vexatlab.fitting.titin_geometry import fit_titin_geometry

    fit = fit_titin_geometry(REF)
    assert fit.line_a_um == pytest.approx((0.1564, -0.1371), abs=5e-5)
    assert fit.line_b_um == pytest.approx((0.4226, -0.6737), abs=5e-5)
    t2 = fit.table2()["human"]
    expected = {"IgP": (0.177, -0.101), "PEVK": (0.266, -0.197), "IgD": (0.057, -0.033)}
    for seg, (a, b) in expected.items():
        assert round(t2[seg][0], 3) == a
        assert round(t2[seg][1], 3) == b
    cat = fit.animals["cat"]
    assert cat.stretch_rates == pytest.approx((0.176649547, 0.266199129, 0.0571513239), rel=1e-8)
    assert (cat.igp_domains, cat.pevk_residues, cat.igd_domains) == pytest.approx(
        (60.5137615, 1934.66055, 19.5779817), rel=1e-8
    )
    assert (
        cat.igp_length_at_optimum_norm,
        cat.pevk_length_at_optimum_norm,
        cat.igd_free_length_at_optimum_norm,
    ) == pytest.approx((0.0634122, 0.0449381, 0.0205157), abs=1e-7)
    rabbit = fit.animals["rabbit"]
    assert (rabbit.igp_domains, rabbit.pevk_residues, rabbit.igd_domains) == pytest.approx(
        (45.1, 695.0, 22.0)
    )
    assert rabbit.stretch_rates == pytest.approx((0.259346, 0.114144, 0.126510), abs=1e-6)
    assert (
        rabbit.igp_contour_length_norm,
        rabbit.pevk_contour_length_norm,
        rabbit.igd_contour_length_norm,
    ) == pytest.approx((0.458333, 0.107358, 0.223577), abs=1e-6)


def test_titin_geometry_matches_cat_preset():
    from vexatlab.fitting.titin_geometry import fit_titin_geometry
    from vexatlab.presets import cat_soleus

    p = cat_soleus()
    for key, value in fit_titin_geometry(REF).parameter_updates("cat").items():
        assert value == pytest.approx(getattr(p.sarcomere, key), rel=1e-9), key


def test_titin_scaling_rejects_bad_counts():
    from vexatlab.fitting.titin_geometry import HUMAN_TITIN, TitinSegmentLines, scale_titin_lines

    ref = TitinSegmentLines((0.17, -0.27), (0.27, -0.54), (0.06, -0.09))
    with pytest.raises(ValueError, match="pevk_residues"):
        scale_titin_lines(ref, HUMAN_TITIN, (50.0, -1.0, 22.0), 0.8)


# ---------------------------------------------------------------------------- passive f^PE


def test_passive_force_length_herzog_leonard():
    from vexatlab.fitting.passive_force_length import fit_passive_force_length

    fit = fit_passive_force_length(REF)
    assert fit.points.shape == (11, 2)
    assert fit.length_zero_norm == pytest.approx(0.871524586, rel=1e-4)
    assert fit.length_toe_norm == pytest.approx(1.386577198, rel=1e-4)
    assert fit.k_toe == pytest.approx(3.883098448, rel=1e-4)
    assert fit.optimizer["active_bounds"] == [0, 0]


def test_passive_fit_recovers_a_synthetic_curve(tmp_path):
    """Data sampled from a known f^PE through the same mapping are fitted back."""
    from vexatlab.fitting import passive_force_length as pfl

    arch = pfl.CAT_SOLEUS_ARCHITECTURE
    true, _ = pfl.passive_curve(0.9, 0.55)
    # build a fake F49/L49 trace whose mapped points lie on `true`
    import math

    lo, h = (
        arch["optimal_fiber_length_m"],
        arch["optimal_fiber_length_m"] * math.sin(arch["pennation_angle_rad"]),
    )
    tendon = pfl.tendon_force_length_curve_2019(arch["tendon_strain_at_one_norm_force"])
    lce_left = lo * (1 - arch["myosin_bare_half_length_norm"])
    path0 = lce_left * math.cos(math.asin(h / lce_left)) + arch["tendon_slack_length_m"] * (
        1 + arch["tendon_strain_at_one_norm_force"]
    )
    lce_n = np.linspace(0.95, 1.25, 300)
    rows = []
    for i, x in enumerate(lce_n):
        lce = x * lo
        lat = math.sqrt(lce**2 - h**2)
        f = true(x) * arch["max_isometric_force_N"] * lat / lce
        lt = tendon.x_given_y(f / arch["max_isometric_force_N"]) * arch["tendon_slack_length_m"]
        rows.append((i * 0.01, f, (lat + lt - path0) * 1000.0))
    d = tmp_path / "herzog-leonard2002"
    d.mkdir()
    lines = ["Time (s),F49 (N),L49 (mm)"] + [f"{t},{float(f)!r},{float(L)!r}" for t, f, L in rows]
    (d / "dataHerzogLeonard2002Figure6and7A.csv").write_text("\n".join(lines) + "\n")
    fit = pfl.fit_passive_force_length(tmp_path)
    assert fit.length_zero_norm == pytest.approx(0.9, abs=1e-6)
    assert fit.length_toe_norm == pytest.approx(1.45, abs=1e-6)


def test_passive_mapping_rejects_negative_lengths():
    from vexatlab.fitting import passive_force_length as pfl

    arch = dict(pfl.CAT_SOLEUS_ARCHITECTURE, optimal_fiber_length_m=-0.04)
    hl = {"F49_N": np.ones(30), "L49_mm": np.linspace(0, 9, 30)}
    with pytest.raises(ValueError, match="optimal_fiber_length_m = -0.04"):
        pfl.herzog_leonard_passive_points(hl, arch)


# ---------------------------------------------------------------------------- CLI


def test_cli_fit_tendon_damping_writes_loadable_outputs(tmp_path):
    from vexatlab.cli import main
    from vexatlab.params import MuscleParameters
    from vexatlab.presets import cat_soleus

    res = CliRunner().invoke(main, ["fit", "tendon-damping", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    p = MuscleParameters.from_toml(tmp_path / "tendon_damping.toml")
    report = json.loads((tmp_path / "tendon_damping.json").read_text())
    assert report["inputs"]["reference_data"] == reference_data_record()  # bundled by default
    assert report["inputs"]["reference_data"]["source"] == "bundled"
    u = report["result"]["tendon_damping_linear_s"]
    assert p.architecture.tendon_damping_linear_s == u
    assert p.replace(tendon_damping_linear_s=0.0565) == cat_soleus()
    assert {f["file"] for f in report["data_files"]} >= {"netti1996/Netti1996Figure5.csv"}
    assert all(len(f["sha256"]) == 64 for f in report["data_files"])
    assert "numpy" in report["versions"]
    assert abs(report["expected"]["tendon_damping_linear_s"]["relative_error"]) < 0.01
    assert (tmp_path / "tendon_damping.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_fit_passive_and_titin(tmp_path):
    from vexatlab.cli import main
    from vexatlab.params import MuscleParameters
    from vexatlab.presets import cat_soleus

    for sub in ("passive-force-length", "titin-geometry"):
        res = CliRunner().invoke(main, ["fit", sub, "--out", str(tmp_path)])
        assert res.exit_code == 0, res.output
    ref = cat_soleus()
    p = MuscleParameters.from_toml(tmp_path / "passive_force_length.toml")
    assert p.curve_settings.passive_length_zero_norm == pytest.approx(
        ref.curve_settings.passive_length_zero_norm, rel=1e-5
    )
    assert p.curve_settings.passive_k_toe == pytest.approx(
        ref.curve_settings.passive_k_toe, rel=1e-5
    )
    q = MuscleParameters.from_toml(tmp_path / "titin_geometry.toml")
    assert q.sarcomere.pevk_stretch_rate == pytest.approx(
        ref.sarcomere.pevk_stretch_rate, rel=1e-12
    )


def test_cli_bad_reference_folder_exit_2(tmp_path):
    from vexatlab.cli import main

    res = CliRunner().invoke(
        main,
        [
            "fit",
            "tendon-damping",
            "--reference-data",
            str(tmp_path / "none"),
            "--out",
            str(tmp_path),
        ],
    )
    assert res.exit_code == 2
    assert f"{tmp_path / 'none'}: reference-data folder not found" in res.output
    assert not (tmp_path / "tendon_damping.toml").exists()


def test_cli_fit_override_folder_is_used_and_recorded(tmp_path):
    from vexatlab.cli import main

    copy = tmp_path / "ref"
    shutil.copytree(REF, copy)
    args = ["fit", "tendon-damping", "--reference-data", str(copy), "--out", str(tmp_path / "o")]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    report = json.loads((tmp_path / "o" / "tendon_damping.json").read_text())
    record = report["inputs"]["reference_data"]
    assert record["source"] == "directory" and record["path"] == str(copy.resolve())
    assert record["sha256"] == reference_data_record()["sha256"]  # a byte-identical copy
    # a corrupt cell in the override is a one-line error naming the file and the line
    bad = copy / "netti1996" / "Netti1996Figure9.csv"
    bad.write_text(bad.read_text().replace("\n", "\n1.0,x1\n", 1))
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, res.output
    assert f"{bad}:2: y value 'x1' is not a number" in res.output
    assert "Traceback" not in res.output


def test_cli_bad_params_file_exit_2(tmp_path):
    from vexatlab.cli import main

    _write_netti(tmp_path, 0.05)
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = = not toml")
    res = CliRunner().invoke(
        main,
        [
            "fit",
            "tendon-damping",
            "--reference-data",
            str(tmp_path),
            "--params",
            str(bad),
            "--out",
            str(tmp_path / "o"),
        ],
    )
    assert res.exit_code == 2
    assert "not valid TOML" in res.output


def test_rigid_tendon_passive_refit_matches_the_rt_preset():
    from vexatlab.fitting.passive_force_length import fit_rigid_tendon_passive
    from vexatlab.presets import cat_soleus

    et = cat_soleus("elastic").curve_settings
    rt = cat_soleus("rigid").curve_settings
    fit = fit_rigid_tendon_passive(
        (et.passive_length_zero_norm, et.passive_length_toe_norm, et.passive_k_toe)
    )
    assert fit.length_zero_norm == pytest.approx(rt.passive_length_zero_norm, rel=1e-6)
    assert fit.length_toe_norm == pytest.approx(rt.passive_length_toe_norm, rel=1e-6)
    assert fit.k_toe == pytest.approx(rt.passive_k_toe, rel=1e-6)
    assert fit.k_num == pytest.approx(1.9616, abs=1e-4)
    assert fit.residual_rms < 1e-3


def test_max_isometric_force_from_herzog_leonard():
    from vexatlab.fitting.max_isometric_force import fit_max_isometric_force
    from vexatlab.presets import cat_soleus

    fit = fit_max_isometric_force(REF)
    assert fit.max_isometric_force_N == pytest.approx(
        cat_soleus().architecture.max_isometric_force_N, rel=1e-9
    )
    assert fit.peak_isometric_force_N == pytest.approx(21.95, abs=0.01)
    assert 2440 <= fit.passive_row_1_based <= 5454
