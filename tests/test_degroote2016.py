"""The De Groote-Fregly 2016 muscle (OpenSim ``DeGrooteFregly2016Muscle``): contract,
parameters, presets, statics, impedance linearisation, and the oracle no one here wrote --
``sympy.physics.biomechanics``'s DeGroote 2016 curve classes, value and slope of every curve
(and the inverses) within 1e-12 on dense grids that reach well outside the curves' domains.

sympy's expressions are evaluated in 40-digit arithmetic (``lambdify(..., "mpmath")``) and the
difference to our float64 curves is asserted ≤ 1e-12 · max(1, |reference|).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.models import ModelError, registry
from vexatlab.models import degroote2016 as D
from vexatlab.simulate import simulate

sympy = pytest.importorskip("sympy")
mpmath = pytest.importorskip("mpmath")
bm = pytest.importorskip("sympy.physics.biomechanics")

CURVE_TOL = 1e-12
#: OpenSim's constants, in sympy's parameter order
ACTIVE_CONSTANTS = (D.B11, D.B21, D.B31, D.B41, D.B12, D.B22, D.B32, D.B42,
                    D.B13, D.B23, D.B33, D.B43)  # fmt: skip
FV_CONSTANTS = (D.D1, D.D2, D.D3, D.D4)


def _float(x: float):
    """An exact sympy Float of a float64 (so the oracle sees exactly our constants)."""
    return sympy.Float(float(x), 40)


def _mp(expr, var):
    """(value, slope) functions of one variable, evaluated by mpmath at 40 digits."""
    f = sympy.lambdify(var, expr, "mpmath")
    g = sympy.lambdify(var, sympy.diff(expr, var), "mpmath")

    def both(x: float) -> tuple[float, float]:
        with mpmath.workdps(40):
            xm = mpmath.mpf(float(x))
            return float(f(xm)), float(g(xm))

    return both


def _assert_close(got: float, want: float, what) -> None:
    assert abs(got - want) <= CURVE_TOL * max(1.0, abs(want)), (what, got, want, got - want)


def _check_curve(ours, oracle, grid, name):
    worst = 0.0
    for x in grid:
        f, df = ours(float(x))
        rf, rdf = oracle(float(x))
        _assert_close(f, rf, (name, "value", x))
        _assert_close(df, rdf, (name, "slope", x))
        worst = max(worst, abs(f - rf) / max(1.0, abs(rf)), abs(df - rdf) / max(1.0, abs(rdf)))
    return worst


# ---- the oracle: sympy.physics.biomechanics ------------------------------------------------


@pytest.mark.parametrize("scale", [1.0, 1.7])
def test_active_force_length_matches_sympy(scale):
    """OpenSim's b11..b43 in sympy's FiberForceLengthActiveDeGroote2016; the width scale s
    enters as x = (ℓ̃ − 1)/s + 1 (OpenSim .h l. 414-441)."""
    l_m = sympy.Symbol("l_M_tilde")
    x = (l_m - 1) / _float(scale) + 1
    curve = bm.FiberForceLengthActiveDeGroote2016(x, *map(_float, ACTIVE_CONSTANTS))
    oracle = _mp(curve.doit(), l_m)
    grid = np.linspace(0.0, 2.5, 1501)  # OpenSim's domain is [0.2, 1.8]
    _check_curve(lambda v: D.active_force_length(v, scale), oracle, grid, "f^L")
    # OpenSim's b11 puts the peak at (1, 1) to round-off
    assert D.active_force_length(1.0, scale)[0] == pytest.approx(1.0, abs=1e-12)


def test_sympys_default_active_curve_is_not_opensims():
    """sympy's with_defaults are the paper's rounded constants (b11 = 0.814, ...), not OpenSim's
    (b11 = 0.8150671134243542 puts the peak at (1, 1)): measured max |difference| 0.0129 on
    ℓ̃ in [0.4, 1.6]. So the oracle tests above pass OpenSim's constants to sympy."""
    l_m = sympy.Symbol("l_M_tilde")
    oracle = _mp(bm.FiberForceLengthActiveDeGroote2016.with_defaults(l_m).doit(), l_m)
    diff = max(abs(D.active_force_length(x, 1.0)[0] - oracle(x)[0])
               for x in np.linspace(0.4, 1.6, 121))  # fmt: skip
    assert diff > 1e-3, diff


