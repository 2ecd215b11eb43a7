"""Issue 24, "Your own OpenSim file": an imported muscle behaves as OpenSim's does, or the import
refuses it naming why. These tests need no OpenSim (closed forms and OpenSim's rules as read in
its source); ``tests/test_opensim_oracle.py`` checks the same cases against OpenSim itself.
"""

from __future__ import annotations

import math
import re
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.models import degroote2016 as D
from vexatlab.models import registry
from vexatlab.muscle_io import (
    OsimError,
    list_muscles,
    muscle_parameters_from_osim,
    read_osim_muscle,
)
from vexatlab.simulate import simulate

HERE = Path(__file__).parent / "fixtures" / "opensim"


def _edit(tmp_path: Path, name: str, *pairs: tuple[str, str]) -> Path:
    text = (HERE / f"{name}.osim").read_text()
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new, 1)
    f = tmp_path / f"{name}.osim"
    f.write_text(text)
    return f


def _from_opensim(path: Path, muscle: str, out: Path, *extra: str):
    res = CliRunner().invoke(
        main, ["muscle", "from-opensim", str(path), "--muscle", muscle, "--out", str(out), *extra]
    )
    return res


_TAU = "<activation_time_constant>"
RIGID = (_TAU, "<ignore_tendon_compliance>true</ignore_tendon_compliance>" + _TAU)
DAMPED = (
    "<activation_time_constant>",
    "<fiber_damping>0.1</fiber_damping><activation_time_constant>",
)


# ---- 1. a rigid-tendon DeGrooteFregly2016Muscle stays rigid --------------------------------------


def _dg_rigid_static_N(p, a: float, lp: float) -> float:
    """OpenSim's rigid-tendon static force (``calcMuscleDynamicsInfoHelper``): the fibre takes
    ℓ^P − ℓsT along the tendon and F^T = f_o (a f^L f^V(0) + f^PE) cos α."""
    lat = lp - p.tendon_slack_length_m
    lm = math.hypot(lat, p.fiber_width_m)
    fl, _ = D.active_force_length(lm / p.optimal_fiber_length_m, p.active_force_width_scale)
    fpe, _ = D.passive_force_length(
        lm / p.optimal_fiber_length_m, p.passive_fiber_strain_at_one_norm_force
    )
    fv0, _ = D.force_velocity(0.0)
    return p.max_isometric_force_N * (a * fl * fv0 + fpe) * lat / lm


def test_rigid_degroote_saved_set_runs_rigid(tmp_path):
    out = tmp_path / "dg.toml"
    res = _from_opensim(_edit(tmp_path, "degroote_cat", RIGID), "degroote_cat", out)
    assert res.exit_code == 0, res.output
    p = registry.load_parameters(out)
    assert p.tendon == "rigid"
    lp = D.MODEL.operating_point(p, "rigid", 5.0).path_length_m
    t = np.array([0.0, 1e-3])
    for a, dx in ((0.05, -2e-3), (0.2283, 0.0), (1.0, 3e-3)):
        sim = simulate("degroote2016", p, t, np.full(2, lp + dx), np.zeros(2), excitation=a)
        assert sim.tendon_force_N[0] == pytest.approx(_dg_rigid_static_N(p, a, lp + dx), rel=1e-12)
        assert sim.states.shape[1] == 0  # no tendon state


def test_rigid_degroote_exports_rigid(tmp_path):
    src = tmp_path / "dg.toml"
    assert _from_opensim(_edit(tmp_path, "degroote_cat", RIGID), "degroote_cat", src).exit_code == 0
    back = tmp_path / "back.osim"
    res = CliRunner().invoke(main, ["muscle", "to-opensim", str(src), "--out", str(back)])
    assert res.exit_code == 0, res.output
    assert "<ignore_tendon_compliance>true</ignore_tendon_compliance>" in back.read_text()
    again, _ = muscle_parameters_from_osim(back, "muscle")
    assert again.tendon == "rigid"
    res = CliRunner().invoke(
        main, ["muscle", "to-opensim", str(src), "--out", str(back), "--tendon", "elastic"]
    )
    assert res.exit_code == 2 and "rigid tendon, not 'elastic'" in res.output


def test_degroote_file_without_the_new_keys_loads_as_before(tmp_path):
    """A degroote2016 TOML written before the tendon and the OpenSim forms were keys."""
    f = tmp_path / "old.toml"
    D.cat_soleus_kbr1994().to_toml(f)
    text = "\n".join(
        line
        for line in f.read_text().splitlines()
        if not re.match(r"(tendon|fiber_velocity_solve|activation_dynamics\w*) =", line)
    )
    f.write_text(text + "\n")
    p = registry.load_parameters(f)
    assert (p.tendon, p.fiber_velocity_solve, p.activation_dynamics) == (
        "elastic",
        "with-damping",
        "first-order",
    )
    with pytest.raises(ValueError, match="fiber_velocity_solve = 'sometimes'; allowed"):
        p.replace(fiber_velocity_solve="sometimes")


