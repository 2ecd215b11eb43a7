"""OpenSim 4.6 itself as the oracle of ``thelen2003`` (skipped without the ``opensim`` package:
``pip install opensim``)."""

from __future__ import annotations

import numpy as np
import pytest

from vexatlab.models import thelen2003 as T

osim = pytest.importorskip("opensim")
osim.Logger.setLevelString("warn")


def _opensim_muscle(p: T.Thelen2003Parameters):
    """(model, muscle, coordinate, state): a block on a slider pulled by a Thelen2003Muscle."""
    model = osim.Model()
    block = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(0.01))
    model.addBody(block)
    model.addJoint(osim.SliderJoint("slider", model.getGround(), block))
    m = osim.Thelen2003Muscle()
    m.setName("m")
    for key, value in (
        ("max_isometric_force", p.max_isometric_force_N),
        ("optimal_fiber_length", p.optimal_fiber_length_m),
        ("tendon_slack_length", p.tendon_slack_length_m),
        ("pennation_angle_at_optimal", p.pennation_angle_at_optimal_rad),
        ("max_contraction_velocity", p.max_contraction_velocity_lo_per_s),
        ("FmaxTendonStrain", p.fmax_tendon_strain),
        ("FmaxMuscleStrain", p.fmax_muscle_strain),
        ("KshapeActive", p.kshape_active),
        ("KshapePassive", p.kshape_passive),
        ("Af", p.af),
        ("Flen", p.flen),
        ("fv_linear_extrap_threshold", p.fv_linear_extrap_threshold),
        ("maximum_pennation_angle", p.maximum_pennation_angle_rad),
        ("activation_time_constant", p.activation_time_constant_s),
        ("deactivation_time_constant", p.deactivation_time_constant_s),
        ("minimum_activation", p.minimum_activation),
    ):
        getattr(m, f"set_{key}")(value)
    m.setMinControl(p.minimum_activation)  # OpenSim requires min_control ≥ minimum_activation
    m.addNewPathPoint("o", model.getGround(), osim.Vec3(0))
    m.addNewPathPoint("i", block, osim.Vec3(0))
    model.addForce(m)
    model.finalizeConnections()
    state = model.initSystem()
    muscle = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get("m"))
    return model, muscle, model.getCoordinateSet().get(0), state


def test_defaults_are_a_default_constructed_muscles():
    m = osim.Thelen2003Muscle()
    p = T.opensim_defaults()
    assert (p.max_isometric_force_N, p.optimal_fiber_length_m, p.tendon_slack_length_m,
            p.pennation_angle_at_optimal_rad, p.max_contraction_velocity_lo_per_s,
            p.fmax_tendon_strain, p.fmax_muscle_strain, p.kshape_active, p.kshape_passive,
            p.af, p.flen, p.fv_linear_extrap_threshold, p.maximum_pennation_angle_rad,
            p.activation_time_constant_s, p.deactivation_time_constant_s,
            p.minimum_activation) == (
        m.get_max_isometric_force(), m.get_optimal_fiber_length(), m.get_tendon_slack_length(),
        m.get_pennation_angle_at_optimal(), m.get_max_contraction_velocity(),
        m.get_FmaxTendonStrain(), m.get_FmaxMuscleStrain(), m.get_KshapeActive(),
        m.get_KshapePassive(), m.get_Af(), m.get_Flen(), m.get_fv_linear_extrap_threshold(),
        m.get_maximum_pennation_angle(), m.get_activation_time_constant(),
        m.get_deactivation_time_constant(), m.get_minimum_activation())  # fmt: skip


#: a pennated set off the defaults, so every property matters
PENNATED = T.opensim_defaults().replace(pennation_angle_at_optimal_rad=0.3, kshape_active=0.5,
                                        kshape_passive=4.0, fmax_tendon_strain=0.033,
                                        af=0.3, flen=1.8)  # fmt: skip