def test_force_velocity_and_its_inverse_match_sympy():
    v = sympy.Symbol("v_M_tilde")
    fv = bm.FiberForceVelocityDeGroote2016(v, *map(_float, FV_CONSTANTS))
    grid = np.linspace(-2.0, 2.0, 2001)  # the curve's domain is [-1, 1]
    _check_curve(D.force_velocity, _mp(fv.doit(), v), grid, "f^V")
    f = sympy.Symbol("fv_M")
    inv = bm.FiberForceVelocityInverseDeGroote2016(f, *map(_float, FV_CONSTANTS))
    oracle = _mp(inv.doit(), f)
    for y in np.linspace(-0.2, 2.0, 1101):
        _assert_close(D.force_velocity_inverse(float(y)), oracle(float(y))[0], ("fv^-1", y))
    # OpenSim's d1, d4 put the curve through (−1, 0) and (0, 1)
    assert D.force_velocity(0.0)[0] == pytest.approx(1.0, abs=1e-15)
    assert D.force_velocity(-1.0)[0] == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("e0", [0.6, 0.45])
def test_passive_force_length_is_sympys_curve_with_the_opensim_offset(e0):
    """OpenSim's f^PE is sympy's FiberForceLengthPassiveDeGroote2016 (c0 = e0, c1 = kPE = 4)
    renormalised to 0 at ℓ̃_min = 0.2 and 1 at 1 + e0: (f_s(ℓ̃) − f_s(0.2))/(1 − f_s(0.2))."""
    l_m = sympy.Symbol("l_M_tilde")
    fs = bm.FiberForceLengthPassiveDeGroote2016(l_m, _float(e0), _float(D.KPE)).doit()
    f_min = fs.subs(l_m, sympy.Rational(1, 5))
    oracle = _mp((fs - f_min) / (1 - f_min), l_m)
    grid = np.linspace(0.0, 2.2, 1501)
    _check_curve(lambda v: D.passive_force_length(v, e0), oracle, grid, "f^PE")
    assert D.passive_force_length(0.2, e0)[0] == pytest.approx(0.0, abs=1e-16)
    assert D.passive_force_length(1.0 + e0, e0)[0] == pytest.approx(1.0, abs=1e-15)
    # sympy's inverse of its own (un-offset) curve gives back the length
    f = sympy.Symbol("fl_M_pas")
    inv = _mp(bm.FiberForceLengthPassiveInverseDeGroote2016(f, _float(e0), _float(D.KPE)).doit(),
              f)  # fmt: skip
    fwd = _mp(fs, l_m)
    for x in (0.7, 1.0, 1.3, 1.7):
        assert inv(fwd(x)[0])[0] == pytest.approx(x, abs=1e-12)


