"""The ``thelen2003`` model (OpenSim's Thelen2003Muscle): curves, parameters, statics,
impedance outputs. OpenSim itself is the oracle in ``tests/test_thelen2003_opensim.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vexatlab.models import registry
from vexatlab.models import thelen2003 as T
from vexatlab.simulate import simulate

P = T.opensim_defaults()
AF, FLEN, TH = P.af, P.flen, P.fv_linear_extrap_threshold


def test_toe_strain_is_opensims_exact_value_not_the_rounded_one():
    e0 = 0.04
    et = T.toe_strain(e0)
    e3 = math.exp(3.0)
    assert et == 99.0 * e0 * e3 / (166.0 * e3 - 67.0)
    assert abs(et - 0.609 * e0) > 1e-6  # the paper's rounding differs
    et, kl = T.tendon_line(P)
    # continuous at the toe's end and f^T(ε0) = 1
    lo = T.tendon_force_length(et * (1 - 1e-12), et, kl)[0]
    assert lo == pytest.approx(T.F_TOE, abs=1e-10)
    assert T.tendon_force_length(e0, et, kl)[0] == pytest.approx(1.0, abs=1e-14)
    # the toe's slope meets the linear slope (OpenSim's constants make the curve C1)
    assert T.tendon_force_length(et * (1 - 1e-12), et, kl)[1] == pytest.approx(kl, rel=1e-9)
    for f in (0.0, 0.01, 0.2, 0.33, 0.5, 1.0, 1.7):
        eps = T.tendon_strain_of_force(f, et, kl)
        assert T.tendon_force_length(eps, et, kl)[0] == pytest.approx(f, abs=1e-13)


@pytest.mark.parametrize("a", [0.01, 0.3, 1.0])
@pytest.mark.parametrize("fal", [0.2, 1.0])
def test_force_velocity_is_the_inverse_of_opensims_calcdlcen(a, fal):
    afl = a * fal
    for fv in np.r_[-0.3, np.linspace(0.0, 1.6, 33), 2.5]:
        vn, dvdf = T.fiber_velocity_norm(a, afl, fv * afl, AF, FLEN, TH)
        back, dfv = T.force_velocity(a, afl, vn, AF, FLEN, TH)
        assert back == pytest.approx(fv, abs=1e-12)
        assert dfv == pytest.approx(1.0 / (dvdf * afl), rel=1e-9)
    # maximum shortening speed at F = 0 is scaled by activation: −(0.25 + 0.75 a)
    assert T.fiber_velocity_norm(a, afl, 0.0, AF, FLEN, TH)[0] == pytest.approx(
        -(0.25 + 0.75 * a), rel=1e-14)  # fmt: skip
    # isometric at F = a f^L; continuous (C0) at the extrapolation threshold
    assert T.fiber_velocity_norm(a, afl, afl, AF, FLEN, TH)[0] == 0.0
    fmax = TH * afl * FLEN
    below = T.fiber_velocity_norm(a, afl, fmax * (1 - 1e-12), AF, FLEN, TH)[0]
    above = T.fiber_velocity_norm(a, afl, fmax * (1 + 1e-12), AF, FLEN, TH)[0]
    assert below == pytest.approx(above, rel=1e-9)


def test_passive_curve_is_zero_below_optimal_length():
    assert T.passive_force_length(0.8, 5.0, 0.6) == (0.0, 0.0)
    assert T.passive_force_length(1.6, 5.0, 0.6)[0] == pytest.approx(1.0, rel=1e-14)


def test_registered_with_its_contract():
    m = registry.get("thelen2003")
    assert registry.kind("thelen2003") == registry.names().index("thelen2003")
    assert m.state_names("elastic") == ("fiber_length_m",) and m.state_names("rigid") == ()
    assert registry.model_of(P) == "thelen2003"
    assert {"activation", "muscle_architecture", "fiber_length",
            "force_velocity_curve"} <= m.capabilities  # fmt: skip


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"max_isometric_force_N": -1.0}, r"max_isometric_force_N = -1.0 .*\(0.0, inf\)"),
        ({"flen": 1.0}, r"flen = 1.0 .*\(1.0, inf\)"),
        ({"fv_linear_extrap_threshold": 1.2}, r"fv_linear_extrap_threshold = 1.2"),
        ({"minimum_activation": 0.0}, r"minimum_activation = 0.0 .*\(0.0, 1.0\)"),
        ({"pennation_angle_at_optimal_rad": 1.5}, r"exceeds maximum_pennation_angle_rad"),
        ({"tendon": "stiff"}, r"tendon = 'stiff'; allowed elastic, rigid"),
    ],
)  # fmt: skip
def test_validation_names_field_value_and_range(change, message):
    with pytest.raises(ValueError, match=message):
        P.replace(**change)


@pytest.mark.parametrize("name", sorted(T.PRESETS))
def test_toml_round_trip_and_registry_loader(tmp_path, name):
    p = T.preset(name)
    path = tmp_path / "t.toml"
    p.to_toml(path)
    assert registry.load_parameters(path) == p
    text = path.read_text()
    path.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("af ")))
    with pytest.raises(ValueError, match=r"missing key\(s\) \['af'\]"):
        registry.load_parameters(path)


def _static(params, tendon, a, lp):
    packed = T.MODEL.pack(params, tendon)
    x = T.MODEL.initial_state(params, packed, a, lp, 0.0, tendon)
    d, o = T.outputs_at(params, tendon, a, x, lp, 0.0)
    return x, d, o


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
@pytest.mark.parametrize("a", [0.05, 0.3, 1.0])
@pytest.mark.parametrize("offset_m", [-4e-3, 0.0, 5e-3])
def test_static_equilibrium(tendon, a, offset_m):
    p = T.cat_soleus_kbr1994()
    lp = T.MODEL.operating_point(p, tendon, 5.0).path_length_m + offset_m
    x, d, o = _static(p, tendon, a, lp)
    if tendon == "elastic":
        assert abs(d[0]) <= 1e-9
    ft = o["tendon_force_N"]
    expect = p.max_isometric_force_N * (a * o["active_force_length_multiplier"]
                                        + o["passive_force_multiplier"]) * math.cos(
        o["pennation_angle_rad"])  # fmt: skip
    assert ft == pytest.approx(expect, abs=1e-8 * p.max_isometric_force_N)


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_kirsch_hold_is_transient_free(tendon):
    p = T.cat_soleus_kbr1994()
    op = T.MODEL.operating_point(p, tendon, 5.0)
    t = np.linspace(0.0, 1.0, 334)
    r = simulate("thelen2003", p, t, np.full(t.size, op.path_length_m), np.zeros(t.size),
                 op.excitation, tendon=tendon)  # fmt: skip
    assert float(np.max(np.abs(r.tendon_force_N - 5.0))) <= 1e-6 * p.max_isometric_force_N


def _fd_impedance(params, tendon, a, x, lp, omega=1.0) -> complex:
    def f(xx, lpp, dlp):
        d, o = T.outputs_at(params, tendon, a, xx, lpp, dlp)
        return np.r_[d, o["tendon_force_N"]]

    x = np.asarray(x, dtype=float)
    n = x.size
    cols = []
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1e-7 * max(abs(x[i]), 1e-3)
        cols.append((f(x + e, lp, 0.0) - f(x - e, lp, 0.0)) / (2.0 * e[i]))
    hl = 1e-7 * lp
    cols.append((f(x, lp + hl, 0.0) - f(x, lp - hl, 0.0)) / (2.0 * hl))
    cols.append((f(x, lp, 1e-6) - f(x, lp, -1e-6)) / 2e-6)
    J = np.column_stack(cols)
    A, B, C, Dm = J[:n, :n], J[:n, n:], J[n, :n], J[n, n:]
    u = np.array([1.0, 1j * omega])
    z = Dm @ u
    if n:
        z = z + C @ np.linalg.solve(1j * omega * np.eye(n) - A, B @ u)
    return complex(z)


def _fd_moving(params, tendon, a, x, lp, dlp, omega=1.0) -> complex:
    """As :func:`_fd_impedance` about a moving point (ℓ̇^P = dlp)."""

    def f(xx, lpp, v):
        d, o = T.outputs_at(params, tendon, a, xx, lpp, v)
        return np.r_[d, o["tendon_force_N"]]

    x = np.asarray(x, dtype=float)
    n = x.size
    cols = []
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1e-7 * max(abs(x[i]), 1e-3)
        cols.append((f(x + e, lp, dlp) - f(x - e, lp, dlp)) / (2.0 * e[i]))
    hl = 1e-7 * lp
    cols.append((f(x, lp + hl, dlp) - f(x, lp - hl, dlp)) / (2.0 * hl))
    cols.append((f(x, lp, dlp + 1e-7) - f(x, lp, dlp - 1e-7)) / 2e-7)
    J = np.column_stack(cols)
    A, B, C, Dm = J[:n, :n], J[:n, n:], J[n, :n], J[n, n:]
    u = np.array([1.0, 1j * omega])
    z = Dm @ u
    if n:
        z = z + C @ np.linalg.solve(1j * omega * np.eye(n) - A, B @ u)
    return complex(z)


@pytest.mark.parametrize("tendon", ["elastic"])
@pytest.mark.parametrize(("target_N", "shift"), [(3.5, 2e-2), (8.5, -2e-2), (8.5, 2e-2)])
def test_impedance_outputs_are_the_linearised_tendon_force(tendon, target_N, shift):
    """Away from the f^V kink (the elastic fibre ``shift`` × 1 % off its equilibrium, so
    moving) the outputs are the central-difference linearisation (rtol 1e-5). (A moving rigid
    fibre adds ℓ̇^P ∂cos α/∂ℓ^P times the damping, which the outputs leave out, as
    :mod:`vexatlab.models.degroote2016` states; its static state is tested below.)"""
    p = T.cat_soleus_kbr1994()
    op = T.MODEL.operating_point(p, tendon, target_N)
    x, _, _ = _static(p, tendon, op.excitation, op.path_length_m)
    dlp = shift if tendon == "rigid" else 0.0
    if tendon == "elastic":
        x = x * (1.0 + 0.01 * shift)
    _, o = T.outputs_at(p, tendon, op.excitation, x, op.path_length_m, dlp)
    assert abs(o["normalized_fiber_velocity"]) > 1e-4
    z_out = complex(o["musculotendon_stiffness_N_per_m"], o["musculotendon_damping_Ns_per_m"])
    z_fd = _fd_moving(p, tendon, op.excitation, x, op.path_length_m, dlp)
    assert z_out.real == pytest.approx(z_fd.real, rel=1e-5)
    assert z_out.imag == pytest.approx(z_fd.imag, rel=1e-5)


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_static_damping_is_the_stated_mean_of_the_kinked_slopes(tendon):
    """At a static state (ṽ = 0, the f^V kink) the damping output is the stated mean of the
    one-sided slopes; a central difference, whose error at a kink is first order, agrees to
    1e-3 on the dominant (imaginary) part."""
    p = T.cat_soleus_kbr1994()
    op = T.MODEL.operating_point(p, tendon, 8.5)
    x, _, o = _static(p, tendon, op.excitation, op.path_length_m)
    a, af = op.excitation, p.af
    mean = 4.0 / 3.0 if tendon == "elastic" else 1.5
    expect = (p.max_isometric_force_N * a * o["active_force_length_multiplier"] * mean
              * (1.0 + 1.0 / af) / (0.25 + 0.75 * a)
              / (p.max_contraction_velocity_lo_per_s * p.optimal_fiber_length_m))  # fmt: skip
    assert o["fiber_damping_Ns_per_m"] == pytest.approx(expect, rel=1e-12)
    z_fd = _fd_impedance(p, tendon, a, x, op.path_length_m)
    assert o["musculotendon_damping_Ns_per_m"] == pytest.approx(z_fd.imag, rel=1e-3)


def test_force_length_domain_is_bounded_to_physical_fibre_lengths():
    """The Gaussian is above 1 % from −0.44 ℓo: the experiments' domain must not start at a
    negative fibre length (the force-length experiment then asked for a path shorter than the
    tendon)."""
    lo, hi = T.MODEL.active_force_length_domain_norm(P)
    assert (lo, hi) == (0.2, 1.8)
    narrow = P.replace(kshape_active=0.05)
    w = math.sqrt(0.05 * math.log(100.0))
    assert T.MODEL.active_force_length_domain_norm(narrow) == (1.0 - w, 1.0 + w)
