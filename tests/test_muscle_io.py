"""Tests of `muscle new`, the OpenSim reader and `muscle from-opensim` (issue 6)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.fitting.architecture import muscle_from_architecture
from vexatlab.models import registry
from vexatlab.muscle_io import (
    OsimError,
    list_muscles,
    muscle_parameters_from_osim,
    read_osim_muscle,
)
from vexatlab.params import MuscleParameters
from vexatlab.presets import cat_soleus

FIXTURE = Path(__file__).parent / "fixtures" / "opensim" / "two_muscle_model.osim"
CAT = dict(
    max_isometric_force_N=21.498134256437858,
    optimal_fiber_length_m=0.027 / 0.63,
    pennation_deg=7.0,
    max_contraction_velocity_lo_per_s=4.65,
    tendon_slack_length_m=0.027 * (0.027 / 0.63) / 0.038,
)


def _cat_user_muscle(**kw):
    return muscle_from_architecture(
        CAT["max_isometric_force_N"],
        CAT["optimal_fiber_length_m"],
        math.radians(CAT["pennation_deg"]),
        CAT["max_contraction_velocity_lo_per_s"],
        CAT["tendon_slack_length_m"],
        **kw,
    )


def _same_model(p: MuscleParameters, q: MuscleParameters, rtol: float = 1e-9) -> None:
    """Every numeric field and every curve's control points agree within rtol."""
    for part in ("architecture", "sarcomere", "activation", "curve_settings"):
        a, b = getattr(p, part), getattr(q, part)
        for f in dataclasses.fields(a):
            assert getattr(a, f.name) == pytest.approx(getattr(b, f.name), rel=rtol, abs=1e-15), (
                part,
                f.name,
            )
    assert (p.tendon, p.model, p.use_calibrated_curves, p.use_wlc_titin) == (
        q.tendon,
        q.model,
        q.use_calibrated_curves,
        q.use_wlc_titin,
    )
    assert set(p.curves) == set(q.curves)
    for k in p.curves:
        np.testing.assert_allclose(
            p.curves[k].control_points, q.curves[k].control_points, rtol=rtol, atol=1e-15, err_msg=k
        )


# ---------------------------------------------------------------------------- muscle new


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
@pytest.mark.parametrize("model", ["vexat", "hill"])
def test_cat_numbers_reproduce_the_preset(tendon, model):
    _same_model(
        _cat_user_muscle(tendon=tendon, model=model),
        cat_soleus(tendon=tendon, fit="fig12", model=model),
    )


@pytest.mark.parametrize("model", ["vexat", "hill"])
def test_cat_numbers_reproduce_the_preset_simulation(model):
    from vexatlab.simulate import kirsch_activation, kirsch_operating_point, simulate

    t = np.linspace(0.0, 0.2, 201)
    forces = []
    for prm in (_cat_user_muscle(model=model), cat_soleus(model=model)):
        lp0 = kirsch_operating_point(prm)
        a = kirsch_activation(prm, lp0, 5.0)
        lp = lp0 + 1e-4 * np.sin(2 * np.pi * 10 * t)
        dlp = 1e-4 * 2 * np.pi * 10 * np.cos(2 * np.pi * 10 * t)
        forces.append(np.asarray(simulate(model, prm, t, lp, dlp, a).tendon_force_N))
    np.testing.assert_allclose(forces[0], forces[1], rtol=1e-9, atol=0.0)


def test_other_numbers_change_only_the_architecture():
    p = muscle_from_architecture(800.0, 0.09, 0.3, 9.0, 0.25, activation_time_constant_s=0.02)
    q = cat_soleus()
    assert p.sarcomere == q.sarcomere and p.curve_settings == q.curve_settings
    assert p.architecture.max_isometric_force_N == 800.0
    assert p.architecture.pennation_angle_rad == 0.3
    assert p.activation.activation_time_constant_s == 0.02
    assert p.activation.deactivation_time_constant_s == q.activation.deactivation_time_constant_s
    # the compressive curve depends on cos(alpha_o): it must follow the new pennation
    assert p.curves["compressive"].x_end[1] == pytest.approx(
        p.curves["compressive"].x_end[0] + math.cos(0.3) / 10.0, rel=1e-9
    )