@pytest.mark.parametrize("strain", [0.049, 0.04583333333333333, 0.1])
def test_tendon_force_length_and_its_inverse_match_sympy(strain):
    """sympy's TendonForceLengthDeGroote2016 with OpenSim's c1 = 0.2, c2 = 1, c3 = 0.2 and
    kT = ln(6)/e^T_0 (sympy order: c0 = c1, c1 = c2, c2 = c3, c3 = kT)."""
    kt = D.DeGroote2016Parameters(tendon_strain_at_one_norm_force=strain)
    kt = kt.tendon_stiffness_parameter
    assert kt == pytest.approx(math.log(6.0) / strain, rel=1e-15)
    consts = (_float(D.C1), _float(D.C2), _float(D.C3), _float(kt))
    l_t = sympy.Symbol("l_T_tilde")
    ft = bm.TendonForceLengthDeGroote2016(l_t, *consts)
    grid = np.linspace(0.9, 1.0 + 2.5 * strain, 1501)
    _check_curve(lambda v: D.tendon_force_length(v, kt), _mp(ft.doit(), l_t), grid, "f^T")
    f = sympy.Symbol("fl_T")
    oracle = _mp(bm.TendonForceLengthInverseDeGroote2016(f, *consts).doit(), f)
    for y in np.linspace(-0.19, 5.0, 1101):
        _assert_close(D.tendon_force_length_inverse(float(y), kt), oracle(float(y))[0],
                      ("f^T^-1", y))  # fmt: skip
    assert D.tendon_force_length(1.0, kt)[0] == pytest.approx(0.0, abs=1e-16)
    assert D.tendon_force_length(1.0 + strain, kt)[0] == pytest.approx(1.0, abs=1e-14)


# ---- contract and parameters ----------------------------------------------------------------


def test_registered_with_its_contract():
    m = registry.get("degroote2016")
    assert registry.kind("degroote2016") == 4  # appended: the other models keep their numbers
    assert registry.names()[:4] == ("vexat", "hill", "spring-damper", "ehtm")
    assert m.tendons == ("elastic", "rigid")
    assert m.state_names("elastic") == ("normalized_tendon_force",)
    assert m.state_names("rigid") == ()
    assert m.has_activation_dynamics and not m.has_analytic_jacobian
    assert m.parameter_type is D.DeGroote2016Parameters
    for name in ("tendon_force_N", "musculotendon_stiffness_N_per_m",
                 "musculotendon_damping_Ns_per_m", "fiber_force_N", "tendon_length_m",
                 "fiber_length_m"):  # fmt: skip
        assert name in m.output_names
    assert registry.model_of(D.opensim_defaults()) == "degroote2016"
    assert m.options == {}  # fibre damping is a parameter (an OpenSim property), default 0


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"max_isometric_force_N": -1.0}, r"max_isometric_force_N = -1.0 .*\(0.0, inf\)"),
        ({"pennation_angle_at_optimal_rad": 1.6},
         r"pennation_angle_at_optimal_rad = 1.6 .*\[0.0, 1.5707963267948966\)"),
        ({"active_force_width_scale": 0.5}, r"active_force_width_scale = 0.5 .*\[1.0, inf\)"),
        ({"fiber_damping": -0.1}, r"fiber_damping = -0.1 .*\[0.0, inf\)"),
        ({"minimum_activation": 0.0}, r"minimum_activation = 0.0 .*\(0.0, 1.0\)"),
        ({"tendon_strain_at_one_norm_force": math.nan}, r"tendon_strain_at_one_norm_force = nan"),
        ({"passive_fiber_strain_at_one_norm_force": True},
         r"passive_fiber_strain_at_one_norm_force = True"),
    ],
)  # fmt: skip
def test_validation_names_field_value_and_range(change, message):
    with pytest.raises(ValueError, match=message):
        D.opensim_defaults().replace(**change)


@pytest.mark.parametrize("name", sorted(D.PRESETS))
def test_toml_round_trip_and_registry_loader(tmp_path, name):
    p = D.preset(name)
    path = tmp_path / "dg.toml"
    p.to_toml(path)
    assert registry.load_parameters(path) == p
    text = path.read_text()
    path.write_text(text.replace("fiber_damping", "fiber_dampingg"))
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['fiber_dampingg'\]"):
        registry.load_parameters(path)
    # REQUIRE_ALL_KEYS: a file that leaves a field out is an error naming it
    path.write_text("\n".join(ln for ln in text.splitlines() if "fiber_damping" not in ln))
    with pytest.raises(ValueError, match=r"missing key\(s\) \['fiber_damping'\]"):
        registry.load_parameters(path)


