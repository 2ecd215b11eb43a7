"""Physics checks of the muscle models through the simulator (issue 7).

* initialisation: a constant path at a = 0.2, 0.5, 1.0 holds the tendon force for 1 s;
* isometric VEXAT at ℓo, a = 1 develops f_o along the tendon (calibrated f^L);
* the rigid-tendon Hill model has negative stiffness on the descending limb (paper Eq. 26);
* at the operating point of the crossbridge (XE) fit the elastic-tendon VEXAT preset
  reproduces the Kirsch Fig. 12 targets it was fitted to;
* the elastic-tendon force-balance residual errF (spec model.md §1.4) at every output sample;
* compiled integrator vs the scipy Radau oracle on a lengthening ramp onto the descending limb.

Everything runs on the real presets (:func:`vexatlab.presets.cat_soleus`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import perturbations
from vexatlab.models.hill import hill_derivative
from vexatlab.models.initialisation import vexat_initial_state
from vexatlab.models.vexat import build_vexat_system, vexat_derivative
from vexatlab.presets import cat_soleus
from vexatlab.simulate import kirsch_operating_point, ramp, simulate

#: Kirsch et al. (1994) Fig. 12 soleus lines at 5 N (experiments.md (e) step 4) [N/m, N·s/m].
TARGET_STIFFNESS_N_PER_M = 2.475e3
TARGET_DAMPING_NS_PER_M = 0.0198e3
#: The nominal tension of the XE fit [N].
FIT_FORCE_N = 5.0
#: What the preset gives at the fit's operating point (measured; the tests below hold it to
#: ± 0.5 %): k_mt 2.45954 N/mm (−0.62 % of the target), the fibre and tendon stiffness outputs
#: in series 2.45917 N/mm (−0.64 %), the fibre and tendon damping outputs as separate series
#: dampers 0.0194436 N·s/mm (−1.80 %).
MEASURED_STIFFNESS_N_PER_M = 2459.54
MEASURED_SERIES_STIFFNESS_N_PER_M = 2459.17
MEASURED_SERIES_DAMPING_NS_PER_M = 19.4436
MEASURED_RTOL = 0.005


def _damping(tendon: str) -> float:
    """Hill fiber damping of the Kirsch runs: 0.1 elastic, 0 rigid (kirsch1994 §2.5)."""
    return 0.1 if tendon == "elastic" else 0.0


def _geometry(p):
    arch = p.architecture
    lo = float(arch.optimal_fiber_length_m)
    h = lo * math.sin(float(arch.pennation_angle_rad))
    return lo, h, float(arch.tendon_slack_length_m), float(arch.max_isometric_force_N)


# ---- 1. initialisation -----------------------------------------------------------------------


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
@pytest.mark.parametrize("model", ["vexat", "hill"])
def test_constant_path_holds_the_initial_force_for_one_second(model, tendon):
    """Issue 7: at the Kirsch operating point and a = 0.2, 0.5, 1.0 the tendon force stays within
    1e-6·f_o of its initial value over 1 s (reference solver settings)."""
    p = cat_soleus(tendon=tendon, model=model)
    fo = p.architecture.max_isometric_force_N
    lp0 = kirsch_operating_point(p)
    t = np.linspace(0.0, 1.0, 334)
    forces = []
    for a in (0.2, 0.5, 1.0):
        r = simulate(
            model,
            p,
            t,
            np.full_like(t, lp0),
            np.zeros_like(t),
            a,
            hill_fiber_damping=_damping(tendon),
        )
        f = r.tendon_force_N
        assert np.all(np.isfinite(f))
        assert np.max(np.abs(f - f[0])) <= 1e-6 * fo, (a, np.max(np.abs(f - f[0])) / fo)
        assert np.all(r.activation == r.activation[0])
        forces.append(f[0])
    # the three activations are three different operating states (not a force-free trivial hold)
    assert forces[0] > 0.15 * fo and forces[1] > 2.0 * forces[0] and forces[2] > 0.9 * fo


# ---- 2. physics ---------------------------------------------------------------------------------


def _isometric_path_at_optimal_length(p, tendon: str) -> float:
    """Path length that holds the a = 1 fiber at ℓo (the tendon stretched by the force it
    carries: fixed point of ℓ^P = ℓo cos αo + ℓsT·(f^T)⁻¹(F_T(ℓ^P)/f_o))."""
    lo, h, lts, fo = _geometry(p)
    lat0 = math.sqrt(lo * lo - h * h)
    lp = lat0 + lts
    if tendon == "rigid":
        return lp
    for _ in range(30):
        x = vexat_initial_state(p, 1.0, lp, 0.0)
        _, out = vexat_derivative(p, x, 1.0, lp, 0.0)
        new = lat0 + lts * p.curves["tendon_force_length"].x_given_y(out["tendon_force_N"] / fo)
        if abs(new - lp) < 1e-15:
            break
        lp = new
    return lp


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_isometric_vexat_at_optimal_length_full_activation_gives_fo(tendon):
    """Isometric VEXAT at ℓo and a = 1 carries ≈ f_o along the tendon.

    With the calibrated f^L the isometric XE strain 1/k̃x per half sarcomere moves the filament
    overlap exactly onto the shifted f^L peak, so the *active* force is f_o to round-off (the
    raw f^L would give only f^L(1 − 2/k̃x) ≈ 0.990-0.994 f_o; checked below). The tendon then
    carries (f_o + passive)·cos α. Tolerance of "≈ f_o": the pennation loses 1 − cos αo = 0.75 %
    and the passive titin + ECM force at ℓo (≈ 0.4-0.5 % of f_o, less than 1/cos αo − 1) gives
    part of it back, so f_o cos αo ≤ F_T ≤ f_o, i.e. |F_T/f_o − 1| ≤ 1 − cos αo.
    """
    p = cat_soleus(tendon=tendon, model="vexat")
    lo, _, _, fo = _geometry(p)
    alpha_o = float(p.architecture.pennation_angle_rad)
    lp = _isometric_path_at_optimal_length(p, tendon)
    t = np.linspace(0.0, 0.2, 21)
    r = simulate("vexat", p, t, np.full_like(t, lp), np.zeros_like(t), 1.0)
    out = {k: v[-1] for k, v in r.outputs.items()}
    assert out["fiber_length_m"] / lo == pytest.approx(1.0, abs=1e-9)
    # the calibration: XE force a·f^L·f^V = f_o exactly at ℓo
    assert out["active_force_length_multiplier"] == pytest.approx(1.0, abs=1e-9)
    assert out["active_force_N"] == pytest.approx(fo, rel=1e-9)
    kx = p.sarcomere.crossbridge_stiffness_norm
    raw = p.curves["active_force_length"](1.0 - 2.0 / kx)
    assert raw < 1.0 - 5e-3  # without the calibration the check above would fail
    # the tendon carries the fiber force projected along it (step 28/32)
    cos_a = math.cos(out["pennation_angle_rad"])
    along = (out["active_force_N"] + out["passive_force_N"]) * cos_a - out["compressive_force_N"]
    assert out["tendon_force_N"] == pytest.approx(along, rel=1e-12)
    assert 0.0 < out["passive_force_N"] < (1.0 / math.cos(alpha_o) - 1.0) * fo
    assert out["tendon_force_N"] == pytest.approx(fo, rel=1.0 - math.cos(alpha_o))
    assert fo * cos_a <= out["tendon_force_N"] <= fo


@pytest.mark.parametrize("fiber_length_norm", [1.05, 1.1])
def test_rigid_hill_has_negative_stiffness_on_the_descending_limb(fiber_length_norm):
    """Paper Eq. 26: k^M = f_o(a f^L' f^V + f^PE')/ℓo < 0 just past ℓo at a = 1 -- the Hill
    model cannot be stable there -- while VEXAT (XE stiffness) stays positive.

    (Right at ℓo the f^L plateau's flat shoulder and f^PE' keep the Hill stiffness positive up to
    ℓ̃^M ≈ 1.03.)
    """
    ph = cat_soleus(tendon="rigid", model="hill")
    pv = cat_soleus(tendon="rigid", model="vexat")
    lo, h, lts, _ = _geometry(ph)
    lp = math.sqrt((fiber_length_norm * lo) ** 2 - h * h) + lts
    t = np.linspace(0.0, 0.1, 11)
    path = np.full_like(t, lp)
    r = simulate("hill", ph, t, path, np.zeros_like(t), 1.0, hill_fiber_damping=0.0)
    k_hill = r.outputs["musculotendon_stiffness_N_per_m"]
    assert np.all(k_hill < 0.0)
    assert ph.curves["active_force_length"](fiber_length_norm, der=1) < 0.0
    # the sign does not depend on the projection convention: the force falls with path length
    d = 1e-7
    f_plus = hill_derivative(ph, [], 1.0, lp + d, 0.0, fiber_damping=0.0)[1]["tendon_force_N"]
    f_minus = hill_derivative(ph, [], 1.0, lp - d, 0.0, fiber_damping=0.0)[1]["tendon_force_N"]
    assert (f_plus - f_minus) / (2 * d) < 0.0
    rv = simulate("vexat", pv, t, path, np.zeros_like(t), 1.0)
    assert np.all(rv.outputs["musculotendon_stiffness_N_per_m"] > 0.0)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "along-tendon projection misses dℓ^M/dℓ^M_AT = cos α: the stiffness output "
        "k_f cos α − f sin α ∂α/∂ℓ (reference formula, model.md §1.3 step 33, experiments.md §0) "
        "is 1/cos α times ∂F_T/∂ℓ^P; rigid Hill at ℓ̃^M = 1.05, a = 1: output −468.768 N/m, "
        "finite difference −465.600 N/m (ratio 1.00682 = 1/cos α)"
    ),
)
def test_rigid_hill_stiffness_output_is_the_derivative_of_the_tendon_force():
    p = cat_soleus(tendon="rigid", model="hill")
    lo, h, lts, _ = _geometry(p)
    lp = math.sqrt((1.05 * lo) ** 2 - h * h) + lts
    _, out = hill_derivative(p, [], 1.0, lp, 0.0, fiber_damping=0.0)
    d = 1e-7
    f_plus = hill_derivative(p, [], 1.0, lp + d, 0.0, fiber_damping=0.0)[1]["tendon_force_N"]
    f_minus = hill_derivative(p, [], 1.0, lp - d, 0.0, fiber_damping=0.0)[1]["tendon_force_N"]
    slope = (f_plus - f_minus) / (2 * d)
    assert out["musculotendon_stiffness_N_per_m"] == pytest.approx(slope, rel=1e-5)


def _xe_fit_operating_point(p):
    """The crossbridge fit's operating point (experiments.md (e) step 4, model.md §5.4 step 2):
    the Kirsch path (fiber at ℓo under passive tension alone), the activation whose equilibrium
    tendon force is 5 N, in initialisation mode (active titin damping off) as the fit evaluates
    it. Returns (path length, activation, model outputs)."""
    sysm = build_vexat_system(p, initialization=True)
    lp = kirsch_operating_point(p)

    def outputs(a):
        x = vexat_initial_state(p, a, lp, 0.0, system=sysm)
        return vexat_derivative(p, x, a, lp, 0.0, system=sysm)[1]

    a = brentq(
        lambda a: outputs(a)["tendon_force_N"] - FIT_FORCE_N, 0.1, 0.5, xtol=1e-14, rtol=1e-13
    )
    return lp, a, outputs(a)


@pytest.fixture(scope="module")
def xe_operating_point():
    return _xe_fit_operating_point(cat_soleus(tendon="elastic", fit="fig12", model="vexat"))


def test_xe_fit_operating_point_is_the_specified_one(xe_operating_point):
    lp, a, out = xe_operating_point
    p = cat_soleus(tendon="elastic", fit="fig12", model="vexat")
    lo = p.architecture.optimal_fiber_length_m
    assert out["tendon_force_N"] == pytest.approx(FIT_FORCE_N, rel=1e-10)
    # paper: a = 0.231 at 5 N; the fiber is slightly shorter than ℓo (the tendon took up 5 N)
    assert a == pytest.approx(0.231, abs=5e-4)
    assert 0.985 < out["fiber_length_m"] / lo < 1.0


def test_preset_stiffness_reproduces_the_xe_fit_target(xe_operating_point):
    """k_mt of the elastic-tendon VEXAT preset at the fit's operating point is the measured
    2.4595 N/mm ± 0.5 %, i.e. −0.62 % (−1.1 to −0.1 %) of the Kirsch Fig. 12 target 2.475 N/mm
    it was fitted to (the fit's step-4 rotation into the fiber is not the inverse of the
    model's projection along the tendon, a cos α factor). Both series conventions give the same
    stiffness to 1.5e-4."""
    _, _, out = xe_operating_point
    k_model = out["musculotendon_stiffness_N_per_m"]
    assert k_model == pytest.approx(MEASURED_STIFFNESS_N_PER_M, rel=MEASURED_RTOL)
    assert k_model < TARGET_STIFFNESS_N_PER_M  # the cos α offset is a deficit
    k_series = 1.0 / (
        1.0 / out["fiber_stiffness_along_tendon_N_per_m"] + 1.0 / out["tendon_stiffness_N_per_m"]
    )
    assert k_series == pytest.approx(MEASURED_SERIES_STIFFNESS_N_PER_M, rel=MEASURED_RTOL)
    assert k_series == pytest.approx(k_model, rel=1.5e-4)


def test_preset_damping_reproduces_the_xe_fit_target_in_the_fits_convention(xe_operating_point):
    """The fit removed the tendon as a damper in series with a damper (model.md §5.4 step 3,
    d_fAT = (1/d_mt − 1/d_T)⁻¹ with the model's d_T = f_o(U k̂^T + β^ε)/ℓsT). Recombining the
    model's own along-tendon fiber damping and tendon damping the same way gives the measured
    0.019444 N·s/mm ± 0.5 %, i.e. −1.80 % (−2.3 to −1.3 %) of the 0.0198 N·s/mm target. Most
    of the offset is the fit's step 4, d_f = d_fAT cos α/(cos α − ℓ sin α ∂α/∂ℓ) = d_fAT cos²α,
    against the model's d_fAT = d_f cos α: a round trip loses cos³α (−2.3 % on the fiber,
    diluted by the series tendon). With the active titin damping on (simulation mode rather
    than the fit's initialisation mode) the same number is 0.019396 N·s/mm, −2.04 %."""
    _, _, out = xe_operating_point
    d_series = 1.0 / (
        1.0 / out["fiber_damping_along_tendon_Ns_per_m"] + 1.0 / out["tendon_damping_Ns_per_m"]
    )
    assert d_series == pytest.approx(MEASURED_SERIES_DAMPING_NS_PER_M, rel=MEASURED_RTOL)
    assert d_series < TARGET_DAMPING_NS_PER_M
    # the tendon damping is U·k̂^T + β^ε (the smoothed stiffness curve), not U·f^T'
    p = cat_soleus(tendon="elastic", fit="fig12", model="vexat")
    lts, fo = p.architecture.tendon_slack_length_m, p.architecture.max_isometric_force_N
    ltn = out["tendon_length_m"] / lts
    d_t = (
        fo
        * (
            p.architecture.tendon_damping_linear_s * p.curves["tendon_stiffness"](ltn)
            + p.architecture.numerical_damping
        )
        / lts
    )
    assert out["tendon_damping_Ns_per_m"] == pytest.approx(d_t, rel=1e-12)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "model impedance output vs the XE fit: musculotendon_damping_Ns_per_m combines fiber and "
        "tendon as complex impedances k + i·d (i.e. at ω = 1 rad/s), "
        "d_mt ≈ k_mt²(d_fAT/k_fAT² + d_T/k_T²) = 29.40 N·s/m, +48.5 % over the 19.8 N·s/m the "
        "preset was fitted to; the fit (model.md §5.4 step 3) removed the tendon as separate "
        "series dampers. The two conventions (both the reference's) disagree."
    ),
)
def test_preset_damping_output_reproduces_the_xe_fit_target(xe_operating_point):
    _, _, out = xe_operating_point
    assert out["musculotendon_damping_Ns_per_m"] == pytest.approx(TARGET_DAMPING_NS_PER_M, rel=0.02)


