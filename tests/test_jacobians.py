"""Analytic Jacobians (vexatlab.models.jacobians, system_jacobian) against central differences
of the model functions, and the integrator with analytic vs finite-difference Jacobians."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import perturbations
from vexatlab import presets
from vexatlab.models import ModelError
from vexatlab.models import hill as H
from vexatlab.models import vexat as V
from vexatlab.models.jacobians import hill_jacobian_cached, vexat_jacobian_cached
from vexatlab.models.registry import CACHE_SIZE
from vexatlab.simulate import build_problem, kirsch_activation, kirsch_operating_point, simulate
from vexatlab.simulation.system import _SQRT_EPS, system_eval, system_jacobian


def _system(model, p, tendon, damping):
    """The packed model (VexatSystem/HillSystem) and the output names of a trial's model."""
    if model == "vexat":
        return V.build_vexat_system(p, tendon), V.OUTPUT_NAMES
    return H.build_hill_system(p, tendon, damping), H.OUTPUT_NAMES


def _problem(model, p, tendon, damping, t_in, lp, dlp, excitation):
    opts = {"fiber_damping": damping} if model == "hill" else {}
    prob, _ = build_problem(model, p, t_in, lp, dlp, excitation, tendon=tendon,
                            model_options=opts)  # fmt: skip
    return prob


@pytest.fixture(scope="module")
def waves():
    return perturbations.reference_waveforms()


def _trial(waves, model, tendon, params=None, n=900):
    p = params if params is not None else presets.cat_soleus(tendon=tendon, model=model)
    lp0 = kirsch_operating_point(p)
    a = kirsch_activation(p, lp0, 5.0)
    w = waves.get(1.6, 90)
    damping = 0.1 if tendon == "elastic" else 0.0
    r = simulate(
        model,
        p,
        waves.time_s[:n],
        lp0 + w.length_m[:n],
        w.velocity_m_per_s[:n],
        a,
        hill_fiber_damping=damping,
        tendon=tendon,
    )
    return p, r, damping


def _central(F, x, a, lp, dlp, rel):
    """Central differences of F in every state and in a, ℓ^P, ℓ̇^P."""
    cols = []
    for j in range(x.size):
        d = rel * max(abs(x[j]), 1e-6)
        xp, xm = x.copy(), x.copy()
        xp[j] += d
        xm[j] -= d
        cols.append((F(xp, a, lp, dlp) - F(xm, a, lp, dlp)) / (2 * d))
    cols.append((F(x, a + rel, lp, dlp) - F(x, a - rel, lp, dlp)) / (2 * rel))
    d = rel * lp
    cols.append((F(x, a, lp + d, dlp) - F(x, a, lp - d, dlp)) / (2 * d))
    d = rel * 0.01
    cols.append((F(x, a, lp, dlp + d) - F(x, a, lp, dlp - d)) / (2 * d))
    return np.column_stack(cols)


def _check_model_jacobian(model, sysm, states, path_m, vel_m_s, activations, initialization=False):
    c, bank = sysm.constants, sysm.curves
    evaluate = V.vexat_evaluate_cached if model == "vexat" else H.hill_evaluate_cached
    jac = vexat_jacobian_cached if model == "vexat" else hill_jacobian_cached
    n_out = V.N_OUTPUTS if model == "vexat" else H.N_OUTPUTS
    n = states.shape[1]
    no_cache = np.empty(0)

    def F(x, a, lp, dlp):
        d = np.empty(n)
        evaluate(x, a, lp, dlp, c, bank, d, np.empty(n_out), no_cache, False, 0)
        return d

    worst = 0.0
    for x, lp, dlp in zip(states, path_m, vel_m_s, strict=True):
        for a in activations:
            cache = np.full(CACHE_SIZE, np.nan)
            d0 = np.empty(n)
            evaluate(x, a, lp, dlp, c, bank, d0, np.empty(n_out), cache, False, 0)
            J = np.full((n, n), np.nan)
            da, dp, dd = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
            assert jac(x, a, lp, dlp, c, bank, cache, 0, J, da, dp, dd)
            analytic = np.column_stack([J, da, dp, dd])
            numeric = _central(F, x, a, lp, dlp, 1e-7)
            scale = np.maximum(np.abs(numeric).max(axis=1, keepdims=True), 1e-300)
            worst = max(worst, float(np.max(np.abs(analytic - numeric) / scale)))
    # central differences at 1e-7 relative step are accurate to ~1e-8 here (measured: their
    # error falls as step^2 from 1e-4 to 1e-7, to 1e-8 where the curves bend most, with ~1e-9
    # of rounding and Hill-solver noise); a wrong chain-rule term shows up at 1e-3 or more
    assert worst < 1e-6, worst
    return worst