def test_presets_are_their_sources_values():
    from vexatlab.presets import CAT_SOLEUS_ARCHITECTURE as arch

    cat = D.preset("cat-soleus-kbr1994")
    assert (cat.max_isometric_force_N, cat.optimal_fiber_length_m, cat.tendon_slack_length_m,
            cat.pennation_angle_at_optimal_rad, cat.max_contraction_velocity_lo_per_s,
            cat.tendon_strain_at_one_norm_force) == (
        arch.max_isometric_force_N, arch.optimal_fiber_length_m, arch.tendon_slack_length_m,
        arch.pennation_angle_rad, arch.max_contraction_velocity_lo_per_s,
        arch.tendon_strain_at_one_norm_force)  # fmt: skip
    assert cat.optimal_fiber_length_m == pytest.approx(0.027 / 0.63, rel=1e-15)
    assert cat.pennation_angle_at_optimal_rad == pytest.approx(math.radians(7), rel=1e-15)
    assert D.MODEL.default_parameters("elastic") == cat
    osim = D.preset("opensim-defaults")
    assert (osim.max_isometric_force_N, osim.optimal_fiber_length_m, osim.tendon_slack_length_m,
            osim.max_contraction_velocity_lo_per_s, osim.tendon_strain_at_one_norm_force,
            osim.passive_fiber_strain_at_one_norm_force, osim.fiber_damping,
            osim.activation_time_constant_s, osim.deactivation_time_constant_s) == (
        1000.0, 0.1, 0.2, 10.0, 0.049, 0.6, 0.0, 0.015, 0.060)  # fmt: skip
    with pytest.raises(ValueError, match="allowed values: cat-soleus-kbr1994, opensim-defaults"):
        D.preset("nope")


def test_models_command_lists_and_shows_it():
    runner = CliRunner()
    r = runner.invoke(main, ["models", "list", "--json"])
    assert r.exit_code == 0, r.output
    rec = {m["name"]: m for m in json.loads(r.output)}["degroote2016"]
    assert rec["tendons"] == ["elastic", "rigid"]
    r = runner.invoke(main, ["models", "show", "degroote2016"])
    assert r.exit_code == 0, r.output
    assert "passive_fiber_strain_at_one_norm_force" in r.output


# ---- statics ----------------------------------------------------------------------------------


def _static(params, tendon, a, lp):
    packed = D.MODEL.pack(params, tendon)
    x = D.MODEL.initial_state(params, packed, a, lp, 0.0, tendon)
    d, o = D.outputs_at(params, tendon, a, x, lp, 0.0)
    return x, d, o


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
@pytest.mark.parametrize("a", [0.05, 0.3, 1.0])
@pytest.mark.parametrize("offset_m", [-4e-3, 0.0, 5e-3])
def test_static_equilibrium_residual(tendon, a, offset_m):
    """At the initial state the fibre is at rest and F^T = f_o (a f^L f^V(0) + f^PE) cos α
    (residual ≤ 1e-8 f_o; in fact round-off)."""
    p = D.cat_soleus_kbr1994()
    lp = D.MODEL.operating_point(p, tendon, 5.0).path_length_m + offset_m
    x, d, o = _static(p, tendon, a, lp)
    fo = p.max_isometric_force_N
    assert np.all(np.abs(d) < 1e-12)
    assert abs(o["normalized_fiber_velocity"]) < 1e-12
    cos_a = math.cos(o["pennation_angle_rad"])
    lmn = o["fiber_length_m"] / p.optimal_fiber_length_m
    want = fo * (a * D.active_force_length(lmn, 1.0)[0] + D.passive_force_length(lmn, 0.6)[0])
    assert o["tendon_force_N"] == pytest.approx(want * cos_a, abs=1e-8 * fo)
    assert abs(o["equilibrium_residual_N"]) <= 1e-8 * fo


