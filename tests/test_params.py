"""Parameter sets: presets (spec model.md §5), muscle_from_architecture, replace, validation,
TOML."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import pytest
import tomli_w

from vexatlab.params import (
    CURVE_NAMES,
    Architecture,
    MuscleParameters,
)
from vexatlab.params.muscle import from_dict, to_dict
from vexatlab.presets import PRESET_NAMES, by_name, cat_soleus, rabbit_psoas_fibril

ALL_PRESETS = [
    ("cat_soleus", dict(tendon="elastic")),
    ("cat_soleus", dict(tendon="rigid")),
    ("cat_soleus", dict(tendon="elastic", fit="fig3")),
    ("cat_soleus", dict(tendon="rigid", fit="fig3")),
    ("cat_soleus", dict(tendon="elastic", model="hill")),
    ("cat_soleus", dict(tendon="rigid", model="hill")),
    ("rabbit_psoas_fibril", dict(titin="linear")),
    ("rabbit_psoas_fibril", dict(titin="wlc")),
]


def _make(factory: str, kwargs: dict) -> MuscleParameters:
    return {"cat_soleus": cat_soleus, "rabbit_psoas_fibril": rabbit_psoas_fibril}[factory](
        **kwargs
    )


# --- presets --------------------------------------------------------------------------------


def test_cat_soleus_architecture():
    a = cat_soleus().architecture
    assert a.max_isometric_force_N == 21.498134256437858
    assert a.optimal_fiber_length_m == 0.042857142857142858
    assert a.pennation_angle_rad == pytest.approx(math.radians(7.0), rel=1e-15)
    assert a.tendon_slack_length_m == 0.030451127819548875
    assert a.max_contraction_velocity_lo_per_s == 4.65
    assert a.tendon_damping_linear_s == 0.0565
    assert a.minimum_fiber_length_m == pytest.approx(0.0052229718602418629, rel=1e-15)
    assert a.minimum_fiber_length_along_tendon_m == 1.4901161193847656e-08
    h = a.optimal_fiber_length_m * math.sin(a.pennation_angle_rad)
    assert a.fixed_width_m == pytest.approx(h)


@pytest.mark.parametrize(
    ("tendon", "fit", "kx", "bx"),
    [
        ("elastic", "fig12", 49.113862541214516, 0.34656281546514817),
        ("rigid", "fig12", 41.797440079735885, 0.33820429414283265),
        ("elastic", "fig3", 74.499109420042871, 0.15468125660787946),
        ("rigid", "fig3", 59.07780950597094, 0.15336331387892668),
    ],
)
def test_cat_soleus_crossbridge_fits(tendon, fit, kx, bx):
    p = cat_soleus(tendon, fit)
    assert p.sarcomere.crossbridge_stiffness_norm == kx
    assert p.sarcomere.crossbridge_damping_norm == bx
    assert p.use_calibrated_curves and p.model == "vexat"
    assert p.sarcomere.force_length_offset_norm == -2.0 / kx


def test_cat_soleus_code_departures():
    et, rt = cat_soleus("elastic"), cat_soleus("rigid")
    assert et.sarcomere.titin_actin_damping_active_max == 71.85546875
    assert rt.sarcomere.titin_actin_damping_active_max == 77.7
    assert et.sarcomere.titin_activation_threshold == 0.1  # tables: 0.05
    assert et.sarcomere.pevk_actin_attachment_point == 0.625
    assert et.sarcomere.titin_curves_attachment_point == 0.5
    assert et.sarcomere.titin_fixed_length_norm == pytest.approx(0.37113402061855677, rel=1e-15)
    assert et.sarcomere.titin_actin_bond_min_length_norm == 0.8715245892458412
    assert rt.curve_settings.passive_length_zero_norm == 0.86765955802638928
    assert rt.curve_settings.passive_length_toe_norm == 1.4189794628323027
    assert rt.curve_settings.passive_k_toe == 3.558014377507122
    assert "77.7" in cat_soleus.__doc__ and "0.5(1 − P)" in cat_soleus.__doc__


def test_hill_sets():
    h = cat_soleus("elastic", model="hill")
    assert not h.use_calibrated_curves and h.model == "hill"
    assert h.sarcomere.crossbridge_stiffness_norm == 47.9
    assert h.sarcomere.titin_actin_damping_active_max == 65.0
    assert h.curves["fiber_force_length"].control_points.tolist() == (
        cat_soleus("elastic").curves["fiber_force_length"].control_points.tolist()
    )
    hr = cat_soleus("rigid", model="hill")
    assert hr.curve_settings == cat_soleus("rigid").curve_settings


def test_rabbit_fibril():
    lin, wlc = rabbit_psoas_fibril("linear"), rabbit_psoas_fibril("wlc")
    assert lin.sarcomere.titin_actin_damping_active_max == 975.0
    assert wlc.sarcomere.titin_actin_damping_active_max == 65.0
    assert wlc.use_wlc_titin and not lin.use_wlc_titin
    assert lin.tendon == "rigid" and lin.architecture.tendon_slack_length_m == 0.0
    s = lin.sarcomere
    assert s.ecm_fraction == 0.675 and s.titin_curves_attachment_point == 0.675
    assert s.titin_fixed_length_norm == pytest.approx(0.371951220, abs=5e-10)
    for value, printed in ((s.igp_stretch_rate, 0.259346), (s.pevk_stretch_rate, 0.114144),
                           (s.igd_free_stretch_rate, 0.126510)):
        assert value == pytest.approx(printed, abs=5e-7)
    assert lin.curve_settings.passive_length_toe_norm == pytest.approx(1.709923664, abs=5e-10)
    assert lin.curve_settings.passive_k_toe == pytest.approx(2.817204301, abs=5e-10)
    assert lin.activation.activation_time_constant_s == 0.01
    assert s.crossbridge_stiffness_norm == cat_soleus("rigid").sarcomere.crossbridge_stiffness_norm


@pytest.mark.parametrize(("factory", "kwargs"), ALL_PRESETS)
def test_every_preset_has_every_curve(factory, kwargs):
    p = _make(factory, kwargs)
    assert tuple(p.curves) == CURVE_NAMES
    for name, curve in p.curves.items():
        assert curve.name == name
        assert curve.control_points.shape[1:] == (6, 2)
    with pytest.raises(TypeError):
        p.curves["fiber_force_length"] = None  # read-only mapping
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.name = "x"


@pytest.mark.parametrize(("factory", "kwargs"), ALL_PRESETS[::3])
def test_pickle_and_deepcopy(factory, kwargs):
    """Parameter sets travel to worker processes (pickle) and survive deepcopy."""
    import copy
    import pickle

    p = _make(factory, kwargs)
    for q in (pickle.loads(pickle.dumps(p)), copy.deepcopy(p)):
        assert q == p
        for name in CURVE_NAMES:
            assert q.curves[name].packed.tobytes() == p.curves[name].packed.tobytes()


def test_by_name():
    assert set(PRESET_NAMES) == {"cat-soleus-elastic", "cat-soleus-rigid",
                                 "rabbit-psoas-linear", "rabbit-psoas-wlc"}
    assert by_name("cat-soleus-rigid") == cat_soleus("rigid")
    with pytest.raises(ValueError, match="preset = 'frog'; allowed values"):
        by_name("frog")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: cat_soleus(tendon="soft"), "tendon = 'soft'; allowed values: elastic, rigid"),
        (lambda: cat_soleus(fit="fig7"), "fit = 'fig7'; allowed values: fig12, fig3"),
        # any model name is a preset's (issue 25: a new model on the schema); the registry
        # checks it where the set enters a simulation or a file is read
        (lambda: cat_soleus(cat_set="opus"),
         "cat_set = 'opus'; allowed values: fitted, default-feline-soleus"),
        (lambda: rabbit_psoas_fibril(titin="x"), "titin = 'x'; allowed values: wlc, linear"),
    ],
)
def test_preset_argument_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# --- muscle_from_architecture / replace -----------------------------------------------------------


def test_from_architecture_uses_cat_defaults():
    from vexatlab.fitting.architecture import muscle_from_architecture as from_architecture

    p = from_architecture(100.0, 0.05, 0.1, 10.0, 0.2, tendon="elastic", name="m")
    ref = cat_soleus("elastic")
    assert p.architecture.max_isometric_force_N == 100.0
    assert p.architecture.tendon_slack_length_m == 0.2
    assert p.sarcomere == ref.sarcomere and p.curve_settings == ref.curve_settings
    assert p.activation == ref.activation
    # normalised curves are architecture independent, except the compressive element
    assert p.curves["active_force_length"].control_points.tolist() == (
        ref.curves["active_force_length"].control_points.tolist()
    )
    assert p.curves["compressive"].x_end[1] == pytest.approx(
        math.sqrt(2.0**-52) / 0.05 + math.cos(0.1) / 10
    )
    r = from_architecture(100.0, 0.05, 0.1, 10.0, 0.2, tendon="rigid")
    assert r.tendon == "rigid" and r.sarcomere == cat_soleus("rigid").sarcomere


def test_replace_top_level_and_nested():
    p = cat_soleus()
    q = p.replace(titin_actin_damping_active_max=77.7, max_isometric_force_N=30.0)
    assert q.sarcomere.titin_actin_damping_active_max == 77.7
    assert q.architecture.max_isometric_force_N == 30.0
    assert p.sarcomere.titin_actin_damping_active_max == 71.85546875
    r = p.replace(sarcomere=dataclasses.replace(p.sarcomere, crossbridge_stiffness_norm=60.0))
    assert r.curves["active_force_length_calibrated"].control_points[0, 5, 0] == pytest.approx(
        p.curves["active_force_length"].control_points[0, 5, 0] - 2 / 60.0
    )
    with pytest.raises(ValueError, match="unknown field 'colour'"):
        p.replace(colour="red")


# --- validation ----------------------------------------------------------------------------

RANGE = "is outside the allowed range"
ARCH_ERRORS = [
    ("max_isometric_force_N", -1.0, rf"max_isometric_force_N = -1.0 {RANGE} \(0.0, inf\)"),
    ("optimal_fiber_length_m", 0.0, rf"optimal_fiber_length_m = 0.0 {RANGE} \(0.0"),
    ("optimal_fiber_length_m", -0.04, r"optimal_fiber_length_m = -0.04"),
    ("pennation_angle_rad", math.pi / 2,
     rf"pennation_angle_rad = 1.5707963267948966 {RANGE} \[0.0, 1.5707963267948966\)"),
    ("pennation_angle_rad", -0.1, r"pennation_angle_rad = -0.1"),
    ("max_contraction_velocity_lo_per_s", 0.0, "max_contraction_velocity_lo_per_s = 0.0"),
    ("tendon_slack_length_m", -0.03, rf"tendon_slack_length_m = -0.03 {RANGE} \[0.0, inf\)"),
    ("tendon_strain_at_one_norm_force", 0.0, "tendon_strain_at_one_norm_force = 0.0"),
    ("tendon_damping_linear_s", -1.0, "tendon_damping_linear_s = -1.0"),
    ("numerical_damping", math.nan, "numerical_damping = nan is not finite"),
]


@pytest.mark.parametrize(("field", "value", "match"), ARCH_ERRORS)
def test_architecture_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(cat_soleus().architecture, **{field: value})


SARCOMERE_ERRORS = [
    ("actin_length_norm", -0.4, "actin_length_norm = -0.4"),
    ("ecm_fraction", 1.0, rf"ecm_fraction = 1.0 {RANGE} \(0.0, 1.0\)"),
    ("ecm_fraction", 0.0, "ecm_fraction = 0.0"),
    ("crossbridge_stiffness_norm", 0.0, "crossbridge_stiffness_norm = 0.0"),
    ("crossbridge_damping_norm", -0.1, "crossbridge_damping_norm = -0.1"),
    ("pevk_actin_attachment_point", 1.5,
     rf"pevk_actin_attachment_point = 1.5 {RANGE} \[0.0, 1.0\]"),
    ("titin_curves_attachment_point", -0.5, "titin_curves_attachment_point = -0.5"),
    ("force_velocity_calibration_factor", 1.2, "force_velocity_calibration_factor = 1.2"),
    ("sliding_time_constant_s", 0.0, "sliding_time_constant_s = 0.0"),
    ("titin_actin_damping_active_max", -71.9, "titin_actin_damping_active_max = -71.9"),
    ("igp_stretch_rate", math.inf, "igp_stretch_rate = inf is not finite"),
]


@pytest.mark.parametrize(("field", "value", "match"), SARCOMERE_ERRORS)
def test_sarcomere_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(cat_soleus().sarcomere, **{field: value})


CURVE_SETTING_ERRORS = [
    ("fv_at_half_vmax", 0.5, rf"fv_at_half_vmax = 0.5 {RANGE} \(0.0, 0.45\]"),
    ("fv_at_max_eccentric", 0.9, "fv_at_max_eccentric = 0.9"),
    ("fv_at_low_eccentric", 1.6, "fv_at_low_eccentric = 1.6"),
    ("passive_length_toe_norm", 0.8, "passive_length_toe_norm = 0.8"),
    ("passive_k_toe", 1.0, "passive_k_toe = 1.0"),
    ("passive_curviness", 1.5, "passive_curviness = 1.5"),
    ("tendon_force_toe_norm", 1.0, "tendon_force_toe_norm = 1.0"),
]


@pytest.mark.parametrize(("field", "value", "match"), CURVE_SETTING_ERRORS)
def test_curve_settings_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(cat_soleus().curve_settings, **{field: value})


def test_activation_validation():
    a = cat_soleus().activation
    for field, value in (("activation_time_constant_s", 0.0),
                         ("deactivation_time_constant_s", -0.1), ("minimum_activation", 1.0)):
        with pytest.raises(ValueError, match=f"ActivationParameters.{field} = {value!r}"):
            dataclasses.replace(a, **{field: value})


def test_a_muscle_file_must_name_a_registered_muscle_model(tmp_path):
    """The model name is checked against the registry where a file is read (the params layer
    sits below the models and cannot know them)."""
    from vexatlab.models import registry

    path = tmp_path / "x.toml"
    dataclasses.replace(cat_soleus(), model="x").to_toml(path)
    with pytest.raises(ValueError, match=r"\[muscle\] model = 'x'; allowed: vexat, hill"):
        registry.load_parameters(path)
    cat_soleus(model="hill").to_toml(path)
    assert registry.load_parameters(path) == cat_soleus(model="hill")


def test_muscle_level_validation():
    p = cat_soleus()
    with pytest.raises(ValueError, match="tendon = 'soft'; allowed values: elastic, rigid"):
        dataclasses.replace(p, tendon="soft")
    with pytest.raises(ValueError, match="model = ''"):
        dataclasses.replace(p, model="")
    with pytest.raises(ValueError, match=r"tendon_slack_length_m = 0.0 .*elastic tendon"):
        p.replace(tendon_slack_length_m=0.0)
    with pytest.raises(ValueError, match="use_wlc_titin = 1; allowed: true or false"):
        dataclasses.replace(p, use_wlc_titin=1)
    with pytest.raises(ValueError, match="architecture = 3"):
        dataclasses.replace(p, architecture=3)
    with pytest.raises(ValueError, match="titin_fixed_length_norm"):
        p.replace(igd_fixed_length_norm=0.45)


def test_curve_knots_not_increasing():
    """A geometry whose f^L knots are out of order fails at construction, naming the curve
    and the knot values."""
    with pytest.raises(ValueError, match=r"active_force_length.*knot x values \[.*\] are not "
                                         "strictly increasing"):
        cat_soleus().replace(zero_force_length_norm=0.8, crossbridge_stiffness_norm=10.0)


# --- TOML ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("factory", "kwargs"), ALL_PRESETS)
def test_toml_round_trip_exact(tmp_path, factory, kwargs):
    p = _make(factory, kwargs)
    path = tmp_path / "p.toml"
    p.to_toml(path)
    q = MuscleParameters.from_toml(path)
    assert q == p and q.notes == p.notes
    assert to_dict(q) == to_dict(p)
    for name in CURVE_NAMES:
        assert q.curves[name].packed.tobytes() == p.curves[name].packed.tobytes()
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left behind
    with open(path, "rb") as fh:
        assert tomllib.load(fh)["architecture"]["max_isometric_force_N"] == (
            p.architecture.max_isometric_force_N
        )


def test_toml_errors(tmp_path):
    p = cat_soleus()
    data = to_dict(p)
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = = not toml")
    with pytest.raises(ValueError, match="not valid TOML"):
        MuscleParameters.from_toml(bad)
    d = to_dict(p)
    d["architecture"]["colour"] = 1.0
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['colour'\] in \[architecture\]"):
        from_dict(d)
    d = to_dict(p)
    del d["sarcomere"]
    with pytest.raises(ValueError, match=r"missing table \[sarcomere\]"):
        from_dict(d)
    d = to_dict(p)
    d["architecture"]["optimal_fiber_length_m"] = "long"
    with pytest.raises(ValueError, match="optimal_fiber_length_m = 'long'; allowed: a number"):
        from_dict(d)
    d = to_dict(p)
    del d["architecture"]["optimal_fiber_length_m"]
    with pytest.raises(ValueError, match="optimal_fiber_length_m"):
        from_dict(d)
    d = to_dict(p)
    d["architecture"]["pennation_angle_rad"] = 2.0
    path = tmp_path / "angle.toml"
    path.write_text(tomli_w.dumps(d))
    with pytest.raises(ValueError, match="pennation_angle_rad = 2.0 is outside the allowed"):
        MuscleParameters.from_toml(path)
    d = dict(data, extra={})
    with pytest.raises(ValueError, match=r"unknown table\(s\) \['extra'\]"):
        from_dict(d)
    d = to_dict(p)
    d["muscle"]["colour"] = "red"
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['colour'\] in \[muscle\]"):
        from_dict(d)


def test_toml_integers_accepted(tmp_path):
    d = to_dict(cat_soleus())
    d["sarcomere"]["low_activation_gain"] = 1000
    q = from_dict(d)
    assert q.sarcomere.low_activation_gain == 1000.0 and isinstance(
        q.sarcomere.low_activation_gain, float
    )


def test_architecture_direct():
    a = Architecture(1.0, 0.01, 0.0, 10.0, 0.0)
    assert a.fixed_width_m == 0.0