@pytest.mark.parametrize("params", [T.opensim_defaults(), PENNATED], ids=["defaults", "pennated"])
def test_multipliers_fibre_velocity_and_tendon_force_match_opensim(params):
    """At states (ℓ^P, ℓ^M, a) spanning shortening, lengthening, both f^V extrapolations, a
    slack tendon and fibres below and above ℓo: OpenSim's f^L, f^PE, f^V, ℓ̇^M, F^T and the
    minimum fibre length, to 1e-9 relative."""
    model, m, coord, state = _opensim_muscle(params)
    assert m.getMinimumFiberLength() == pytest.approx(params.minimum_fiber_length_m, rel=1e-14)
    lo, lts = params.optimal_fiber_length_m, params.tendon_slack_length_m
    n = 0
    for a in (0.01, 0.2, 0.5, 1.0):
        for lmn in (0.6, 0.9, 1.0, 1.05, 1.2, 1.5):
            for eps in (-0.01, 0.005, 0.02, 0.035, 0.05):
                lm = lmn * lo
                cos_a, _ = T.pennation(lm, params.fiber_width_m,
                                       params.maximum_pennation_angle_rad)  # fmt: skip
                lp = lm * cos_a + lts * (1.0 + eps)
                coord.setValue(state, lp)
                coord.setSpeedValue(state, 0.0)
                m.setActivation(state, a)
                m.setFiberLength(state, lm)
                model.realizeDynamics(state)
                _, o = T.outputs_at(params, "elastic", a, [lm], lp, 0.0)
                for ours, theirs in (
                    (o["active_force_length_multiplier"], m.getActiveForceLengthMultiplier(state)),
                    (o["passive_force_multiplier"], m.getPassiveForceMultiplier(state)),
                    (o["force_velocity_multiplier"], m.getForceVelocityMultiplier(state)),
                    (o["fiber_velocity_m_per_s"], m.getFiberVelocity(state)),
                    (o["tendon_force_N"], m.getTendonForce(state)),
                    (o["pennation_angle_rad"], m.getPennationAngle(state)),
                ):
                    assert ours == pytest.approx(theirs, rel=1e-9, abs=1e-9), (a, lmn, eps)
                n += 1
    assert n == 120


def _equilibria(params):
    """(ours − OpenSim's tendon force [N], OpenSim's own static residual at its state [N]) at
    20 (activation, path length) points from slack-ish to well stretched."""
    model, m, coord, state = _opensim_muscle(params)
    lp0 = T.MODEL.operating_point(params, "elastic", 0.02 * params.max_isometric_force_N
                                  ).path_length_m  # fmt: skip
    packed = T.MODEL.pack(params, "elastic")
    lo = params.optimal_fiber_length_m
    rows = []
    for a in (0.02, 0.3, 1.0, 0.6, 0.1):
        for dl in (-0.15 * lo, 0.0, 0.1 * lo, 0.3 * lo):
            lp = lp0 + dl
            coord.setValue(state, lp)
            coord.setSpeedValue(state, 0.0)
            m.setActivation(state, a)
            model.equilibrateMuscles(state)
            model.realizeDynamics(state)
            x = T.MODEL.initial_state(params, packed, a, lp, 0.0, "elastic")
            _, o = T.outputs_at(params, "elastic", a, x, lp, 0.0)
            theirs_res = (
                float(T.static_residual(m.getFiberLength(state), a, lp, packed.constants))
                * params.max_isometric_force_N
            )
            rows.append((o["tendon_force_N"] - m.getTendonForce(state), theirs_res))
    return np.array(rows)


def test_static_equilibria_match_opensims_tendon_force():
    """The cat soleus at 20 (activation, path length) points: our static equilibrium's tendon
    force within 1e-6 N of OpenSim's ``equilibrateMuscles`` (measured: ≤ 3.6e-8 N, which is
    OpenSim's own residual at its state)."""
    rows = _equilibria(T.cat_soleus_kbr1994())
    assert rows.shape == (20, 2)
    assert np.max(np.abs(rows[:, 0])) <= 1e-6


def test_static_equilibria_of_a_strong_pennated_muscle_differ_by_opensims_residual():
    """f_o = 1000 N, α_o = 0.3: OpenSim stops its equilibrium at a residual of up to ~4e-6 N
    (4e-9 f_o); ours is at round-off, and the two forces differ by no more than OpenSim's
    own residual (+ 1e-8 N), not by a model difference."""
    rows = _equilibria(PENNATED)
    assert np.all(np.abs(rows[:, 0]) <= 1e-8 + np.abs(rows[:, 1]))
    assert np.max(np.abs(rows[:, 1])) <= 1e-8 * PENNATED.max_isometric_force_N


