"""The EHTM of Haeufle et al. (2014): contract, parameters, presets, statics, and the oracle --
the publication's own MATLAB functions run under GNU Octave
(``tests/fixtures/generate_ehtm_octave.py`` wrote the numbers of ``ehtm_octave_oracle.json``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.models import ModelError, registry
from vexatlab.models import ehtm as E
from vexatlab.simulate import simulate

FIXTURE = Path(__file__).parent / "fixtures" / "ehtm_octave_oracle.json"


@pytest.fixture(scope="module")
def oracle():
    return json.loads(FIXTURE.read_text(encoding="utf-8"))


def _outputs(params, q, lce, lp, dlp):
    """The kernel's outputs at one state (activation q, CE length lce)."""
    packed = E.MODEL.pack(params, "elastic")
    out = np.empty(E.N_OUTPUTS)
    dy = np.empty(2)
    E.evaluate(np.array([q, lce]), q, lp, dlp, packed.constants, np.zeros((1, 1)), dy, out,
               np.empty(0), True, 1)  # fmt: skip
    return dict(zip(E.OUTPUT_NAMES, out, strict=True)), dy[1]


def _static_force(params, q, lp):
    packed = E.MODEL.pack(params, "elastic")
    (lce,) = E.MODEL.initial_state(params, packed, q, lp, 0.0, "elastic")
    o, v = _outputs(params, q, lce, lp, 0.0)
    return o["tendon_force_N"], lce, v


# ---- contract and parameters ----------------------------------------------------------------


def test_registered_with_its_contract():
    m = registry.get("ehtm")
    assert registry.kind("ehtm") == 3  # appended after the first three: they keep their numbers
    assert m.tendons == ("elastic",)
    assert m.state_names("elastic") == ("ce_length_m",)
    assert m.has_activation_dynamics and not m.has_analytic_jacobian
    assert m.parameter_type is E.EhtmParameters
    for name in ("tendon_force_N", "musculotendon_stiffness_N_per_m",
                 "musculotendon_damping_Ns_per_m"):  # fmt: skip
        assert name in m.output_names
    assert registry.model_of(E.haeufle2014_mus01()) == "ehtm"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"max_isometric_force_N": -1.0}, r"max_isometric_force_N = -1.0 .*\(0.0, inf\)"),
        ({"eccentric_force_factor": 1.0}, r"eccentric_force_factor = 1.0 .*\(1.0, inf\)"),
        ({"sde_min_damping_norm": 1.5}, r"sde_min_damping_norm = 1.5 .*\[0.0, 1.0\]"),
        ({"minimum_activation": 0.0}, r"minimum_activation = 0.0 .*\(0.0, 1.0\)"),
        (
            {"pee_rest_length_norm": 1.4},
            r"pee_rest_length_norm = 1.4 .*\(0.0, 1 \+ descending_width_norm = 1.35\)",
        ),
        ({"see_rest_length_m": math.nan}, r"see_rest_length_m = nan"),
    ],
)
def test_validation_names_field_value_and_range(change, message):
    with pytest.raises(ValueError, match=message):
        E.haeufle2014_mus01().replace(**change)


@pytest.mark.parametrize("name", sorted(E.PRESETS))
def test_toml_round_trip_and_registry_loader(tmp_path, name):
    p = E.preset(name)
    path = tmp_path / "ehtm.toml"
    p.to_toml(path)
    assert registry.load_parameters(path) == p
    path.write_text(path.read_text().replace("pee_exponent", "pee_exponentt"))
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['pee_exponentt'\]"):
        registry.load_parameters(path)


def test_presets_are_the_sources_values():
    m = E.preset("haeufle2014-mus01")
    # muscle_param_mus01.m derived constants (l. 97-120)
    assert m.pee_rest_length_m == pytest.approx(0.9 * 0.092, rel=1e-15)
    assert m.pee_stiffness_factor == pytest.approx(2.0 * 1420 / (0.092 * 0.45) ** 2.5, rel=1e-14)
    assert m.sde_max_damping_Ns_per_m == pytest.approx(0.3 * 1420 * 0.25 / (0.092 * 2.25))
    nll, nu, k_nl, k_l = m.see_constants()
    assert (nll, nu) == pytest.approx((1.0425 * 0.172, 0.0425 / 0.017), rel=1e-15)
    assert k_nl == pytest.approx(568 / (0.0425 * 0.172) ** 2.5, rel=1e-14)
    assert k_l == pytest.approx(568 / (0.017 * 0.172), rel=1e-15)
    cat = E.preset("cat-soleus-kbr1994")
    assert (cat.max_isometric_force_N, cat.optimal_ce_length_m, cat.see_rest_length_m) == (
        21.476803, 0.0485957, 0.0345285)  # fmt: skip
    assert E.MODEL.default_parameters("elastic") == cat
    with pytest.raises(ValueError, match="allowed values: cat-soleus-kbr1994, haeufle2014-mus01"):
        E.preset("nope")