def test_damped_velocity_solves_the_force_balance():
    """β > 0, elastic tendon, away from equilibrium: a f^L f^V(ṽ) + f^PE + β ṽ = f̃^T/cos α."""
    p = D.cat_soleus_kbr1994().replace(fiber_damping=0.1)
    lp = D.MODEL.operating_point(p, "elastic", 5.0).path_length_m
    for ftn in (0.05, 0.2, 0.4):
        _, o = D.outputs_at(p, "elastic", 0.3, [ftn], lp, 0.01)
        assert abs(o["equilibrium_residual_N"]) <= 1e-12 * p.max_isometric_force_N
        assert o["passive_fiber_damping_force_N"] == pytest.approx(
            0.1 * o["normalized_fiber_velocity"] * p.max_isometric_force_N, rel=1e-15)


def test_operating_point_realises_the_target_force():
    for tendon in ("elastic", "rigid"):
        for params, target in ((D.cat_soleus_kbr1994(), 5.0), (D.opensim_defaults(), 400.0)):
            op = D.MODEL.operating_point(params, tendon, target)
            _, _, o = _static(params, tendon, op.excitation, op.path_length_m)
            assert o["tendon_force_N"] == pytest.approx(target, rel=1e-12)
    with pytest.raises(ModelError, match="needs activation"):
        D.MODEL.operating_point(D.cat_soleus_kbr1994(), "elastic", 40.0)


def test_initial_state_errors_are_clear():
    p = D.cat_soleus_kbr1994()
    with pytest.raises(ModelError, match="not longer than the tendon slack length"):
        D.MODEL.initial_state(p, D.MODEL.pack(p, "elastic"), 0.5, 0.02, 0.0, "elastic")


def test_moving_initial_state_shares_the_path_velocity():
    p = D.cat_soleus_kbr1994()
    lp = D.MODEL.operating_point(p, "elastic", 5.0).path_length_m
    (ftn,) = D.MODEL.initial_state(p, D.MODEL.pack(p, "elastic"), 0.3, lp, 0.01, "elastic")
    _, o = D.outputs_at(p, "elastic", 0.3, [ftn], lp, 0.01)
    kf, kt = o["fiber_stiffness_along_tendon_N_per_m"], o["tendon_stiffness_N_per_m"]
    assert o["fiber_velocity_along_tendon_m_per_s"] == pytest.approx(0.01 * kt / (kt + kf),
                                                                     rel=1e-6)  # fmt: skip


# ---- Kirsch ---------------------------------------------------------------------------------


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
@pytest.mark.parametrize("target_N", [2.5, 11.5])
def test_kirsch_hold_is_transient_free(tendon, target_N):
    """At the Kirsch operating point the hold starts at its equilibrium: the force stays at the
    target within 1e-6 f_o over a trial's length with the study's solver settings."""
    p = D.cat_soleus_kbr1994()
    op = D.MODEL.operating_point(p, tendon, target_N)
    t = np.linspace(0.0, 2048 / 333.0, 2048)
    r = simulate("degroote2016", p, t, np.full(t.size, op.path_length_m), np.zeros(t.size),
                 op.excitation, tendon=tendon)  # fmt: skip
    drift = float(np.max(np.abs(r.tendon_force_N - target_N)))
    assert drift <= 1e-6 * p.max_isometric_force_N, drift


# ---- impedance outputs vs a finite-difference linearisation ---------------------------------

RTOL = 1e-6
LENGTH_STEP_REL = 1e-7
VELOCITY_STEP_M_PER_S = 1e-6
#: (Kirsch target force [N] or activation, path offset from the Kirsch operating point [m])
STATES = ((3.5, 0.0), (8.5, 0.0), ("a=1", 0.0), ("a=0.5", 5e-3))