@pytest.mark.parametrize(
    ("model", "tendon"), [("vexat", "elastic"), ("vexat", "rigid"), ("hill", "elastic")]
)
def test_model_jacobian_matches_central_differences_on_a_kirsch_trial(waves, model, tendon):
    p, r, damping = _trial(waves, model, tendon)
    sysm, _ = _system(model, p, tendon, damping)
    idx = np.arange(250, 900, 59)
    _check_model_jacobian(
        model,
        sysm,
        r.states[idx],
        r.path_length_m[idx],
        r.path_velocity_m_per_s[idx],
        (float(r.activation[0]), 0.6, 1.0 - 1e-3),
    )


def test_vexat_jacobian_in_initialisation_mode_and_on_the_descending_limb():
    p = presets.cat_soleus(tendon="elastic", model="vexat")
    sysm = V.build_vexat_system(p, "elastic", initialization=True)
    lo = p.architecture.optimal_fiber_length_m
    lts = p.architecture.tendon_slack_length_m
    states, paths, vels = [], [], []
    for stretch in (0.8, 1.0, 1.25):
        lce = stretch * lo
        # a state off equilibrium on purpose: every term of the force balance is non-zero
        states.append([lce, 0.01 * lo, 0.35 * lce * 0.5, 0.2 * lce * 0.5])
        paths.append(lce * 0.99 + 1.02 * lts)
        vels.append(0.05 * lo)
    _check_model_jacobian("vexat", sysm, np.array(states), paths, vels, (0.05, 0.5, 1.0))


def test_unpennated_zero_slack_rigid_fibril_jacobian():
    p = presets.rabbit_psoas_fibril("linear")
    sysm = V.build_vexat_system(p, "rigid")
    lo = p.architecture.optimal_fiber_length_m
    states = np.array([[0.0, 0.3 * lo, 0.2 * lo], [0.02 * lo, 0.33 * lo, 0.25 * lo]])
    _check_model_jacobian("vexat", sysm, states, [lo, 1.4 * lo], [0.0, 0.1 * lo], (0.3, 1.0))


@pytest.mark.parametrize(("model", "tendon"), [("vexat", "elastic"), ("hill", "elastic")])
def test_system_jacobian_time_column_is_the_input_chain(waves, model, tendon):
    """∂f/∂t from the interpolation slopes equals a central difference in t inside a sample
    interval, and the activation row is ȧ's own (forward) derivative."""
    p, r, damping = _trial(waves, model, tendon)
    _, names = _system(model, p, tendon, damping)
    w = waves.get(1.6, 90)
    t_in = waves.time_s
    lp = kirsch_operating_point(p) + w.length_m
    dlp = w.velocity_m_per_s
    prob = _problem(model, p, tendon, damping, t_in, lp, dlp, float(r.activation[0]))
    n = 1 + r.states.shape[1]
    out = np.empty(len(names))

    def F(t, y):
        d = np.empty(n)
        system_eval(prob, t, y, d, out, np.empty(0), False)
        return d

    for k in (300, 555, 800):
        y = np.concatenate([[r.activation[k]], r.states[k]])
        t = t_in[k] + 0.4 * (t_in[k + 1] - t_in[k])
        cache = np.full(CACHE_SIZE, np.nan)
        f0 = np.empty(n)
        system_eval(prob, t, y, f0, out, cache, False)
        J, ft = np.zeros((n, n)), np.zeros(n)
        s = [np.zeros(n) for _ in range(3)]
        assert system_jacobian(prob, t, y, J, ft, *s, cache)
        dt = 1e-4 * (t_in[k + 1] - t_in[k])
        ft_num = (F(t + dt, y) - F(t - dt, y)) / (2 * dt)
        np.testing.assert_allclose(ft, ft_num, rtol=1e-5, atol=1e-9 * np.max(np.abs(ft_num)))
        assert ft[0] == 0.0
        assert np.all(J[0, 1:] == 0.0)
        delta = _SQRT_EPS * max(abs(y[0]), 1e-5)
        yp = y.copy()
        yp[0] += delta
        assert J[0, 0] == (F(t, yp)[0] - f0[0]) / delta


