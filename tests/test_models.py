"""Muscle models against the reference test vectors of spec model.md §9.

The §9 inputs are printed to 9-12 significant digits, so derivatives are compared at a relative
tolerance that the input rounding allows (the titin-1 velocity is a difference of two nearly
equal titin forces and is the most sensitive: ~1e-6).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests._spec_fixtures import spec_cat_soleus
from vexatlab.models import ModelError
from vexatlab.models.activation import activation_derivative
from vexatlab.models.hill import hill_derivative
from vexatlab.models.initialisation import hill_initial_state, vexat_initial_state
from vexatlab.models.vexat import vexat_derivative

LO = 0.0428571429
FISO = 21.4981342564


@pytest.fixture(scope="module")
def et():
    return spec_cat_soleus("elastic", "vexat")


@pytest.fixture(scope="module")
def rt():
    return spec_cat_soleus("rigid", "vexat")


# ---- activation ---------------------------------------------------------------------------


def test_activation_rise_and_fall_time_constants():
    # u ≥ a: τ = τ_A (0.5 + 1.5 a); u < a: τ = τ_D / (0.5 + 1.5 a)
    d, ac = activation_derivative(1.0, 0.2, 0.113, 0.142, 0.0)
    assert ac == 0.2
    assert d == pytest.approx(0.8 / (0.113 * (0.5 + 1.5 * 0.2)), rel=1e-15)
    d, _ = activation_derivative(0.0, 0.6, 0.113, 0.142, 0.0)
    assert d == pytest.approx(-0.6 / (0.142 / (0.5 + 1.5 * 0.6)), rel=1e-15)


def test_activation_clamping_uses_unclamped_state_for_tau():
    # a above 1: clamped to 1 for the model, derivative pushing further out is zeroed
    d, ac = activation_derivative(1.5, 1.2, 0.113, 0.142, 0.0)
    assert ac == 1.0 and d == 0.0
    # a below a_min with u above: ȧ = (u - a_c)/τ with τ from the *unclamped* a (spec §8.20)
    d, ac = activation_derivative(0.5, -0.1, 0.113, 0.142, 0.001)
    assert ac == 0.001
    assert d == pytest.approx((0.5 - 0.001) / (0.113 * (0.5 + 1.5 * -0.1)), rel=1e-15)
    d, ac = activation_derivative(0.0, 0.001, 0.113, 0.142, 0.001)
    assert d == 0.0


# ---- VEXAT elastic tendon: ET-A ------------------------------------------------------------

ET_A_LP = 0.0731411260
ET_A_A = 0.2283117981
ET_A_X0 = np.array([0.0424291044165, 0.0, 0.00620350546061, 0.00328879741041])


def test_et_a_initialisation(et):
    x0 = vexat_initial_state(et, ET_A_A, ET_A_LP, 0.0)
    np.testing.assert_allclose(x0, ET_A_X0, rtol=1e-8, atol=1e-15)
    d, out = vexat_derivative(et, x0, ET_A_A, ET_A_LP, 0.0)
    assert abs(d[0]) < 1e-12 and abs(d[1]) < 1e-9 and abs(d[3]) < 1e-18
    assert out["tendon_force_N"] == pytest.approx(4.94367236, rel=1e-8)
    assert out["fiber_length_m"] / LO == pytest.approx(0.99001244, rel=1e-8)
    assert out["crossbridge_length_m"] / LO == pytest.approx(0.0203608502, rel=1e-8)


@pytest.mark.parametrize(
    ("a", "ref", "ft", "fm", "fx"),
    [
        (
            0.2283117981,
            [0.0013969419409, -0.700657383831, 0.001, 2.98959352682e-09],
            4.9432006461,
            0.2316817791,
            0.2277546307,
        ),
        (
            0.02,
            [0.0141593908665, 5.9068222178, 0.001, 7.33340994007e-08],
            0.5318094417,
            0.0249252592,
            0.0209832213,
        ),
        (
            1.0,
            [-0.0366279383173, -9.65639925803, 0.001, 2.97333081063e-09],
            18.0866516639,
            0.8476992815,
            0.8438164955,
        ),
    ],
    ids=["ET-A1", "ET-A2", "ET-A3"],
)
def test_et_a_derivative_vectors(et, a, ref, ft, fm, fx):
    x1 = ET_A_X0 + [2e-4, 1e-3, 1e-4, 5e-5]
    d, out = vexat_derivative(et, x1, a, ET_A_LP, 0.01)
    np.testing.assert_allclose(d[:3], ref[:3], rtol=2e-6)
    np.testing.assert_allclose(d[3], ref[3], rtol=2e-6)
    assert out["tendon_force_N"] == pytest.approx(ft, rel=1e-7)
    assert out["fiber_force_N"] / FISO == pytest.approx(fm, rel=1e-7)
    assert out["active_force_N"] / FISO == pytest.approx(fx, rel=1e-7)
    assert out["titin2_force_N"] / FISO == pytest.approx(2.47344e-5, rel=1e-5)
    assert out["titin1_force_N"] == pytest.approx(out["titin2_force_N"], rel=1e-12)
    # step 32: the closed-form balance makes both force measures agree to round-off
    assert out["tendon_force_N"] == pytest.approx(out["fiber_force_along_tendon_N"], rel=1e-12)


# ---- ET-B: greedy trap ---------------------------------------------------------------------

ET_B_LP = 0.0735978426
ET_B_X0 = np.array([0.0461533984378, 0.0, 0.00806565247119, 0.00444239417398])


@pytest.mark.parametrize(
    ("a", "ref", "ft"),
    [
        (0.5, [-0.284767326263, -22.89478935, 0.001, 2.59820911134e-06], 0.0236784024),
        (0.02, [-0.856236125522, -367.606829, 0.001, 6.40821238645e-05], 0.0645586709),
    ],
    ids=["ET-B-a0.5", "ET-B-a0.02"],
)
def test_et_b_derivative_vectors(et, a, ref, ft):
    x1 = ET_B_X0 + [5e-4, 1e-3, 2e-4, 1e-4]
    d, out = vexat_derivative(et, x1, a, ET_B_LP, 0.01)
    np.testing.assert_allclose(d, ref, rtol=5e-7)
    assert out["tendon_force_N"] == pytest.approx(ft, rel=1e-7)


def test_et_b_reference_trap_is_not_an_equilibrium(et):
    d, out = vexat_derivative(et, ET_B_X0, 0.5, ET_B_LP, 0.0)
    np.testing.assert_allclose(d[:2], [-0.264934681529, -21.2931829578], rtol=1e-7)
    assert out["tendon_force_N"] == pytest.approx(0.0215557654, rel=1e-7)


def test_et_b_initialiser_finds_the_true_equilibrium(et):
    x0 = vexat_initial_state(et, 0.5, ET_B_LP, 0.0)
    d, out = vexat_derivative(et, x0, 0.5, ET_B_LP, 0.0)
    lceN = x0[0] / LO
    # the greedy search returns ℓ̃^M = 1.0769 on a slack tendon; the equilibrium is taut
    assert abs(lceN - 1.0769) > 0.05
    assert 0.98 < lceN < 1.0
    assert out["tendon_force_N"] > 10.0
    assert abs(d[0]) < 1e-12 and abs(d[1]) < 1e-9
    assert abs(out["force_balance_residual_N"]) < 1e-10


def test_no_equilibrium_raises_a_clear_error(et):
    with pytest.raises(ModelError, match="no VEXAT equilibrium"):
        vexat_initial_state(et, 1.0, 0.25, 0.0)


def test_elastic_initialisation_with_path_velocity_has_no_transient(et):
    x0 = vexat_initial_state(et, ET_A_A, ET_A_LP, 0.01)
    d, _ = vexat_derivative(et, x0, ET_A_A, ET_A_LP, 0.01)
    # v^X = 0 and the XE is at its Hill steady state: no sliding acceleration, titin balanced
    assert abs(d[1]) < 1e-8
    assert abs(d[3]) < 1e-15
    # the fiber takes the compliance share of the path velocity
    assert 0.0 < d[0] < 0.01


# ---- VEXAT rigid tendon --------------------------------------------------------------------

RT_LP = 0.0729888200
RT_X0 = np.array([0.0, 0.00626477925481, 0.00342138193703])


def test_rt_initialisation(rt):
    x0 = vexat_initial_state(rt, 0.5, RT_LP, 0.0)
    np.testing.assert_allclose(x0, RT_X0, rtol=1e-8, atol=1e-15)
    d, out = vexat_derivative(rt, x0, 0.5, RT_LP, 0.0)
    assert out["tendon_force_N"] == pytest.approx(10.7599946789, rel=1e-8)
    assert out["fiber_length_m"] / LO == pytest.approx(1.0, rel=1e-8)  # ℓP given to 10 digits
    assert out["active_force_N"] / FISO == pytest.approx(0.5, rel=1e-8)
    assert abs(d[0]) < 1e-9 and abs(d[2]) < 1e-18


@pytest.mark.parametrize(
    ("a", "ref", "ft"),
    [
        (0.5, [-4.99096039179, 0.001, -2.876480702e-08], 9.0118939146),
        (0.02, [3.88008476643, 0.001, -7.09453988908e-07], 0.4478047789),
    ],
    ids=["RT-a0.5", "RT-a0.02"],
)
def test_rt_derivative_vectors(rt, a, ref, ft):
    x1 = RT_X0 + [1e-3, 2e-4, 1e-4]
    d, out = vexat_derivative(rt, x1, a, RT_LP, 0.01)
    np.testing.assert_allclose(d, ref, rtol=2e-7)
    assert out["tendon_force_N"] == pytest.approx(ft, rel=1e-7)
    if a == 0.5:
        assert out["fiber_force_N"] / FISO == pytest.approx(0.4223423092, rel=1e-7)


# ---- impedance outputs ---------------------------------------------------------------------


def test_vexat_impedance_outputs_at_5N(et):
    x0 = vexat_initial_state(et, ET_A_A, ET_A_LP, 0.0)
    _, out = vexat_derivative(et, x0, ET_A_A, ET_A_LP, 0.0)
    # spec §4.7: at 5 N the tendon is 16.9 N/mm stiff and 0.697 N·s/mm damped (paper)
    assert out["tendon_stiffness_N_per_m"] / 1e3 == pytest.approx(16.9, abs=0.05)
    assert out["tendon_damping_Ns_per_m"] / 1e3 == pytest.approx(0.697, abs=0.005)
    # series combination of complex impedances (fiber along tendon + tendon)
    zf = complex(
        out["fiber_stiffness_along_tendon_N_per_m"], out["fiber_damping_along_tendon_Ns_per_m"]
    )
    zt = complex(out["tendon_stiffness_N_per_m"], out["tendon_damping_Ns_per_m"])
    zm = 1 / (1 / zf + 1 / zt)
    assert out["musculotendon_stiffness_N_per_m"] == pytest.approx(zm.real, rel=1e-12)
    assert out["musculotendon_damping_Ns_per_m"] == pytest.approx(zm.imag, rel=1e-12)
    # Eq. 28/29 with the fitted k̃x: CE stiffness ≈ k_AT^M = 2.90 N/mm used in the fit (App. B.4)
    assert 2.7e3 < out["ce_stiffness_eq28_N_per_m"] < 3.0e3
    assert out["ce_damping_eq29_Ns_per_m"] == pytest.approx(
        (0.5 * ET_A_A * out["active_force_length_multiplier"] * 0.346562816 + 1e-4) * FISO / LO,
        rel=1e-12,
    )


# ---- Hill ---------------------------------------------------------------------------------


def test_hill_elastic_damped_equilibrium_vector():
    p = spec_cat_soleus("elastic", "hill")
    lat = 0.0425376922
    d, out = hill_derivative(p, [lat], 0.5, 0.0735978426, 0.01, fiber_damping=0.1)
    # the reference's Newton stops at |err| ≤ 1e-6, ours converges to 1e-13: v̂ agrees to
    # the reference's own stopping error (~4e-6 relative), the tendon force to 1e-7
    assert d[0] == pytest.approx(-0.0238300120509, rel=1e-5)
    assert out["normalized_fiber_velocity"] == pytest.approx(-0.1186858117, rel=1e-5)
    assert out["force_velocity_multiplier"] == pytest.approx(0.5116605275, rel=1e-5)
    assert out["tendon_force_N"] == pytest.approx(5.3788060803, rel=1e-7)
    assert abs(out["equilibrium_residual_N"]) < 1e-10


def test_hill_rigid_vector():
    p = spec_cat_soleus("rigid", "hill")
    d, out = hill_derivative(p, [], 0.5, 0.0729888200, 0.01, fiber_damping=0.1)
    assert d.shape == (0,)
    assert out["tendon_force_N"] == pytest.approx(13.8537885160, rel=1e-8)
    assert out["normalized_fiber_velocity"] == pytest.approx(0.0498051832, rel=1e-8)
    assert out["force_velocity_multiplier"] == pytest.approx(1.2734153179, rel=1e-8)


def test_hill_undamped_uses_minimum_activation():
    p = spec_cat_soleus("rigid", "hill")
    _, out = hill_derivative(p, [], 0.0, 0.0729888200, 0.0, fiber_damping=0.0)
    # a is clamped to 0.001 when β = 0 (spec §2.5): force = (0.001 fL fV + fPE) cos α
    fl = p.curves["active_force_length"](1.0)
    fpe = p.curves["fiber_force_length"](1.0)
    cos_a = math.cos(7 * math.pi / 180)
    assert out["tendon_force_N"] == pytest.approx((0.001 * fl + fpe) * cos_a * FISO, rel=1e-7)


def test_hill_elastic_initialisation_is_static_equilibrium():
    p = spec_cat_soleus("elastic", "hill")
    x0 = hill_initial_state(p, ET_A_A, ET_A_LP, 0.0)
    d, out = hill_derivative(p, x0, ET_A_A, ET_A_LP, 0.0)
    assert abs(d[0]) < 1e-12
    # the Kirsch activation was computed from this static equilibrium at 5 N
    assert out["tendon_force_N"] == pytest.approx(5.0, rel=1e-8)


def _reference_calc_initial_muscle_state(p, a, lp, dlp, beta=0.1, iter_max=100, tol_N=1e-8):
    """A line-by-line transcription of the reference ``simulation/calcInitialMuscleState.m``
    (spec model.md §2, "Hill initialisation"): Newton on ℓ^M_AT from ℓ^P − 1.01 ℓsT on
    fiso((a fL fV + fPE + β v̂) cos α − fT) with slope k_AT^M + k_T; after each step the fiber
    velocity is k_T ℓ̇^P/(k_T + k_AT^M) and is put along the tendon (÷ cos α). Returns ℓ^M_AT."""
    ar, cv = p.architecture, p.curves
    fiso, lo, lts = ar.max_isometric_force_N, ar.optimal_fiber_length_m, ar.tendon_slack_length_m
    vmax, h = ar.max_contraction_velocity_lo_per_s, ar.fixed_width_m
    sqrt_eps = math.sqrt(np.finfo(float).eps)
    static = abs(dlp) < sqrt_eps
    lat, dlat = lp - 1.01 * lts, 0.0
    for _ in range(iter_max - 1):
        lce = math.hypot(lat, h)
        cos_a, sin_a = lat / lce, h / lce
        vhat = dlat * cos_a / (lo * vmax)
        lce_n, lt_n = lce / lo, (lp - lat) / lts
        fal, kal = cv["active_force_length"](lce_n), cv["active_force_length"](lce_n, 1)
        fpe, kpe = cv["fiber_force_length"](lce_n), cv["fiber_force_length"](lce_n, 1)
        fv = cv["force_velocity"](vhat)
        ft, kft = cv["tendon_force_length"](lt_n), cv["tendon_force_length"](lt_n, 1)
        ff = a * fal * fv + fpe + beta * vhat
        err = fiso * (ff * cos_a - ft)
        kf = fiso * (a * kal * fv + kpe) / lo
        kf_at = kf * cos_a - fiso * ff * sin_a * (-sin_a / (lce * cos_a))
        kt = fiso * kft / lts
        if abs(err) <= tol_N:
            return lat
        lat -= err / (kf_at + kt)
        if not static:
            dlce = kt * dlp / (kt + kf_at) if abs(kf_at + kt) > sqrt_eps else 0.0
            dlat = dlce * math.hypot(lat, h) / lat  # along the tendon: ÷ cos α
    raise AssertionError("the transcribed reference initialiser did not converge")


@pytest.mark.parametrize(
    ("a", "lp", "dlp"),
    [
        (ET_A_A, ET_A_LP, 0.01),
        (0.5, ET_B_LP, 0.01),
        (0.5, ET_B_LP, -0.05),
        (1.0, ET_B_LP, 0.1),
    ],
)
def test_hill_initialisation_moving_path_matches_reference(a, lp, dlp):
    # the fiber velocity (not ℓ̇^M_AT) takes the share k_T/(k_T + k_AT^M) of ℓ̇^P; splitting
    # ℓ̇^M_AT instead moved these tendon forces by 0.07 % .. 0.9 %
    p = spec_cat_soleus("elastic", "hill")
    lat_ref = _reference_calc_initial_muscle_state(p, a, lp, dlp)
    x0 = hill_initial_state(p, a, lp, dlp)
    assert x0[0] == pytest.approx(lat_ref, abs=1e-10)
    _, out = hill_derivative(p, x0, a, lp, dlp)
    _, out_ref = hill_derivative(p, [lat_ref], a, lp, dlp)
    assert out["tendon_force_N"] == pytest.approx(out_ref["tendon_force_N"], rel=1e-7)
    # the fiber velocity of the initial state is the reference's split of the path velocity
    kt, kf_at = out["tendon_stiffness_N_per_m"], out["fiber_stiffness_along_tendon_N_per_m"]
    assert out["fiber_velocity_m_per_s"] == pytest.approx(kt * dlp / (kt + kf_at), rel=1e-6)


def test_hill_initialisation_below_sqrt_eps_path_velocity_is_static():
    # reference: |ℓ̇^P| < √eps uses the static fiber solution (ℓ̇^M = 0)
    p = spec_cat_soleus("elastic", "hill")
    static = hill_initial_state(p, 0.5, ET_B_LP, 0.0)
    assert hill_initial_state(p, 0.5, ET_B_LP, 1e-8)[0] == static[0]
    assert hill_initial_state(p, 0.5, ET_B_LP, -1e-8)[0] == static[0]
    assert hill_initial_state(p, 0.5, ET_B_LP, 1e-7)[0] != static[0]


def test_model_errors_name_the_field():
    p = spec_cat_soleus("elastic", "vexat")
    with pytest.raises(ModelError, match="tendon"):
        vexat_derivative(p, ET_A_X0, 0.2, ET_A_LP, 0.0, tendon="springy")
    with pytest.raises(ModelError, match="state has shape"):
        vexat_derivative(p, ET_A_X0[:3], 0.2, ET_A_LP, 0.0)
    with pytest.raises(ModelError, match="hill_fiber_damping"):
        hill_derivative(
            spec_cat_soleus("elastic", "hill"), [0.04], 0.2, ET_A_LP, 0.0, fiber_damping=-1
        )


# ---- the same vectors through the real presets (β_A set to the §9 value 71.9) -------------


def _preset_71_9(tendon):
    import dataclasses

    from vexatlab.presets import cat_soleus as preset

    p = preset(tendon=tendon, fit="fig12", model="vexat")
    return p.replace(
        sarcomere=dataclasses.replace(p.sarcomere, titin_actin_damping_active_max=71.9)
    )


def test_preset_reproduces_et_a_vectors():
    p = _preset_71_9("elastic")
    x0 = vexat_initial_state(p, ET_A_A, ET_A_LP, 0.0)
    np.testing.assert_allclose(x0, ET_A_X0, rtol=1e-8, atol=1e-15)
    d, out = vexat_derivative(p, ET_A_X0 + [2e-4, 1e-3, 1e-4, 5e-5], ET_A_A, ET_A_LP, 0.01)
    np.testing.assert_allclose(
        d, [0.0013969419409, -0.700657383831, 0.001, 2.98959352682e-09], rtol=1e-6
    )
    assert out["tendon_force_N"] == pytest.approx(4.9432006461, rel=1e-8)


def test_preset_reproduces_rt_vectors():
    p = _preset_71_9("rigid")
    d, out = vexat_derivative(p, RT_X0 + [1e-3, 2e-4, 1e-4], 0.5, RT_LP, 0.01)
    np.testing.assert_allclose(d, [-4.99096039179, 0.001, -2.876480702e-08], rtol=1e-6)
    assert out["tendon_force_N"] == pytest.approx(9.0118939146, rel=1e-7)


def test_calibrated_mode_uses_raw_force_velocity(et):
    # spec §7.2: fV_cal(0.95 ṽ^S) == fV(ṽ^S); the model output equals the raw curve
    x1 = ET_A_X0 + [2e-4, 1e-3, 1e-4, 5e-5]
    _, out = vexat_derivative(et, x1, ET_A_A, ET_A_LP, 0.01)
    v = 2 * x1[1] / (LO * 4.65)
    assert out["force_velocity_multiplier"] == pytest.approx(
        et.curves["force_velocity"](v), rel=1e-12
    )