# ---- 3. force-balance residual ------------------------------------------------------------------


@pytest.fixture(scope="module")
def waves():
    return perturbations.reference_waveforms()


@pytest.mark.parametrize("a", [0.02, 0.2283, 1.0])
def test_elastic_force_balance_residual_at_every_sample(waves, a):
    """errF = −(f^X + f^2 + f^ECM) cos α + f^KE + f^T in units of f_o (spec model.md §1.4, the
    reference asserts |errF| ≤ tol = 1e-8 in the Kirsch runs): the simulator's
    ``force_balance_residual_N`` is errF·f_o, so the check is on |residual_N|/f_o ≤ 1e-8. It is
    also recomputed here from the force outputs, and the Hill model's damped-equilibrium
    residual meets the same bound."""
    n = 600  # 1.8 s: 0.6 s hold + 1.2 s of the 1.6 mm / 90 Hz perturbation
    w = waves.get(1.6, 90)
    t = waves.time_s[:n]
    for model in ("vexat", "hill"):
        p = cat_soleus(tendon="elastic", model=model)
        fo = p.architecture.max_isometric_force_N
        lp0 = kirsch_operating_point(p)
        r = simulate(model, p, t, lp0 + w.length_m[:n], w.velocity_m_per_s[:n], a)
        o = r.outputs
        assert np.ptp(r.tendon_force_N) > 0.05 * np.max(r.tendon_force_N)  # it is perturbed
        if model == "vexat":
            err = o["force_balance_residual_N"] / fo
            cos_a = np.cos(o["pennation_angle_rad"])
            recomputed = (
                -(o["active_force_N"] + o["passive_force_N"]) * cos_a
                + o["compressive_force_N"]
                + o["tendon_force_N"]
            ) / fo
            assert np.max(np.abs(recomputed)) <= 1e-8
        else:
            err = o["equilibrium_residual_N"] / fo
        assert err.shape == t.shape
        assert np.max(np.abs(err)) <= 1e-8, (model, np.max(np.abs(err)))