def test_models_command_lists_and_shows_it():
    runner = CliRunner()
    r = runner.invoke(main, ["models", "list", "--json"])
    assert r.exit_code == 0, r.output
    rec = {m["name"]: m for m in json.loads(r.output)}["ehtm"]
    assert rec["tendons"] == ["elastic"] and rec["states"] == {"elastic": ["ce_length_m"]}
    r = runner.invoke(main, ["models", "show", "ehtm"])
    assert r.exit_code == 0, r.output
    assert "see_transition_force_N" in r.output and "21.476803" in r.output


# ---- the vector field -----------------------------------------------------------------------


@pytest.mark.parametrize("dlp", [-0.3, -0.02, 0.0, 0.02, 0.3])
@pytest.mark.parametrize("lce", [0.07, 0.085, 0.092, 0.1])
def test_velocity_satisfies_the_force_equilibrium(lce, dlp):
    """F_SEE + F_SDE = F_CE + F_PEE at the CE velocity the quadratic gives, on both branches."""
    p = E.haeufle2014_mus01()
    o, v = _outputs(p, 0.4, lce, 0.27, dlp)
    assert o["equilibrium_residual_N"] == pytest.approx(0.0, abs=1e-9 * p.max_isometric_force_N)
    assert o["ce_velocity_m_per_s"] == v
    assert o["tendon_force_N"] == pytest.approx(o["see_force_N"] + o["sde_force_N"], abs=1e-12)


def test_eccentric_branch_has_the_slope_factor():
    """dF_CE/dv just above 0 is S_e times the value just below (Haeufle 2014 Eq. 8 design)."""
    p = E.haeufle2014_mus01()
    c = E.pack_constants(p)
    lce, q, dv = 0.085, 0.5, 1e-9
    slope_ecc = (E._ce_force_at(lce, q, dv, c) - E._ce_force_at(lce, q, 0.0, c)) / dv
    slope_con = (E._ce_force_at(lce, q, 0.0, c) - E._ce_force_at(lce, q, -dv, c)) / dv
    assert slope_ecc / slope_con == pytest.approx(p.eccentric_slope_factor, rel=1e-5)


def test_element_stiffnesses_give_the_static_stiffness():
    """(k_CE + k_PEE) k_SEE / (k_CE + k_PEE + k_SEE) is dF_static/dℓ^P at a hold."""
    p = E.haeufle2014_mus01()
    q, lp, h = 0.5, 0.268, 1e-7
    f_hi, _, _ = _static_force(p, q, lp + h)
    f_lo, _, _ = _static_force(p, q, lp - h)
    _, lce, _ = _static_force(p, q, lp)
    o, _ = _outputs(p, q, lce, lp, 0.0)
    kf = o["ce_stiffness_N_per_m"] + o["pee_stiffness_N_per_m"]
    series = kf * o["see_stiffness_N_per_m"] / (kf + o["see_stiffness_N_per_m"])
    assert series == pytest.approx((f_hi - f_lo) / (2 * h), rel=1e-6)


def test_initial_state_errors_are_clear():
    p = E.haeufle2014_mus01()
    packed = E.MODEL.pack(p, "elastic")
    with pytest.raises(ModelError, match="shorter than the SEE rest length"):
        E.MODEL.initial_state(p, packed, 0.5, 0.1, 0.0, "elastic")


def test_moving_initial_state_shares_the_path_velocity():
    p = E.haeufle2014_mus01()
    packed = E.MODEL.pack(p, "elastic")
    (lce,) = E.MODEL.initial_state(p, packed, 0.5, 0.268, 0.01, "elastic")
    o, v = _outputs(p, 0.5, lce, 0.268, 0.01)
    kf = o["ce_stiffness_N_per_m"] + o["pee_stiffness_N_per_m"]
    share = o["see_stiffness_N_per_m"] / (o["see_stiffness_N_per_m"] + kf)
    assert v == pytest.approx(0.01 * share, rel=1e-6)


# ---- the oracle: the paper's MATLAB functions under Octave ----------------------------------