# ---- 2. a rigid-tendon Millard muscle with damping does not push -------------------------------


def _fast_shortening(lp0: float):
    """A 40 Hz, 3 mm peak-to-peak path about lp0 that starts at rest (x(0) = x'(0) = 0)."""
    t = np.linspace(0.0, 0.2, 2001)
    w = 2 * np.pi * 40.0
    return t, lp0 - 1.5e-3 * (1.0 - np.cos(w * t)), -1.5e-3 * w * np.sin(w * t)


def test_rigid_millard_fibre_force_is_never_compressive():
    """OpenSim (``Millard2012EquilibriumMuscle::calcMuscleDynamicsInfo``): with a rigid tendon a
    fibre force below 0 is 0 (the damping force saturates); the reference's form, kept as
    ``clamp_compressive_fiber_force = false``, pushes."""
    p, _ = muscle_parameters_from_osim(HERE / "millard_rigid.osim", "millard_rigid")
    assert p.tendon == "rigid" and p.opensim.fiber_damping == 0.1
    held = registry.get("hill").operating_point(p, "rigid", 5.0)
    t, lp, v = _fast_shortening(held.path_length_m)
    sim = simulate("hill", p, t, lp, v, excitation=held.excitation)
    f = np.asarray(sim.tendon_force_N)
    assert f.min() == 0.0
    assert p.opensim.clamp_compressive_fiber_force is True
    free = p.replace(
        opensim=p.opensim.__class__(
            **{**p.opensim.__dict__, "clamp_compressive_fiber_force": False}
        )
    )
    pushing = np.asarray(
        simulate("hill", free, t, lp, v, excitation=held.excitation).tendon_force_N
    )
    assert pushing.min() < -1.0  # the unclamped damper pushes (the reference's form)
    np.testing.assert_array_equal(f, np.maximum(pushing, 0.0))
    # where the force is clamped it is 0 whatever the length: no stiffness, no damping
    k = np.asarray(sim.outputs["musculotendon_stiffness_N_per_m"])
    assert np.all(k[f == 0.0] == 0.0)


def test_clamp_option_round_trips_in_toml(tmp_path):
    p, _ = muscle_parameters_from_osim(HERE / "millard_rigid.osim", "millard_rigid")
    f = tmp_path / "m.toml"
    p.to_toml(f)
    assert "clamp_compressive_fiber_force = true" in f.read_text()
    assert registry.load_parameters(f) == p


# ---- 3. De Groote: OpenSim's explicit velocity solve and activation rule -----------------------


def test_imported_damped_degroote_leaves_damping_out_of_the_velocity_solve(tmp_path):
    """OpenSim's explicit form (``calcFiberVelocityInfoHelper``): f^V = (f̃^T/cos α − f^PE)/(a f^L),
    the damping is not in the solve, so the tendon force does not depend on β at all."""
    f = _edit(tmp_path, "degroote_cat", DAMPED)
    p, record = muscle_parameters_from_osim(f, "degroote_cat")
    assert p.fiber_damping == 0.1 and p.fiber_velocity_solve == "without-damping"
    assert any("without-damping" in n for n in record.notes)
    held = D.MODEL.operating_point(p, "elastic", 5.0)
    t, lp, v = _fast_shortening(held.path_length_m)
    damped = simulate("degroote2016", p, t, lp, v, excitation=held.excitation)
    undamped = simulate(
        "degroote2016", p.replace(fiber_damping=0.0), t, lp, v, excitation=held.excitation
    )
    np.testing.assert_allclose(damped.tendon_force_N, undamped.tendon_force_N, rtol=0, atol=1e-9)
    # vexatlab's own form is a named option and does see the damping
    own = simulate(
        "degroote2016",
        p.replace(fiber_velocity_solve="with-damping"),
        t,
        lp,
        v,
        excitation=held.excitation,
    )
    assert np.max(np.abs(np.asarray(own.tendon_force_N) - damped.tendon_force_N)) > 0.01