def _fd_impedance(params, tendon, a, x, lp, omega=1.0) -> complex:
    """Frequency response at ω of F_T to ℓ^P of the central-difference linearisation
    (A, B, C, D of (state derivative, F_T) w.r.t. (state, ℓ^P, ℓ̇^P)), as
    tests/test_impedance_linearisation.py does."""

    def f(xx, lpp, dlp):
        d, o = D.outputs_at(params, tendon, a, xx, lpp, dlp)
        return np.r_[d, o["tendon_force_N"]]

    x = np.asarray(x, dtype=float)
    n = x.size
    cols = []
    for i in range(n):
        e = np.zeros(n)
        e[i] = LENGTH_STEP_REL * max(abs(x[i]), 1e-3)
        cols.append((f(x + e, lp, 0.0) - f(x - e, lp, 0.0)) / (2.0 * e[i]))
    hl = LENGTH_STEP_REL * lp
    cols.append((f(x, lp + hl, 0.0) - f(x, lp - hl, 0.0)) / (2.0 * hl))
    hv = VELOCITY_STEP_M_PER_S
    cols.append((f(x, lp, hv) - f(x, lp, -hv)) / (2.0 * hv))
    J = np.column_stack(cols)
    A, B, C, Dm = J[:n, :n], J[:n, n:], J[n, :n], J[n, n:]
    u = np.array([1.0, 1j * omega])
    z = Dm @ u
    if n:
        z = z + C @ np.linalg.solve(1j * omega * np.eye(n) - A, B @ u)
    return complex(z)


@pytest.mark.parametrize("damping", [0.0, 0.1])
@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_impedance_outputs_are_the_linearised_tendon_force(tendon, damping):
    """k_mt + i d_mt = Z_FD(ω = 1 rad/s) (rtol 1e-6 on each part), at the Kirsch operating
    point (3.5 N, 8.5 N, a = 1) and 5 mm longer at a = 0.5; with the tendon, the outputs are
    the fibre along the tendon in series with k_T."""
    p = D.cat_soleus_kbr1994().replace(fiber_damping=damping)
    op_lp = D.MODEL.operating_point(p, tendon, 5.0).path_length_m
    for rule, offset in STATES:
        if isinstance(rule, str):
            a, lp = float(rule[2:]), op_lp + offset
        else:
            op = D.MODEL.operating_point(p, tendon, rule)
            a, lp = op.excitation, op.path_length_m
        x, _, o = _static(p, tendon, a, lp)
        z_out = complex(o["musculotendon_stiffness_N_per_m"], o["musculotendon_damping_Ns_per_m"])
        z_fd = _fd_impedance(p, tendon, a, x, lp)
        assert z_out.real == pytest.approx(z_fd.real, rel=RTOL), (rule, z_out, z_fd)
        assert z_out.imag == pytest.approx(z_fd.imag, rel=RTOL), (rule, z_out, z_fd)
        z_f = complex(o["fiber_stiffness_along_tendon_N_per_m"],
                      o["fiber_damping_along_tendon_Ns_per_m"])  # fmt: skip
        if tendon == "elastic":
            series = 1.0 / (1.0 / z_f + 1.0 / o["tendon_stiffness_N_per_m"])
            assert abs(series - z_out) <= 1e-12 * abs(z_out)
            # the tendon alone: with the state held, ∂F_T/∂ℓ^P = 0 (F_T is the state)
        else:
            assert z_f == z_out and o["tendon_stiffness_N_per_m"] == math.inf


def test_simulate_command_takes_the_preset_and_the_tendon(tmp_path):
    """``vexatlab simulate --model degroote2016 --preset cat-soleus-kbr1994 --tendon rigid``:
    a hold at the static force of that state."""
    import pandas as pd

    p = D.cat_soleus_kbr1994()
    for tendon in ("elastic", "rigid"):
        out = str(tmp_path / tendon)
        args = ["simulate", "--model", "degroote2016", "--preset", "cat-soleus-kbr1994",
                "--tendon", tendon, "--activation", "0.3", "--path-length-m", "0.073",
                "--t-end", "0.05", "--out", out]  # fmt: skip
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 0, r.output
        f = pd.read_csv(f"{out}/trial.csv")["tendon_force_N"].to_numpy()
        _, _, o = _static(p, tendon, 0.3, 0.073)
        assert np.max(np.abs(f - o["tendon_force_N"])) <= 1e-6 * p.max_isometric_force_N