@pytest.mark.parametrize(
    ("model", "tendon"),
    [("vexat", "elastic"), ("vexat", "rigid"), ("hill", "elastic"), ("hill", "rigid")],
)
def test_analytic_and_finite_difference_jacobians_integrate_to_the_same_trial(waves, model, tendon):
    p = presets.cat_soleus(tendon=tendon, model=model)
    lp0 = kirsch_operating_point(p)
    a = kirsch_activation(p, lp0, 5.0)
    w = waves.get(1.6, 90)
    n = 700
    args = (model, p, waves.time_s[:n], lp0 + w.length_m[:n], w.velocity_m_per_s[:n], a)
    damping = 0.1 if tendon == "elastic" else 0.0
    kw = {"hill_fiber_damping": damping, "rtol": 1e-9, "atol": 1e-9}
    fast = simulate(*args, **kw)
    fd = simulate(*args, **kw, jacobian="finite-difference")
    assert fast.solver["jacobian"] == "analytic"
    assert fd.solver["jacobian"] == "finite-difference"
    if tendon == "elastic" or model == "vexat":
        # the analytic path really ran: no finite-difference fallback on this trial
        assert fast.solver["n_jacobian"] > 0
        assert fast.solver["n_jacobian_finite_difference"] == 0
        assert fd.solver["n_jacobian_finite_difference"] == fd.solver["n_jacobian"]
    f0, f1 = fd.tendon_force_N, fast.tendon_force_N
    assert np.max(np.abs(f1 - f0)) / np.max(np.abs(f0)) < 1e-6


def test_unknown_jacobian_is_a_clear_error(waves):
    p = presets.cat_soleus(tendon="elastic", model="vexat")
    t = waves.time_s[:10]
    with pytest.raises(ModelError, match="jacobian = 'exact' is not allowed"):
        simulate(
            "vexat",
            p,
            t,
            np.full(10, kirsch_operating_point(p)),
            np.zeros(10),
            0.2,
            jacobian="exact",
        )


def test_unpennated_elastic_tendon_jacobian():
    """The h = 0 branch of the kinematics (cos α = 1) with an elastic tendon: the cat soleus
    preset with its fixed width set to zero."""
    p = presets.cat_soleus(tendon="elastic", model="vexat")
    sysm = V.build_vexat_system(p, "elastic")
    c = sysm.constants.copy()
    c[V.C_H] = 0.0
    flat = dataclasses.replace(sysm, constants=c)
    lo = p.architecture.optimal_fiber_length_m
    lts = p.architecture.tendon_slack_length_m
    states = np.array(
        [[lce, 0.02 * lo, 0.35 * lce * 0.5, 0.2 * lce * 0.5] for lce in (0.9 * lo, 1.1 * lo)]
    )
    paths = [0.9 * lo + 1.03 * lts, 1.1 * lo + 1.02 * lts]
    _check_model_jacobian("vexat", flat, states, paths, [0.01, -0.02], (0.2, 0.9))


def test_degenerate_states_fall_back_to_finite_differences():
    # an unpennated rigid-tendon fibril of zero length: no derivative of the kinematics
    p = presets.rabbit_psoas_fibril("linear")
    sysm = V.build_vexat_system(p, "rigid")
    lo = p.architecture.optimal_fiber_length_m
    x = np.array([0.0, 0.3 * lo, 0.2 * lo])
    J = np.zeros((3, 3))
    s = [np.zeros(3) for _ in range(3)]
    cache = np.full(CACHE_SIZE, np.nan)
    lp = p.architecture.tendon_slack_length_m  # fiber length 0
    assert not vexat_jacobian_cached(x, 0.5, lp, 0.0, sysm.constants, sysm.curves, cache, 0, J, *s)


@pytest.mark.parametrize(("a", "inside"), [(0.5, True), (1.0, False), (1.2, False)])
def test_activation_column_follows_the_clamp(waves, a, inside):
    """∂f/∂a is the model's ∂f/∂a_c inside [a_min, 1) and 0 where the clamp holds a_c fixed --
    the side a forward difference sees."""
    p, r, damping = _trial(waves, "vexat", "elastic", n=300)
    _, names = _system("vexat", p, "elastic", damping)
    w = waves.get(1.6, 90)
    t_in = waves.time_s
    lp = kirsch_operating_point(p) + w.length_m
    prob = _problem("vexat", p, "elastic", damping, t_in, lp, w.velocity_m_per_s, 1.0)
    y = np.concatenate([[a], r.states[200]])
    n = y.size
    cache = np.full(CACHE_SIZE, np.nan)
    f0 = np.empty(n)
    out = np.empty(len(names))
    t = t_in[200]
    system_eval(prob, t, y, f0, out, cache, False)
    J, ft = np.zeros((n, n)), np.zeros(n)
    s = [np.zeros(n) for _ in range(3)]
    assert system_jacobian(prob, t, y, J, ft, *s, cache)
    if inside:
        np.testing.assert_array_equal(J[1:, 0], s[0][1:])
        assert np.max(np.abs(J[1:, 0])) > 0.0
    else:
        assert np.all(J[1:, 0] == 0.0)