def test_imported_degroote_activation_is_opensims_rule():
    """OpenSim's rule (``DeGrooteFregly2016Muscle::computeStateVariableDerivatives``) with the
    smoothing b = 0.1: both time constants act at once, so activating is slower and
    deactivating faster than the first-order rule's."""
    from vexatlab.models.activation import degroote2016_activation_derivative

    p, _ = muscle_parameters_from_osim(HERE / "degroote_cat.osim", "degroote_cat")
    assert p.activation_dynamics == "opensim" and p.activation_dynamics_smoothing == 0.1
    ta, td = p.activation_time_constant_s, p.deactivation_time_constant_s
    for u, a in ((0.6, 0.05), (0.05, 0.6), (1.0, 0.3)):
        f = 0.5 * math.tanh(0.1 * (u - a))
        z = 0.5 + 1.5 * a
        expected = ((f + 0.5) / (ta * z) + (0.5 - f) * z / td) * (u - a)
        got, _ = degroote2016_activation_derivative(u, a, ta, td, 0.01, 0.1)
        assert got == pytest.approx(expected, rel=1e-14)
    from vexatlab.protocols import StepExcitation

    t = np.linspace(0.0, 0.8, 801)
    lp = np.full_like(t, D.MODEL.operating_point(p, "elastic", 5.0).path_length_m)
    step = StepExcitation(0.6, 0.1, 0.4, 0.05)
    sim = simulate("degroote2016", p, t, lp, np.zeros_like(t), excitation=step)
    # the activation solves OpenSim's ODE (scipy on the same right-hand side)
    from scipy.integrate import solve_ivp

    def rhs(tt, y):
        return [degroote2016_activation_derivative(step(tt), y[0], ta, td, 0.01, 0.1)[0]]

    ref = solve_ivp(rhs, (0.0, 0.8), [0.05], t_eval=t, rtol=1e-10, atol=1e-12, max_step=1e-3)
    np.testing.assert_allclose(sim.activation, ref.y[0], atol=2e-5)
    first = simulate(
        "degroote2016",
        p.replace(activation_dynamics="first-order"),
        t,
        lp,
        np.zeros_like(t),
        excitation=step,
    )
    assert np.max(np.abs(np.asarray(first.activation) - ref.y[0])) > 0.03


# ---- 4. the <defaults> block, then the class default ------------------------------------------

_VMAX_CAT = "<max_contraction_velocity>4.6500000000000004</max_contraction_velocity>"
_DEFAULTS_BLOCK = (
    '<defaults><Millard2012EquilibriumMuscle name="default">'
    "<max_contraction_velocity>7</max_contraction_velocity>"
    "<fiber_damping>0.3</fiber_damping></Millard2012EquilibriumMuscle></defaults>"
)


def test_missing_properties_come_from_the_defaults_block(tmp_path):
    model = '<Model name="vexatlab_two_muscle_fixture">'
    f = _edit(tmp_path, "two_muscle_model", (model, model + _DEFAULTS_BLOCK), (_VMAX_CAT, ""))
    assert list_muscles(f) == [
        ("cat_soleus", "Millard2012EquilibriumMuscle"),
        ("thelen_muscle", "Thelen2003Muscle"),
    ]
    m = read_osim_muscle(f, "cat_soleus")
    assert m.values["max_contraction_velocity"] == 7.0
    assert m.origins["max_contraction_velocity"] == "defaults block (line 3)"
    assert m.values["fiber_damping"] == 0.3 and "fiber_damping" not in m.defaults_used
    assert m.origins["max_isometric_force"].startswith("file (line ")
    assert m.origins["minimum_activation"] == "class default"
    out = tmp_path / "m.toml"
    res = _from_opensim(f, "cat_soleus", out)
    assert res.exit_code == 0, res.output
    assert "max_contraction_velocity = 7.0 (defaults block (line 3))" in res.output
    assert "minimum_activation = 0.01 (class default)" in res.output
    with pytest.raises(OsimError, match="no muscle named 'default'"):
        read_osim_muscle(f, "default")


def test_omitted_max_contraction_velocity_is_the_class_default_without_a_flag(tmp_path):
    """As in Rajagopal et al. 2016 (and a Thelen2003Muscle OpenSim prints): the file omits
    max_contraction_velocity, and OpenSim takes 10 from the class default."""
    f = _edit(tmp_path, "degroote_cat", (_VMAX_CAT, ""))
    out = tmp_path / "dg.toml"
    res = _from_opensim(f, "degroote_cat", out)
    assert res.exit_code == 0, res.output
    assert registry.load_parameters(out).max_contraction_velocity_lo_per_s == 10.0
    assert "max_contraction_velocity = 10.0 (class default)" in res.output
    import json

    origins = json.loads(out.with_suffix(".json").read_text())["mapping"]["origins"]
    assert origins["max_contraction_velocity"] == "class default"
    # old scripts that pass the flag get the same set (the flag is OpenSim's rule, now always on)
    again = tmp_path / "again.toml"
    assert _from_opensim(f, "degroote_cat", again, "--use-opensim-defaults").exit_code == 0
    assert registry.load_parameters(again) == registry.load_parameters(out)