def test_static_equilibrium_matches_octave(oracle):
    """The equilibrium tendon force over the fixture's grid of path lengths and activities
    (Octave: fzero on init_muscle_force_equilib, F_MTC of mtc_model_matlab)."""
    s = oracle["static"]
    p = E.EhtmParameters(**oracle["parameters"])
    assert p == E.haeufle2014_mus01()
    for lp, q, lce_ref, f_ref in zip(s["path_length_m"], s["activity"], s["ce_length_m"],
                                     s["tendon_force_N"], strict=True):  # fmt: skip
        f, lce, v = _static_force(p, q, lp)
        assert f == pytest.approx(f_ref, rel=1e-9), (lp, q)
        assert lce == pytest.approx(lce_ref, rel=1e-9), (lp, q)
        assert abs(v) < 1e-12


def test_operating_point_realises_the_target_force():
    for params, target in ((E.haeufle2014_mus01(), 500.0), (E.cat_soleus_kbr1994(), 5.0)):
        op = E.MODEL.operating_point(params, "elastic", target)
        f, lce, _ = _static_force(params, op.excitation, op.path_length_m)
        assert f == pytest.approx(target, rel=1e-9)
        assert lce < params.optimal_ce_length_m  # the SEE stretches, the CE shortens


def _trial_path(trial):
    from scipy.interpolate import PPoly

    pp = PPoly(np.asarray(trial["coefficients_m"]).T, np.asarray(trial["breaks_s"]))
    return pp, pp.derivative()


def test_trial_matches_octave(oracle):
    """The 1.6 mm / 90 Hz trial: the tendon force within 0.5 % of the response RMS of
    Octave's ode45 solution (the same spline path; ours sampled at 20 kHz and interpolated
    linearly, as the simulator takes its inputs)."""
    trial = oracle["trial"]
    p = E.EhtmParameters(**oracle["parameters"])
    pp, dpp = _trial_path(trial)
    t_ref = np.asarray(trial["time_s"])
    f_ref = np.asarray(trial["tendon_force_N"])
    t = np.linspace(t_ref[0], t_ref[-1], 10 * (t_ref.size - 1) + 1)
    lp0, q = trial["operating_path_length_m"], trial["activity"]
    r = simulate("ehtm", p, t, lp0 + pp(t), dpp(t), q, rtol=1e-9, atol=1e-12, max_step_s=1e-4)
    f = r.tendon_force_N[::10]
    assert r.tendon_force_N[0] == pytest.approx(f_ref[0], rel=1e-9)
    response_rms = float(np.sqrt(np.mean((f_ref - f_ref[0]) ** 2)))
    error_rms = float(np.sqrt(np.mean((f - f_ref) ** 2)))
    assert response_rms > 0.05 * trial["target_force_N"]  # a real perturbation response
    assert error_rms <= 0.005 * response_rms, (error_rms, response_rms)


# ---- Kirsch ---------------------------------------------------------------------------------


@pytest.mark.parametrize("target_N", [2.5, 11.5])
def test_kirsch_hold_of_the_cat_soleus_is_transient_free(target_N):
    """At the Kirsch operating point the hold starts at its equilibrium: the force stays at the
    target within 1e-6 f_o over a trial's length with the study's solver settings."""
    p = E.cat_soleus_kbr1994()
    op = E.MODEL.operating_point(p, "elastic", target_N)
    t = np.linspace(0.0, 2048 / 333.0, 2048)
    r = simulate("ehtm", p, t, np.full(t.size, op.path_length_m), np.zeros(t.size), op.excitation)
    drift = float(np.max(np.abs(r.tendon_force_N - target_N)))
    assert drift <= 1e-6 * p.max_isometric_force_N, drift


def test_hold_linearisation_takes_the_concentric_branch():
    """At a hold ℓ̇_CE is 0 up to round-off; the CE damping is the concentric slope
    F_max (q F_isom + A_rel)/(ℓ_opt B_rel) whatever the sign of the round-off, so the hold's
    musculotendon stiffness rises smoothly with the Kirsch force."""
    p = E.cat_soleus_kbr1994()
    c = E.pack_constants(p)
    stiffness = []
    for target in [2.5 + i for i in range(10)]:
        op = E.MODEL.operating_point(p, "elastic", target)
        q, lp = op.excitation, op.path_length_m
        (lce,) = E.MODEL.initial_state(p, E.MODEL.pack(p, "elastic"), q, lp, 0.0, "elastic")
        o, _ = _outputs(p, q, lce, lp, 0.0)
        fisom = o["isometric_force_length_multiplier"]
        arel, brel = E._concentric_hill(lce, q, fisom, c)
        slope = p.max_isometric_force_N * (q * fisom + arel) / (p.optimal_ce_length_m * brel)
        assert o["ce_damping_Ns_per_m"] == pytest.approx(slope, rel=1e-12)
        stiffness.append(o["musculotendon_stiffness_N_per_m"])
    assert np.all(np.diff(stiffness) > 0), stiffness


