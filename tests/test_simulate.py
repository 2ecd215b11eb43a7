"""The simulator: Kirsch operating point, compiled integrator vs the scipy Radau oracle, inputs,
result object and the ``vexatlab simulate`` command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

import perturbations
from tests._spec_fixtures import cat_soleus, spec_cat_soleus
from vexatlab.models import ModelError
from vexatlab.simulate import (
    StepExcitation,
    kirsch_activation,
    kirsch_operating_point,
    ramp,
    simulate,
)


@pytest.fixture(scope="module")
def waves():
    return perturbations.reference_waveforms()


def test_kirsch_operating_point_and_activation_match_spec():
    et = spec_cat_soleus("elastic", "vexat")
    lp0 = kirsch_operating_point(et)
    # spec §9 ET-A: ℓP = 0.0731411260 m, Hill-computed excitation 0.2283117981 at 5 N
    assert lp0 == pytest.approx(0.0731411260, rel=1e-9)
    assert kirsch_activation(et, lp0, 5.0) == pytest.approx(0.2283117981, rel=1e-8)
    rt = spec_cat_soleus("rigid", "vexat")
    lo, a_o, lts = 0.0428571429, 7 * math.pi / 180, 0.0304511278
    assert kirsch_operating_point(rt) == pytest.approx(lo * math.cos(a_o) + lts, rel=1e-9)


def test_isometric_hold_from_equilibrium_has_no_transient():
    p = cat_soleus("elastic", "vexat")
    lp0 = kirsch_operating_point(p)
    a = kirsch_activation(p, lp0, 5.0)
    t = np.linspace(0.0, 0.3, 101)
    r = simulate("vexat", p, t, np.full_like(t, lp0), np.zeros_like(t), a)
    f = r.tendon_force_N
    assert np.all(np.abs(f - f[0]) < 1e-9)
    assert np.all(np.abs(r.activation - a) < 1e-15)


@pytest.mark.parametrize(
    ("model", "tendon"),
    [("vexat", "elastic"), ("vexat", "rigid"), ("hill", "elastic"), ("hill", "rigid")],
)
def test_compiled_path_matches_scipy_radau_oracle(waves, model, tendon):
    """Kirsch 1.6 mm / 90 Hz trial, first 0.81 s (0.21 s of perturbation).

    Both integrators run the same vector field; the oracle at rtol 1e-10 / atol 1e-12, the fast
    path at rtol = atol = 1e-8 (at the reference's own 1e-6 the Hill elastic-tendon state, a
    length in metres, is only controlled to ~1e-6 m, i.e. ~1e-3 of the force; VEXAT is checked
    at the reference settings below).
    """
    p = cat_soleus(tendon, model)
    lp0 = kirsch_operating_point(p)
    a = kirsch_activation(p, lp0, 5.0)
    w = waves.get(1.6, 90)
    n = 270
    args = (model, p, waves.time_s[:n], lp0 + w.length_m[:n], w.velocity_m_per_s[:n], a)
    damping = 0.1 if tendon == "elastic" else 0.0
    oracle = simulate(*args, hill_fiber_damping=damping, method="scipy", rtol=1e-10, atol=1e-12)
    fast = simulate(*args, hill_fiber_damping=damping, rtol=1e-8, atol=1e-8)
    f0, f1 = oracle.tendon_force_N, fast.tendon_force_N
    assert np.ptp(f0) > 1.0  # the perturbation really excites the muscle
    assert np.max(np.abs(f1 - f0)) / np.max(np.abs(f0)) < 1e-5
    k0 = oracle.outputs["musculotendon_stiffness_N_per_m"]
    k1 = fast.outputs["musculotendon_stiffness_N_per_m"]
    assert np.max(np.abs(k1 - k0)) / np.max(np.abs(k0)) < 1e-4
    assert fast.solver["output"] == "step"  # the default: a step ends on every output time
    if model == "vexat":
        ref = simulate(*args)  # rtol = atol = 1e-6, max step 1 ms
        assert np.max(np.abs(ref.tendon_force_N - f0)) / np.max(np.abs(f0)) < 1e-5
    # the second-order ode23s scheme runs the same vector field
    o23 = simulate(*args, hill_fiber_damping=damping, rtol=1e-9, atol=1e-9, scheme="ros23")
    assert np.max(np.abs(o23.tendon_force_N - f0)) / np.max(np.abs(f0)) < 1e-4


@pytest.mark.parametrize(
    ("model", "bound", "bound23"), [("vexat", 1e-6, 1e-5), ("hill", 1e-4, 1e-3)]
)
def test_dense_output_matches_oracle_on_a_ramp(model, bound, bound23):
    """output="dense": free steps, the samples from the continuous extension (RODAS order 3,
    ode23s order 2). Elastic tendon, a = 0.3, +2 mm at 40 mm/s on a 0.25 ms output grid: the
    inputs kink only at the ramp's corners, so the steps outgrow the output spacing (with
    output="step" every sample is a step end). Hill's state is a length in metres, controlled
    to ~rtol m (see the oracle test above), hence its looser bounds."""
    p = cat_soleus("elastic", model)
    lp0 = kirsch_operating_point(p)
    t = np.linspace(0.0, 0.3, 1201)
    length, vel = ramp(t, 0.1, 0.15, lp0, lp0 + 2e-3)
    args = (model, p, t, length, vel, 0.3)
    oracle = simulate(*args, method="scipy", rtol=1e-10, atol=1e-12)
    f0 = oracle.tendon_force_N
    assert np.ptp(f0) > 1.0
    step = simulate(*args, rtol=1e-8, atol=1e-8)
    dense = simulate(*args, rtol=1e-8, atol=1e-8, output="dense")
    assert dense.solver["output"] == "dense" and step.solver["output"] == "step"
    assert dense.solver["n_steps"] < 0.5 * step.solver["n_steps"]
    assert np.max(np.abs(dense.tendon_force_N - f0)) / np.max(np.abs(f0)) < bound
    d23 = simulate(*args, rtol=1e-9, atol=1e-9, scheme="ros23", output="dense")
    assert np.max(np.abs(d23.tendon_force_N - f0)) / np.max(np.abs(f0)) < bound23
    # the first and last samples are the initial state and the final step end
    np.testing.assert_array_equal(dense.states[0], step.states[0])
    assert np.all(np.isfinite(dense.states))


def test_full_kirsch_trial_at_reference_settings(waves):
    p = cat_soleus("elastic", "vexat")
    lp0 = kirsch_operating_point(p)
    a = kirsch_activation(p, lp0, 5.0)
    w = waves.get(0.8, 35)
    r = simulate("vexat", p, waves.time_s, lp0 + w.length_m, w.velocity_m_per_s, a)
    assert r.time_s.shape == (2048,)
    assert np.all(np.isfinite(r.tendon_force_N))
    assert r.tendon_force_N[0] == pytest.approx(4.9437, abs=2e-3)
    assert r.solver["max_step_s"] == 1e-3 and r.solver["rtol"] == 1e-6
    df = r.to_dataframe()
    assert len(df) == 2048
    for col in (
        "time_s",
        "path_length_m",
        "path_velocity_m_per_s",
        "activation",
        "state_fiber_length_m",
        "tendon_force_N",
        "fiber_force_along_tendon_N",
        "active_force_N",
        "passive_force_N",
        "fiber_length_m",
        "fiber_velocity_m_per_s",
        "pennation_angle_rad",
        "musculotendon_stiffness_N_per_m",
        "musculotendon_damping_Ns_per_m",
    ):
        assert col in df.columns
    # the inputs are echoed back exactly on the sample grid
    np.testing.assert_allclose(r.path_length_m, lp0 + w.length_m, rtol=0, atol=1e-15)


def test_step_excitation_compiled_matches_scipy_callable():
    p = cat_soleus("rigid", "hill")
    lp0 = kirsch_operating_point(p)
    t = np.linspace(0.0, 0.5, 51)
    lp = np.full_like(t, lp0)
    step = StepExcitation(0.4, t_on_s=0.1, t_off_s=0.3, baseline=0.05)
    fast = simulate(
        "hill", p, t, lp, np.zeros_like(t), step, hill_fiber_damping=0.0, rtol=1e-10, atol=1e-10
    )
    slow = simulate(
        "hill",
        p,
        t,
        lp,
        np.zeros_like(t),
        lambda s: step(s),
        hill_fiber_damping=0.0,
        method="scipy",
        rtol=1e-10,
        atol=1e-12,
    )
    assert fast.activation[0] == pytest.approx(0.05)
    assert 0.25 < fast.activation[20] < 0.4  # rising toward 0.4 with τ = τ_A(0.5 + 1.5a)
    assert fast.activation[-1] < fast.activation[30]
    np.testing.assert_allclose(fast.activation, slow.activation, rtol=0, atol=1e-6)
    # dense output: the steps still end on the excitation's breakpoints
    for scheme in ("rodas4", "ros23"):
        dense = simulate(
            "hill",
            p,
            t,
            lp,
            np.zeros_like(t),
            step,
            hill_fiber_damping=0.0,
            rtol=1e-10,
            atol=1e-10,
            scheme=scheme,
            output="dense",
        )
        np.testing.assert_allclose(dense.activation, slow.activation, rtol=0, atol=1e-6)
    with pytest.raises(ModelError, match="callable"):
        simulate("hill", p, t, lp, np.zeros_like(t), lambda s: 0.2)


def test_ramp_input_and_velocity():
    t = np.linspace(0.0, 1.0, 11)
    length, vel = ramp(t, 0.2, 0.6, 0.0, 0.002)
    np.testing.assert_allclose(length[[0, 2, 4, 6, 10]], [0, 0, 0.001, 0.002, 0.002], atol=1e-15)
    assert vel[3] == pytest.approx(0.005) and vel[0] == 0 and vel[8] == 0
    p = cat_soleus("elastic", "hill")
    lp0 = kirsch_operating_point(p)
    r = simulate("hill", p, t, lp0 + length, vel, 0.3)
    assert r.tendon_force_N[-1] > r.tendon_force_N[0]


def test_bad_inputs_name_the_field():
    p = cat_soleus("elastic", "vexat")
    t = np.linspace(0.0, 0.1, 11)
    lp = np.full_like(t, 0.073)
    v = np.zeros_like(t)
    with pytest.raises(ModelError, match="model"):
        simulate("huxley", p, t, lp, v, 0.2)
    with pytest.raises(ModelError, match="excitation = 1.5"):
        simulate("vexat", p, t, lp, v, 1.5)
    with pytest.raises(ModelError, match="path_length_m has shape"):
        simulate("vexat", p, t, lp[:5], v, 0.2)
    with pytest.raises(ModelError, match="time_s"):
        simulate("vexat", p, t[::-1], lp, v, 0.2)
    with pytest.raises(ModelError, match="rtol"):
        simulate("vexat", p, t, lp, v, 0.2, rtol=-1.0)
    with pytest.raises(ModelError, match="output = 'spline'"):
        simulate("vexat", p, t, lp, v, 0.2, output="spline")
    with pytest.raises(ModelError, match="target_force_N"):
        kirsch_activation(p, 0.073, -1.0)


# ---- CLI ---------------------------------------------------------------------------------


def _cli(args):
    from vexatlab.cli import main

    return CliRunner().invoke(main, ["simulate", *args])


def test_cli_waveform_trial_writes_csv_and_manifest(tmp_path, waves):
    wf = tmp_path / "waveforms.csv"
    waves.to_dataframe().to_csv(wf, index=False)
    out = tmp_path / "out"
    res = _cli(
        [
            "--model",
            "vexat",
            "--tendon",
            "rigid",
            "--waveform",
            str(wf),
            "--column",
            "length_1.6mm_90hz_m",
            "--t-end",
            "0.9",
            "--out",
            str(out),
        ]
    )
    assert res.exit_code == 0, res.output
    import pandas as pd

    df = pd.read_csv(out / "trial.csv")
    assert df["time_s"].iloc[-1] <= 0.9 and len(df) == 300
    assert {"tendon_force_N", "musculotendon_stiffness_N_per_m"} <= set(df.columns)
    man = json.loads((out / "manifest.json").read_text())
    assert man["path_velocity_source"] == "column velocity_1.6mm_90hz_m_per_s"
    assert man["options"]["column"] == "length_1.6mm_90hz_m"
    assert man["solver"]["rtol"] == 1e-6 and man["solver"]["max_step_s"] == 1e-3
    assert "numpy" in man["versions"] and man["excitation"] > 0.2


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--model", "vexa"], "--model = 'vexa' is not allowed"),
        (["--model", "hill", "--activation", "2"], "--activation = 2 is outside the allowed range"),
        (["--model", "hill", "--rtol", "abc"], "--rtol = 'abc' is not a number"),
        (["--model", "hill", "--tendon", "stiff"], "--tendon = 'stiff' is not allowed"),
        (["--tendon", "rigid"], "--model is required"),
    ],
)
def test_cli_bad_input_one_line_error(tmp_path, args, message):
    res = _cli([*args, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0]


def test_rabbit_fibril_rigid_zero_slack_unpennated():
    from vexatlab.presets import rabbit_psoas_fibril

    p = rabbit_psoas_fibril("linear")
    t = np.linspace(0.0, 0.2, 21)
    lp = np.full_like(t, p.architecture.optimal_fiber_length_m)
    r = simulate("vexat", p, t, lp, np.zeros_like(t), 1.0, tendon="rigid")
    # α_o = 0 and ℓsT = 0: the fiber is the path, and at ℓo, a = 1 the XE carries ~fiso
    np.testing.assert_allclose(r.outputs["fiber_length_m"], lp, rtol=1e-15)
    assert np.all(r.outputs["pennation_angle_rad"] == 0.0)
    assert r.tendon_force_N[-1] == pytest.approx(p.architecture.max_isometric_force_N, rel=1e-3)


def test_integrator_failure_names_time_and_state():
    """Issue 7: if the integrator fails, the error names the simulated time and the state."""
    p = cat_soleus("elastic", "vexat")
    lp0 = kirsch_operating_point(p)
    t = np.linspace(0.0, 0.2, 201)
    # crushing the path to a fifth of its length drives the fiber out of the model's domain
    length, vel = ramp(t, 0.05, 0.1, lp0, 0.2 * lp0)
    with pytest.raises(ModelError) as info:
        simulate("vexat", p, t, length, vel, 0.5, max_steps=2000)
    msg = str(info.value)
    t_fail = float(msg.split("failed at t = ")[1].split(" s")[0])
    assert 0.05 < t_fail < 0.2
    assert "more than 2000 steps" in msg
    for name in ("activation = 0.5", "fiber_length_m = ", "titin1_length_half_m = "):
        assert name in msg
    # a non-finite state is reported as such, with the offending component
    x0 = [0.0424, 0.0, 0.0062, math.nan]
    with pytest.raises(
        ModelError, match=r"at t = 0 s \(non-finite state\).*titin1_length_half_m = nan"
    ):
        simulate("vexat", p, t, length, vel, 0.5, initial_state=x0)


def test_constant_activation_rigid_hill_needs_no_steps():
    """Rigid-tendon Hill at constant excitation: the activation is the only state and is at
    rest, so the trial is the algebraic model at every sample (same result as stepping)."""
    p = cat_soleus("rigid", "hill")
    lp0 = kirsch_operating_point(p)
    t = np.linspace(0.0, 0.3, 101)
    length, vel = ramp(t, 0.1, 0.2, lp0, lp0 + 1e-3)
    r = simulate("hill", p, t, length, vel, 0.3, hill_fiber_damping=0.0)
    assert r.solver["n_steps"] == 0
    assert np.all(r.activation == 0.3)
    o = simulate(
        "hill",
        p,
        t,
        length,
        vel,
        0.3,
        hill_fiber_damping=0.0,
        method="scipy",
        rtol=1e-10,
        atol=1e-12,
    )
    np.testing.assert_allclose(r.tendon_force_N, o.tendon_force_N, rtol=1e-12, atol=0)
    # a step excitation still integrates the activation
    s = simulate(
        "hill",
        p,
        t,
        length,
        vel,
        StepExcitation(0.3, t_on_s=0.05, baseline=0.1),
        hill_fiber_damping=0.0,
    )
    assert s.solver["n_steps"] > 0 and s.activation[-1] > s.activation[0]