# ---- 5. a property given twice, and numbers OpenSim would misread ------------------------------


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        (
            "<max_isometric_force>21.498134256437858</max_isometric_force>",
            "<max_isometric_force>21.498134256437858</max_isometric_force>\n"
            "<max_isometric_force>300</max_isometric_force>",
            r"degroote_cat.osim:\d+: muscle 'degroote_cat': <max_isometric_force> is given twice "
            r"\(lines \d+ and \d+\)",
        ),
        (
            "<max_isometric_force>21.498134256437858<",
            "<max_isometric_force>21_5<",
            r"degroote_cat.osim:\d+: muscle 'degroote_cat': <max_isometric_force> = '21_5' "
            "is not a number",
        ),
    ],
)
def test_duplicate_or_malformed_property_is_refused_with_its_line(tmp_path, old, new, match):
    f = _edit(tmp_path, "degroote_cat", (old, new))
    with pytest.raises(OsimError, match=match) as exc:
        read_osim_muscle(f, "degroote_cat")
    line = int(re.search(r"\.osim:(\d+):", str(exc.value)).group(1))
    assert "<max_isometric_force>" in f.read_text().splitlines()[line - 1]
    res = _from_opensim(f, "degroote_cat", tmp_path / "x.toml")
    assert res.exit_code == 2 and "max_isometric_force" in res.output


# ---- 6. a large file is read as a stream ----------------------------------------------------


def test_large_file_memory_is_bounded(tmp_path):
    """Many muscles (the shape of a big model): only the one asked for is kept in memory."""
    text = (HERE / "two_muscle_model.osim").read_text()
    muscle = re.search(
        r'<Thelen2003Muscle name="thelen_muscle">.*?</Thelen2003Muscle>', text, re.S
    ).group(0)
    copies = "".join(muscle.replace('name="thelen_muscle"', f'name="m{i}"', 1) for i in range(1500))
    f = tmp_path / "big.osim"
    f.write_text(text.replace(muscle, muscle + copies, 1))
    size = f.stat().st_size
    assert size > 3e6
    tracemalloc.start()
    try:
        m = read_osim_muscle(f, "m1499")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert m.values["max_isometric_force"] == 1500.0
    assert peak < 0.1 * size, (peak, size)


# ---- 7. lengths in millimetres ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "prop"),
    [
        (
            "<optimal_fiber_length>0.042857142857142858<",
            "<optimal_fiber_length>42.857142857142858<",
            "optimal_fiber_length",
        ),
        (
            "<tendon_slack_length>0.030451127819548875<",
            "<tendon_slack_length>30.451127819548875<",
            "tendon_slack_length",
        ),
    ],
)
def test_lengths_in_millimetres_are_refused(tmp_path, old, new, prop):
    f = _edit(tmp_path, "degroote_cat", (old, new))
    with pytest.raises(
        OsimError,
        match=rf"muscle 'degroote_cat': {prop} = \d+\.\d+ m is longer "
        r"than any muscle's.*likely in millimetres",
    ):
        read_osim_muscle(f, "degroote_cat")
    res = _from_opensim(f, "degroote_cat", tmp_path / "x.toml")
    assert res.exit_code == 2 and "millimetres" in res.output


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('<?xml version="1.0" encoding="nan" ?><OpenSimDocument/>', "cannot be decoded"),
        ('<!DOCTYPE d [<!ENTITY a "aaaa">]><OpenSimDocument>&a;</OpenSimDocument>',
         "entity declarations are not allowed"),
        ("<html><body/></html>", r":1: root element <html> is not an OpenSim model"),
    ],
)  # fmt: skip
def test_streamed_reader_refuses_what_is_not_an_osim_file(tmp_path, text, match):
    f = tmp_path / "x.osim"
    f.write_text(text)
    with pytest.raises(OsimError, match=match):
        list_muscles(f)


def test_rigid_millard_damping_output_includes_the_fibre_damping():
    """An OpenSim muscle's rigid-tendon force has β v̂, so its damping output has β (the 2023
    reference's rigid tendon leaves it out): the output is the force's derivative."""
    from vexatlab.models import hill as H

    p, _ = muscle_parameters_from_osim(HERE / "millard_rigid.osim", "millard_rigid")
    held = registry.get("hill").operating_point(p, "rigid", 5.0)
    system = H.build_hill_system(p, "rigid", p.opensim.fiber_damping)
    lp, v, dv = held.path_length_m, -0.005, 1e-7
    _, out = H.hill_derivative(p, [], held.excitation, lp, v, system=system)
    _, up = H.hill_derivative(p, [], held.excitation, lp, v + dv, system=system)
    fd = (up["tendon_force_N"] - out["tendon_force_N"]) / dv
    cos_a = math.cos(out["pennation_angle_rad"])
    assert fd == pytest.approx(cos_a * out["musculotendon_damping_Ns_per_m"], rel=1e-5)
