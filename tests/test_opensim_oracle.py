"""Issue 24's OpenSim cases against OpenSim 4.6 itself (skipped without the ``opensim`` package,
which is not a vexatlab dependency: ``pip install opensim``).

Each builds a one-muscle model with OpenSim's own API (a block on a slider; the path runs from
the ground origin to the block, so the path length is the slider coordinate), prints it, imports
it as a user does, and compares what vexatlab runs with what OpenSim runs. The longer trials
(the Kirsch waveform) are in ``benchmarks/opensim_import_cases.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

osim = pytest.importorskip("opensim")

from vexatlab.models import degroote2016 as D  # noqa: E402
from vexatlab.models import registry  # noqa: E402
from vexatlab.muscle_io import muscle_parameters_from_osim, read_osim_muscle  # noqa: E402
from vexatlab.simulate import simulate  # noqa: E402

HERE = Path(__file__).parent / "fixtures" / "opensim"


@pytest.fixture(autouse=True)
def _quiet_opensim(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # OpenSim writes opensim.log into the working directory
    osim.Logger.setLevelString("warn")


def _degroote_file(path: Path, *, rigid: bool, damping: float = 0.0) -> Path:
    p = D.cat_soleus_kbr1994()
    model = osim.Model()
    block = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(0.01))
    model.addBody(block)
    model.addJoint(osim.SliderJoint("slider", model.getGround(), block))
    m = osim.DeGrooteFregly2016Muscle()
    m.setName("dg")
    m.set_max_isometric_force(p.max_isometric_force_N)
    m.set_optimal_fiber_length(p.optimal_fiber_length_m)
    m.set_tendon_slack_length(p.tendon_slack_length_m)
    m.set_pennation_angle_at_optimal(p.pennation_angle_at_optimal_rad)
    m.set_max_contraction_velocity(p.max_contraction_velocity_lo_per_s)
    m.set_tendon_strain_at_one_norm_force(p.tendon_strain_at_one_norm_force)
    m.set_activation_time_constant(p.activation_time_constant_s)
    m.set_deactivation_time_constant(p.deactivation_time_constant_s)
    m.set_fiber_damping(damping)
    m.set_ignore_tendon_compliance(rigid)
    m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0.0))
    m.addNewPathPoint("insertion", block, osim.Vec3(0.0))
    model.addForce(m)
    model.finalizeConnections()
    model.printToXML(str(path))
    return path


def _opensim_run(path: Path, muscle: str, excitation, times, path_m, a0: float):
    """(tendon force, activation) at ``times`` of OpenSim's forward simulation on a prescribed
    path (a SimmSpline through ``path_m`` at ``times``) and an excitation (a float or an
    OpenSim Function)."""
    model = osim.Model(str(path))
    m = model.getMuscles().get(muscle)
    ctrl = osim.PrescribedController()
    ctrl.addActuator(m)
    fn = osim.Constant(float(excitation)) if isinstance(excitation, float) else excitation
    ctrl.prescribeControlForActuator(muscle, fn)
    model.addController(ctrl)
    spline = osim.SimmSpline()
    for t, x in zip(times, path_m, strict=True):
        spline.addPoint(float(t), float(x))
    coord = model.getCoordinateSet().get(0)
    coord.setPrescribedFunction(spline)
    coord.setDefaultIsPrescribed(True)
    model.finalizeConnections()
    state = model.initSystem()
    m.setActivation(state, a0)
    model.equilibrateMuscles(state)
    manager = osim.Manager(model)
    manager.setIntegratorAccuracy(1e-9)
    manager.initialize(state)
    force, act = [], []
    for t in times:
        if t > times[0]:
            state = manager.integrate(float(t))
        model.realizeDynamics(state)
        force.append(m.getTendonForce(state))
        act.append(m.getActivation(state))
    return np.asarray(force), np.asarray(act)


def test_rigid_degroote_static_force_matches_opensim(tmp_path):
    f = _degroote_file(tmp_path / "dg.osim", rigid=True)
    p, _ = muscle_parameters_from_osim(f, "dg")
    out = tmp_path / "dg.toml"
    p.to_toml(out)
    p = registry.load_parameters(out)  # the saved set, as a user runs it
    model = osim.Model(str(f))
    state = model.initSystem()
    m = model.getMuscles().get("dg")
    coord = model.getCoordinateSet().get(0)
    lp0 = D.MODEL.operating_point(p, "rigid", 5.0).path_length_m
    t = np.array([0.0, 1e-3])
    for a in (0.05, 0.2283, 1.0):
        for dx in (-3e-3, 0.0, 4e-3):
            coord.setValue(state, lp0 + dx)
            coord.setSpeedValue(state, 0.0)
            m.setActivation(state, a)
            model.equilibrateMuscles(state)
            model.realizeDynamics(state)
            sim = simulate("degroote2016", p, t, np.full(2, lp0 + dx), np.zeros(2), excitation=a)
            assert sim.tendon_force_N[0] == pytest.approx(m.getTendonForce(state), rel=1e-9)


def test_rigid_millard_with_damping_matches_opensim():
    """The fixture has OpenSim's default fibre damping 0.1 and a rigid tendon: on fast
    shortening the damper would push; OpenSim clamps the fibre force at 0."""
    f = HERE / "millard_rigid.osim"
    p, _ = muscle_parameters_from_osim(f, "millard_rigid")
    held = registry.get("hill").operating_point(p, "rigid", 5.0)
    t = np.linspace(0.0, 0.1, 1001)
    w = 2 * np.pi * 40.0
    lp = held.path_length_m - 1.5e-3 * (1.0 - np.cos(w * t))
    theirs, _a = _opensim_run(f, "millard_rigid", held.excitation, t, lp, held.excitation)
    # the same path: OpenSim's spline through the samples, given to vexatlab 10x denser
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(t, lp, bc_type="natural")
    td = np.linspace(0.0, 0.1, 10001)
    sim = simulate("hill", p, td, spline(td), spline(td, 1), excitation=held.excitation)
    ours = np.asarray(sim.tendon_force_N)[::10]
    assert theirs.min() == 0.0 and ours.min() == 0.0
    # away from the spline's ends (OpenSim's SimmSpline and scipy's end conditions differ)
    inner = (t > 0.005) & (t < 0.095)
    err = np.abs(ours - theirs)[inner]
    assert np.max(err) < 1e-3 * np.max(theirs), np.max(err)


def test_degroote_activation_step_matches_opensim(tmp_path):
    """OpenSim's De Groote activation rule through an excitation step (rigid tendon: the
    activation is the only state, so the run is short)."""
    f = _degroote_file(tmp_path / "dg.osim", rigid=True)
    p, _ = muscle_parameters_from_osim(f, "dg")
    lp = D.MODEL.operating_point(p, "rigid", 5.0).path_length_m
    step = osim.PiecewiseConstantFunction()
    for t, u in ((0.0, 0.05), (0.1, 0.6), (0.4, 0.05), (0.8, 0.05)):
        step.addPoint(t, u)
    times = np.linspace(0.0, 0.8, 161)
    theirs_f, theirs_a = _opensim_run(f, "dg", step, times, np.full_like(times, lp), 0.05)
    from vexatlab.protocols import StepExcitation

    sim = simulate(
        "degroote2016",
        p,
        times,
        np.full_like(times, lp),
        np.zeros_like(times),
        excitation=StepExcitation(0.6, 0.1, 0.4, 0.05),
        rtol=1e-9,
        atol=1e-11,
    )
    assert np.max(np.abs(np.asarray(sim.activation) - theirs_a)) < 1e-4
    assert np.max(np.abs(np.asarray(sim.tendon_force_N) - theirs_f)) < 1e-3 * theirs_f.max()


def test_thelen_printed_by_opensim_imports_without_a_flag(tmp_path):
    """OpenSim omits max_contraction_velocity at its class default (10) when it prints a
    Thelen2003Muscle; the import takes the same value, as OpenSim does, and says so."""
    model = osim.Model()
    block = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(0.01))
    model.addBody(block)
    model.addJoint(osim.SliderJoint("slider", model.getGround(), block))
    m = osim.Thelen2003Muscle("th", 800.0, 0.09, 0.2, 0.1)
    m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0.0))
    m.addNewPathPoint("insertion", block, osim.Vec3(0.0))
    model.addForce(m)
    model.finalizeConnections()
    f = tmp_path / "th.osim"
    model.printToXML(str(f))
    assert "<max_contraction_velocity>" not in f.read_text()
    p, record = muscle_parameters_from_osim(f, "th")
    reloaded = osim.Model(str(f))  # kept alive: its muscles belong to it
    loaded = reloaded.getMuscles().get("th").getMaxContractionVelocity()
    assert p.max_contraction_velocity_lo_per_s == loaded == 10.0
    assert record.origins["max_contraction_velocity"] == "class default"


def test_defaults_block_as_opensim_reads_it(tmp_path):
    """Last in the file: OpenSim keeps a file's <defaults> templates registered for the rest of
    the process (a later file's omitted max_contraction_velocity then reads 6, not 10)."""
    text = (HERE / "two_muscle_model.osim").read_text()
    block = (
        '<defaults><Millard2012EquilibriumMuscle name="default">'
        "<max_contraction_velocity>7</max_contraction_velocity>"
        "<fiber_damping>0.3</fiber_damping></Millard2012EquilibriumMuscle>"
        '<Thelen2003Muscle name="default"><max_contraction_velocity>6'
        "</max_contraction_velocity></Thelen2003Muscle></defaults>"
    )
    text = text.replace(
        '<Model name="vexatlab_two_muscle_fixture">',
        '<Model name="vexatlab_two_muscle_fixture">' + block,
        1,
    )
    for stated in (
        "<max_contraction_velocity>4.6500000000000004</max_contraction_velocity>",
        "<max_contraction_velocity>10</max_contraction_velocity>",
    ):
        assert stated in text
        text = text.replace(stated, "", 1)
    f = tmp_path / "d.osim"
    f.write_text(text)
    model = osim.Model(str(f))
    muscles = model.getMuscles()
    assert muscles.getSize() == 2  # the templates are not muscles
    for name in ("cat_soleus", "thelen_muscle"):
        ours = read_osim_muscle(f, name)
        theirs = muscles.get(name)
        assert ours.values["max_contraction_velocity"] == theirs.getMaxContractionVelocity()
    soleus = osim.Millard2012EquilibriumMuscle.safeDownCast(muscles.get("cat_soleus"))
    assert read_osim_muscle(f, "cat_soleus").values["fiber_damping"] == soleus.getFiberDamping()