def test_simulated_twitch_of_activation_matches_opensim():
    """OpenSim's first-order activation dynamics: the activation over an excitation step 0.05
    -> 0.8 at 0.02 s -> 0.05 at 0.1 s (held path) within 1e-6 of OpenSim's integration
    (measured 4.1e-10)."""
    from vexatlab.simulate import simulate

    p = T.opensim_defaults()
    model, m, coord, _ = _opensim_muscle(p)
    ctrl = osim.PrescribedController()
    ctrl.addActuator(m)
    step = osim.PiecewiseConstantFunction()
    step.addPoint(0.0, 0.05)
    step.addPoint(0.02, 0.8)
    step.addPoint(0.1, 0.05)
    ctrl.prescribeControlForActuator("m", step)
    model.addController(ctrl)
    lp = p.optimal_fiber_length_m + p.tendon_slack_length_m * 1.01
    coord.setDefaultValue(lp)
    coord.setDefaultLocked(True)
    model.finalizeConnections()
    state = model.initSystem()
    m.setActivation(state, 0.05)
    model.equilibrateMuscles(state)
    manager = osim.Manager(model)
    manager.setIntegratorAccuracy(1e-10)
    manager.initialize(state)
    times = np.linspace(0.0, 0.2, 41)
    theirs = [m.getActivation(state)]
    for t in times[1:]:
        state = manager.integrate(float(t))
        theirs.append(m.getActivation(state))
    from vexatlab.protocols import StepExcitation

    u = StepExcitation(0.8, t_on_s=0.02, t_off_s=0.1, baseline=0.05)
    r = simulate("thelen2003", p, times, np.full(times.size, lp), np.zeros(times.size), u,
                 tendon="elastic", rtol=1e-10, atol=1e-10)  # fmt: skip
    ours = np.asarray(r.activation)
    assert np.max(np.abs(ours - np.asarray(theirs))) <= 1e-6


def test_from_opensim_then_to_opensim_round_trips_exactly(tmp_path):
    """A Thelen2003Muscle printed by OpenSim (every property off its default) -> ``muscle
    from-opensim`` -> ``muscle to-opensim``: OpenSim loads the written file and every property
    reads back exactly; the file omitting all curve properties imports OpenSim's defaults."""
    from click.testing import CliRunner

    from vexatlab.cli import main
    from vexatlab.models import registry

    p = PENNATED.replace(fv_linear_extrap_threshold=0.9, maximum_pennation_angle_rad=1.2,
                         activation_time_constant_s=0.02, deactivation_time_constant_s=0.07,
                         minimum_activation=0.02, max_contraction_velocity_lo_per_s=8.0,
                         fmax_muscle_strain=0.5)  # fmt: skip
    model, _m, _c, _s = _opensim_muscle(p)
    src = tmp_path / "src.osim"
    model.printToXML(str(src))
    out = tmp_path / "t.toml"
    res = CliRunner().invoke(main, ["muscle", "from-opensim", str(src), "--muscle", "m",
                                    "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    got = registry.load_parameters(out)
    assert got.replace(name=p.name) == p
    back = tmp_path / "back.osim"
    res = CliRunner().invoke(main, ["muscle", "to-opensim", str(out), "--out", str(back)])
    assert res.exit_code == 0, res.output
    loaded = osim.Model(str(back))
    loaded.initSystem()
    t = osim.Thelen2003Muscle.safeDownCast(loaded.getMuscles().get(0))
    assert (t.get_max_isometric_force(), t.get_optimal_fiber_length(), t.get_tendon_slack_length(),
            t.get_pennation_angle_at_optimal(), t.get_max_contraction_velocity(),
            t.get_FmaxTendonStrain(), t.get_FmaxMuscleStrain(), t.get_KshapeActive(),
            t.get_KshapePassive(), t.get_Af(), t.get_Flen(), t.get_fv_linear_extrap_threshold(),
            t.get_maximum_pennation_angle(), t.get_activation_time_constant(),
            t.get_deactivation_time_constant(), t.get_minimum_activation()) == (
        p.max_isometric_force_N, p.optimal_fiber_length_m, p.tendon_slack_length_m,
        p.pennation_angle_at_optimal_rad, p.max_contraction_velocity_lo_per_s,
        p.fmax_tendon_strain, p.fmax_muscle_strain, p.kshape_active, p.kshape_passive, p.af,
        p.flen, p.fv_linear_extrap_threshold, p.maximum_pennation_angle_rad,
        p.activation_time_constant_s, p.deactivation_time_constant_s,
        p.minimum_activation)  # fmt: skip
    assert not t.get_ignore_tendon_compliance()
    # a file without any of Thelen's properties takes OpenSim's class defaults
    import re

    model, _m, _c, _s = _opensim_muscle(T.opensim_defaults())
    model.printToXML(str(src))
    text = src.read_text()
    for tag in ("FmaxTendonStrain", "FmaxMuscleStrain", "KshapeActive", "KshapePassive", "Af",
                "Flen", "fv_linear_extrap_threshold", "maximum_pennation_angle",
                "activation_time_constant", "deactivation_time_constant",
                "minimum_activation", "max_contraction_velocity"):  # fmt: skip
        text = re.sub(rf"<{tag}>[^<]*</{tag}>", "", text)
    src.write_text(text)
    assert "KshapeActive" not in text
    res = CliRunner().invoke(main, ["muscle", "from-opensim", str(src), "--muscle", "m",
                                    "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    got = registry.load_parameters(out)
    assert got.replace(name=T.opensim_defaults().name) == T.opensim_defaults()