# ---- the cat soleus of the benchmark: its card and its curve functions ----------------------

BENCHMARK = Path(__file__).parent / "fixtures" / "ehtm_benchmark_curves.json"
#: preset field -> name in catsoleusHL2002Umat41Parameters.k (the card maps them, l. 17-21)
CARD_NAMES = {
    "max_isometric_force_N": "fceOptAT", "optimal_ce_length_m": "lceOptAT",
    "descending_width_norm": "dWdes", "descending_exponent": "nuCEdes",
    "ascending_width_norm": "dWasc", "ascending_exponent": "nuCEasc",
    "hill_a_rel0": "Arel", "hill_b_rel0_per_s": "Brel", "eccentric_slope_factor": "Secc",
    "eccentric_force_factor": "Fecc", "pee_rest_length_norm": "LPEE0", "pee_exponent": "nuPEE",
    "pee_force_norm": "FPEE", "see_rest_length_m": "ltSlk", "see_nonlinear_strain": "dUSEEnll",
    "see_linear_strain": "duSEEl", "see_transition_force_N": "dFSEE0",
}  # fmt: skip


@pytest.fixture(scope="module")
def benchmark():
    return json.loads(BENCHMARK.read_text(encoding="utf-8"))


def test_cat_soleus_preset_is_the_benchmark_card(benchmark):
    card = benchmark["card_parameters"]
    p = E.cat_soleus_kbr1994()
    for field, name in CARD_NAMES.items():
        assert getattr(p, field) == card[name]["value"], field
    # the card's maximum shortening velocity is ℓ_opt B_rel0/A_rel0 (the Hill asymptote at q=1)
    assert p.hill_b_rel0_per_s / p.hill_a_rel0 == pytest.approx(card["vceMax"]["value"], 1e-6)


def test_cat_soleus_curves_are_the_benchmark_curves(benchmark):
    """F_isom, F_PEE, F_SEE and the CE force-velocity against the benchmark's calc*Umat41.m
    (the eccentric branch only at q = 1, ℓ_opt, where calcFvUmat41's derivation holds)."""
    p = E.cat_soleus_kbr1994()
    c = E.pack_constants(p)
    tol = 1e-12 * p.max_isometric_force_N
    for lce, fisom, fpee in zip(benchmark["ce_length_m"],
                                benchmark["isometric_force_length_multiplier"],
                                benchmark["pee_force_N"], strict=True):  # fmt: skip
        assert E.isometric_force(lce, c) == pytest.approx(fisom, rel=1e-13, abs=1e-15)
        assert E.pee_force(lce, c)[0] == pytest.approx(fpee, abs=tol)
    for lsee, fsee in zip(benchmark["see_length_m"], benchmark["see_force_N"], strict=True):
        assert E.see_force(lsee, c)[0] == pytest.approx(fsee, abs=tol)
    fv = benchmark["force_velocity"]
    eccentric = 0
    for lce, q, v, f in zip(fv["ce_length_m"], fv["activity"], fv["ce_velocity_m_per_s"],
                            fv["ce_force_N"], strict=True):  # fmt: skip
        assert E._ce_force_at(lce, q, v, c) == pytest.approx(f, abs=1e-9 * p.max_isometric_force_N)
        eccentric += v > 0
    assert eccentric >= 10


def test_simulate_command_takes_the_presets_and_the_activity(tmp_path, oracle):
    """``vexatlab simulate --model ehtm --preset haeufle2014-mus01 --activation q
    --path-length-m L``: a hold at the Octave static equilibrium force."""
    import pandas as pd

    s = oracle["static"]
    pairs = list(zip(s["path_length_m"], s["activity"], strict=True))
    i = pairs.index((0.264, 0.5))
    out = str(tmp_path / "a")
    args = ["simulate", "--model", "ehtm", "--preset", "haeufle2014-mus01", "--activation",
            "0.5", "--path-length-m", "0.264", "--t-end", "0.05", "--out", out]  # fmt: skip
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    trial = pd.read_csv(tmp_path / "a" / "trial.csv")
    assert trial["activation"].iloc[0] == 0.5
    np.testing.assert_allclose(trial["tendon_force_N"], s["tendon_force_N"][i], rtol=1e-9)
    r = CliRunner().invoke(main, args[:4] + ["nope"] + args[5:])
    assert r.exit_code == 2
    assert "--preset = 'nope' is not allowed; allowed values: cat-soleus-kbr1994" in r.output
    r = CliRunner().invoke(main, ["models", "show", "ehtm"])
    assert "presets (vexatlab simulate --preset NAME): cat-soleus-kbr1994, haeufle2014-mus01" in (
        r.output
    )