@pytest.mark.parametrize(
    "bad, match",
    [
        (dict(max_isometric_force_N=-5.0), "max_isometric_force_N = -5.0"),
        (dict(optimal_fiber_length_m=0.0), "optimal_fiber_length_m = 0.0"),
        (dict(tendon_slack_length_m=-0.1), "tendon_slack_length_m = -0.1"),
        (dict(pennation_angle_rad=2.0), r"pennation_angle_rad = 2.0 .*\[0, pi/2\)"),
        (dict(max_contraction_velocity_lo_per_s=float("nan")), "max_contraction_velocity"),
    ],
)
def test_bad_architecture_is_named(bad, match):
    args = dict(
        max_isometric_force_N=20.0,
        optimal_fiber_length_m=0.04,
        pennation_angle_rad=0.1,
        max_contraction_velocity_lo_per_s=4.0,
        tendon_slack_length_m=0.03,
    )
    args.update(bad)
    with pytest.raises(ValueError, match=match):
        muscle_from_architecture(**args)


def test_cli_muscle_new_writes_a_loadable_preset_copy(tmp_path):
    out = tmp_path / "muscle.toml"
    res = CliRunner().invoke(
        main,
        [
            "muscle",
            "new",
            "--max-isometric-force-N",
            repr(CAT["max_isometric_force_N"]),
            "--optimal-fiber-length-m",
            repr(CAT["optimal_fiber_length_m"]),
            "--pennation-deg",
            "7",
            "--max-contraction-velocity",
            "4.65",
            "--tendon-slack-length-m",
            repr(CAT["tendon_slack_length_m"]),
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    p = MuscleParameters.from_toml(out)
    _same_model(p, cat_soleus())
    rec = json.loads(out.with_suffix(".json").read_text())
    assert rec["inputs"]["pennation_deg"] == 7.0 and "numpy" in rec["versions"]


def test_cli_muscle_new_rejects_bad_values(tmp_path):
    base = [
        "muscle",
        "new",
        "--max-isometric-force-N",
        "10",
        "--optimal-fiber-length-m",
        "0.04",
        "--max-contraction-velocity",
        "4",
        "--tendon-slack-length-m",
        "0.03",
        "--out",
        str(tmp_path / "m.toml"),
    ]
    res = CliRunner().invoke(main, [*base, "--pennation-deg", "95"])
    assert res.exit_code == 2 and "[0, 90) deg" in res.output
    res = CliRunner().invoke(
        main, [*base[:4], "--optimal-fiber-length-m=-0.04", *base[6:], "--pennation-deg", "5"]
    )
    assert res.exit_code == 2 and "optimal_fiber_length_m = -0.04" in res.output
    assert not (tmp_path / "m.toml").exists()


# ---------------------------------------------------------------------------- OpenSim reader


def test_fixture_written_by_opensim():
    text = FIXTURE.read_text()
    assert '<OpenSimDocument Version="40600">' in text
    assert list_muscles(FIXTURE) == [
        ("cat_soleus", "Millard2012EquilibriumMuscle"),
        ("thelen_muscle", "Thelen2003Muscle"),
    ]


def test_read_thelen_muscle_numbers():
    m = read_osim_muscle(FIXTURE, "thelen_muscle")
    assert m.type == "Thelen2003Muscle"
    stated = {
        "max_isometric_force": 1500.0,
        "optimal_fiber_length": 0.12,
        "tendon_slack_length": 0.25,
        "pennation_angle_at_optimal": 0.2,
        "max_contraction_velocity": 10.0,
        "activation_time_constant": 0.015,
        "deactivation_time_constant": 0.05,
    }
    assert {k: m.values[k] for k in stated} == stated
    # OpenSim omitted Thelen's curve properties: the class defaults (Thelen2003Muscle.cpp)
    assert m.defaults_used["FmaxTendonStrain"] == 0.04
    assert "GeometryPath" in m.ignored
    assert not m.unmapped
    # Thelen's closed-form curves: the thelen2003 model, property for property
    p, rec = muscle_parameters_from_osim(FIXTURE, "thelen_muscle")
    assert type(p).__name__ == "Thelen2003Parameters" and p.tendon == "elastic"
    assert (p.max_isometric_force_N, p.optimal_fiber_length_m, p.tendon_slack_length_m,
            p.pennation_angle_at_optimal_rad, p.fmax_tendon_strain, p.kshape_passive) == (
        1500.0, 0.12, 0.25, 0.2, 0.04, 5.0)  # fmt: skip
    assert not rec.unmapped
    # onto the VEXAT model the curve properties cannot be carried: an error naming them
    with pytest.raises(OsimError, match="KshapeActive = 0.45.*--allow-unmapped"):
        muscle_parameters_from_osim(FIXTURE, "thelen_muscle", model="vexat")
    p, rec = muscle_parameters_from_osim(FIXTURE, "thelen_muscle", model="vexat",
                                         allow_unmapped=True)  # fmt: skip
    assert p.architecture.optimal_fiber_length_m == 0.12
    assert p.architecture.tendon_strain_at_one_norm_force == 0.04
    assert p.tendon == "elastic" and "Flen" in rec.unmapped


def test_thelen_with_a_rigid_tendon_is_refused_as_opensim_refuses_it(tmp_path):
    g = tmp_path / "rigid.osim"
    text = FIXTURE.read_text()
    i = text.index('<Thelen2003Muscle name="thelen_muscle">')
    j = text.index(">", i) + 1
    g.write_text(text[:j] + "<ignore_tendon_compliance>true</ignore_tendon_compliance>"
                 + text[j:])  # fmt: skip
    with pytest.raises(OsimError, match="ignore_tendon_compliance = true.*not currently"):
        muscle_parameters_from_osim(g, "thelen_muscle")


def test_osim_cat_soleus_onto_vexat_keeps_the_architecture_only():
    """Onto the VEXAT model a Millard muscle keeps its architecture; its curve properties are
    unmapped (an error unless allowed) and the omitted tendon strain is OpenSim's default 0.049,
    not the cat's 0.0458."""
    with pytest.raises(OsimError, match="onto the vexat model.*ActiveForceLengthCurve"):
        muscle_parameters_from_osim(FIXTURE, "cat_soleus", model="vexat")
    p, m = muscle_parameters_from_osim(FIXTURE, "cat_soleus", model="vexat", allow_unmapped=True)
    assert m.type == "Millard2012EquilibriumMuscle"
    assert not any(k in m.defaults_used for k in ("max_isometric_force", "optimal_fiber_length"))
    assert "ForceVelocityCurve/isometric_slope" in m.unmapped and "fiber_damping" in m.unmapped
    assert p.architecture.tendon_strain_at_one_norm_force == 0.049
    _same_model(p, cat_soleus().replace(tendon_strain_at_one_norm_force=0.049))


def test_osim_cat_soleus_onto_hill_uses_opensim_curves():
    p, m = muscle_parameters_from_osim(FIXTURE, "cat_soleus")
    assert p.model == "hill" and p.opensim is not None and not m.unmapped
    assert p.opensim.tendon_force_length.strain_at_one_norm_force == 0.049
    assert p.architecture.tendon_strain_at_one_norm_force == 0.049
    # OpenSim's force-velocity slope at zero velocity is its isometric_slope, 5 (the cat's 6.94)
    assert p.curves["force_velocity"](0.0, der=1) == pytest.approx(5.0, rel=1e-12)
    assert cat_soleus(model="hill").curves["force_velocity"](0.0, der=1) > 6.9


def _edit(tmp_path: Path, old: str, new: str) -> Path:
    text = FIXTURE.read_text()
    assert old in text
    f = tmp_path / "edited.osim"
    f.write_text(text.replace(old, new, 1))
    return f


def test_bad_osim_files(tmp_path):
    notxml = tmp_path / "a.osim"
    notxml.write_text("this is not <xml")
    with pytest.raises(OsimError, match="not an XML file"):
        read_osim_muscle(notxml, "cat_soleus")
    other = tmp_path / "b.osim"
    other.write_text("<html><body/></html>")
    with pytest.raises(OsimError, match="not an OpenSim model"):
        read_osim_muscle(other, "cat_soleus")
    with pytest.raises(OsimError, match="no muscle named 'gastroc'.*cat_soleus"):
        read_osim_muscle(FIXTURE, "gastroc")
    with pytest.raises(OsimError, match="no such file"):
        read_osim_muscle(tmp_path / "missing.osim", "cat_soleus")
    f = _edit(tmp_path, "<optimal_fiber_length>0.042857142857142858</optimal_fiber_length>", "")
    # as OpenSim: an omitted property takes the class default, which is said (and warned about
    # for the muscle's size)
    m = read_osim_muscle(f, "cat_soleus")
    assert m.defaults_used["optimal_fiber_length"] == 0.1
    assert "max_isometric_force" not in m.defaults_used
    assert m.origins["optimal_fiber_length"] == "class default"
    assert m.origins["max_isometric_force"].startswith("file (line ")
    assert any("optimal_fiber_length" in w and "class default 0.1" in w for w in m.warnings)
    f = _edit(tmp_path, "<tendon_slack_length>0.030451127819548875<", "<tendon_slack_length>-0.03<")
    with pytest.raises(OsimError, match=r"tendon_slack_length = -0.03 m .*\(0, inf\)"):
        read_osim_muscle(f, "cat_soleus")
    f = _edit(tmp_path, "<max_isometric_force>1500<", "<max_isometric_force>lots<")
    with pytest.raises(OsimError, match="'lots' is not a number"):
        read_osim_muscle(f, "thelen_muscle")
    g = _edit(tmp_path, "Thelen2003Muscle name", "RigidTendonMuscle name")
    g.write_text(g.read_text().replace("</Thelen2003Muscle>", "</RigidTendonMuscle>"))
    with pytest.raises(OsimError, match="is a RigidTendonMuscle; supported"):
        read_osim_muscle(g, "thelen_muscle")
    f = _edit(
        tmp_path, "<max_contraction_velocity>10<", "<Kshape>3</Kshape><max_contraction_velocity>10<"
    )
    with pytest.raises(OsimError, match="property <Kshape> this reader does not know"):
        read_osim_muscle(f, "thelen_muscle")


def test_osim_tendon_strain_and_rigid_tendon_are_mapped(tmp_path):
    f = _edit(
        tmp_path,
        "<!--All properties of this object have their default values.-->\n"
        "\t\t\t\t\t</TendonForceLengthCurve>",
        "<strain_at_one_norm_force>0.06</strain_at_one_norm_force>"
        "</TendonForceLengthCurve><ignore_tendon_compliance>true</ignore_tendon_compliance>",
    )
    p, m = muscle_parameters_from_osim(f, "cat_soleus")
    assert p.architecture.tendon_strain_at_one_norm_force == 0.06
    assert p.opensim.tendon_force_length.strain_at_one_norm_force == 0.06
    assert p.tendon == "rigid" and m.ignore_tendon_compliance is True
    assert m.values["TendonForceLengthCurve/strain_at_one_norm_force"] == 0.06


def test_cli_from_opensim(tmp_path):
    out = tmp_path / "soleus.toml"
    res = CliRunner().invoke(
        main, ["muscle", "from-opensim", str(FIXTURE), "--muscle", "cat_soleus", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert "(hill model;" in res.output and "ignored  GeometryPath" in res.output
    p = MuscleParameters.from_toml(out)
    assert p.opensim is not None and p.opensim.fiber_damping == 0.1
    rec = json.loads(out.with_suffix(".json").read_text())
    assert len(rec["inputs"]["model_file"]["sha256"]) == 64
    assert rec["mapping"]["values"]["max_isometric_force"] == CAT["max_isometric_force_N"]
    res = CliRunner().invoke(
        main,
        [
            "muscle",
            "from-opensim",
            str(FIXTURE),
            "--muscle",
            "x",
            "--out",
            str(tmp_path / "x.toml"),
        ],
    )
    assert res.exit_code == 2 and "no muscle named 'x'" in res.output
    res = CliRunner().invoke(
        main,
        ["muscle", "from-opensim", str(FIXTURE), "--muscle", "thelen_muscle", "--out",
         str(tmp_path / "t.toml")],
    )  # fmt: skip
    # a Thelen2003Muscle imports onto thelen2003, every property accounted for
    assert res.exit_code == 0, res.output
    loaded = registry.load_parameters(tmp_path / "t.toml")
    assert type(loaded).__name__ == "Thelen2003Parameters"
    assert loaded.optimal_fiber_length_m == 0.12 and loaded.kshape_active == 0.45
    res = CliRunner().invoke(
        main,
        ["muscle", "from-opensim", str(FIXTURE), "--muscle", "thelen_muscle", "--model",
         "vexat", "--out", str(tmp_path / "v.toml")],
    )  # fmt: skip
    assert res.exit_code == 2 and "KshapeActive" in res.output
    assert not (tmp_path / "v.toml").exists()