# ---- 4. oracle on the descending limb -----------------------------------------------------------


@pytest.mark.parametrize("model", ["vexat", "hill"])
def test_compiled_matches_oracle_on_a_ramp_onto_the_descending_limb(model):
    """Elastic tendon, a = 0.5: 0.05 s hold, +8 mm at 40 mm/s, 0.15 s hold. The fiber goes from
    ≈ ℓo to ≈ 1.16 ℓo, well down the descending limb of f^L. Same tolerances as the Kirsch
    oracle test (tests/test_simulate.py): oracle Radau rtol 1e-10 / atol 1e-12, fast path
    rtol = atol = 1e-8; VEXAT also at the reference settings (1e-6, 1 ms)."""
    p = cat_soleus(tendon="elastic", model=model)
    lo = p.architecture.optimal_fiber_length_m
    lp0 = kirsch_operating_point(p)
    t = np.linspace(0.0, 0.4, 134)
    dx, v = ramp(t, 0.05, 0.25, 0.0, 0.008)
    args = (model, p, t, lp0 + dx, v, 0.5)
    oracle = simulate(*args, method="scipy", rtol=1e-10, atol=1e-12)
    fast = simulate(*args, rtol=1e-8, atol=1e-8)
    lce = oracle.outputs["fiber_length_m"] / lo
    fl = oracle.outputs["active_force_length_multiplier"]
    end = np.searchsorted(t, 0.25)
    assert lce[0] < 1.01 and lce[-1] > 1.1
    # on the descending limb: f^L falls while the fiber lengthens
    assert fl[-1] < 0.85 and np.all(np.diff(fl[end // 2 : end]) < 0)
    f0, f1 = oracle.tendon_force_N, fast.tendon_force_N
    assert np.ptp(f0) > 3.0
    assert np.max(np.abs(f1 - f0)) / np.max(np.abs(f0)) < 1e-5
    k0 = oracle.outputs["musculotendon_stiffness_N_per_m"]
    k1 = fast.outputs["musculotendon_stiffness_N_per_m"]
    assert np.max(np.abs(k1 - k0)) / np.max(np.abs(k0)) < 1e-4
    if model == "vexat":
        ref = simulate(*args)
        assert np.max(np.abs(ref.tendon_force_N - f0)) / np.max(np.abs(f0)) < 1e-5
