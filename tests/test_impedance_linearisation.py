"""Every stiffness and damping output against a finite-difference linearisation of F_T.

The models' impedance outputs (VEXAT and Hill, elastic and rigid tendon) are analytic
linearisations. Here they are checked against central differences of the model's own force
output F_T(x, ℓ^P, ℓ̇^P) and state derivative (``vexat_derivative``, ``hill_derivative``) at
static equilibrium states: the Kirsch operating point (fibre at ℓo under passive force) with
the activations of the 3.5 N and 8.5 N Kirsch targets and a = 1, and the path 5 mm longer
(descending limb) at a = 0.5, on each model's own preset (Hill fibre damping β = 0.1 with the
elastic tendon and 0 with the rigid one, as the Kirsch runs).

Conventions (spec experiments.md §0, model.md §1.3 step 33; ``vexat.py``, ``hill.py``)
--------------------------------------------------------------------------------------
* An impedance is z = k + iω·d evaluated at **ω = 1 rad/s**: elements are combined as the
  complex numbers k + i·d (titin segments 1 and 2 in series, in parallel with the ECM and the
  crossbridge (XE); the tendon in series with the fibre). The finite-difference side is the
  frequency response at ω = 1 rad/s of the linearised system: with A, B, C, D the central-
  difference Jacobians of (responding state derivatives, F_T) w.r.t. (responding states,
  ℓ^P, ℓ̇^P) and u = (1, iω), Z = D u + C (iωI − A)⁻¹ B u.
* Which states respond: VEXAT lets the titin segment ℓ^1_H (a damped element, so its
  series combination with segment 2 is frequency dependent) and, with the elastic tendon, the
  fibre length ℓ^M respond; the XE attachment (v^S_H, ℓ^S_H) is **held** -- the model's XE
  impedance k_X + i d_X is that of a spring-damper between fixed attachment points. The Hill
  elastic-tendon state ℓ^M_AT responds; the rigid Hill has no state.
* Projection along the tendon: the outputs k_fAT = k_f cos α − f sin α ∂α/∂ℓ^M and
  d_fAT = d_f cos α are the derivatives of the along-tendon force w.r.t. the *fibre* length
  and velocity. Since dℓ^M/dℓ^M_AT = cos α, the derivative w.r.t. the along-tendon length is
  cos α (k_fAT + i d_fAT). Hence, with z_fAT and z_T = k_T + i d_T the model's outputs:

  - rigid tendon: Z_FD = cos α · (k_mt + i d_mt) (and k_mt, d_mt = k_fAT, d_fAT);
  - elastic tendon: Z_FD = (1/(cos α · z_fAT) + 1/z_T)⁻¹, while the musculotendon output is
    (1/z_fAT + 1/z_T)⁻¹: it does not carry the cos α of the fibre branch through the series
    combination, so cos α (k_mt + i d_mt) differs from Z_FD at these states by −0.09 to
    −0.29 % in stiffness and +0.07 to +0.19 % in damping (VEXAT), +0.003 to +0.11 % and
    −0.007 to −0.015 % (Hill) (strict xfail below).

  The compressive element f^KE, whose projection differs again, is zero at all these states
  (asserted).
* Static states only: at ℓ̇^P = 0 with the titin segments balanced, products of a velocity
  with the derivative of a velocity coefficient (∂β/∂ℓ · v) vanish; the outputs leave them
  out, so they are only exact there.

Finite differences: relative steps 1e-7 in the lengths, 1e-6 m/s in the path velocity
(a 1e-6 relative length step leaves a truncation error of 9e-6 in the Hill elastic-tendon
model at 3.5 N, whose nearly force-free fibre velocity responds strongly; 1e-7 is converged).
Measured agreement with the outputs (largest relative difference of the stiffness or the
damping part over the four states): rigid VEXAT 4.7e-10, rigid Hill 2.2e-9; elastic fibre
branch 9.8e-10 / 2.1e-9 and series check 1.4e-9 / 3.6e-9 (VEXAT / Hill); XE stiffness and
damping 1.0e-9 / 3.2e-11, Eq. 28 9.7e-10; Hill tendon stiffness 4.0e-10. Asserted at
RTOL = 1e-6 on the stiffness and the damping separately.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from vexatlab.models import hill as _hill
from vexatlab.models import vexat as _vx
from vexatlab.models.initialisation import hill_initial_state, vexat_initial_state
from vexatlab.presets import cat_soleus
from vexatlab.simulate import kirsch_activation, kirsch_operating_point

RTOL = 1e-6
LENGTH_STEP_REL = 1e-7
VELOCITY_STEP_M_PER_S = 1e-6
OMEGA_RAD_PER_S = 1.0
#: (activation rule, path offset from the Kirsch operating point [m])
STATES = (("3.5 N", 0.0), ("8.5 N", 0.0), (1.0, 0.0), (0.5, 5e-3))
CASES = (("vexat", "elastic"), ("vexat", "rigid"), ("hill", "elastic"), ("hill", "rigid"))


def kirsch_hill_damping(tendon: str) -> float:
    """Hill fibre damping of the Kirsch runs (kirsch1994 §2.5)."""
    return 0.1 if tendon == "elastic" else 0.0


@dataclass
class Point:
    """A model at one static state, with its outputs and evaluation function."""

    model: str
    tendon: str
    params: Any
    state: np.ndarray
    activation: float
    path_m: float
    outputs: dict[str, float]
    evaluate: Any  # (state, path_m, path_velocity) -> (derivative, outputs)
    responding: tuple[int, ...]

    @property
    def cos_alpha(self) -> float:
        return math.cos(self.outputs["pennation_angle_rad"])

    def z(self, stiffness: str, damping: str) -> complex:
        return complex(self.outputs[stiffness], self.outputs[damping])


def _evaluator(model: str, params, tendon: str, beta: float):
    if model == "vexat":
        sysm = _vx.build_vexat_system(params, tendon)
        responding = (0, 3) if tendon == "elastic" else (2,)

        def evaluate(x, lp, dlp, a):
            return _vx.vexat_derivative(params, x, a, lp, dlp, system=sysm)

        def initial(a, lp):
            return vexat_initial_state(params, a, lp, 0.0, tendon=tendon, system=sysm)

    else:
        sysm = _hill.build_hill_system(params, tendon, beta)
        responding = (0,) if tendon == "elastic" else ()

        def evaluate(x, lp, dlp, a):
            return _hill.hill_derivative(params, x, a, lp, dlp, system=sysm)

        def initial(a, lp):
            return hill_initial_state(params, a, lp, 0.0, tendon=tendon, system=sysm)

    return evaluate, initial, responding


def make_point(model, tendon, params, activation, path_m, state=None, beta=None) -> Point:
    """The model's equilibrium (or the given state) at ``activation`` and ``path_m``."""
    beta = kirsch_hill_damping(tendon) if beta is None else beta
    evaluate, initial, responding = _evaluator(model, params, tendon, beta)
    x = np.asarray(initial(activation, path_m) if state is None else state, dtype=float)
    d, out = evaluate(x, path_m, 0.0, activation)
    assert np.all(np.abs(d) < 1e-12), d  # static: every state derivative ~0

    def ev(xx, lp, dlp):
        return evaluate(xx, lp, dlp, activation)

    return Point(model, tendon, params, x, activation, path_m, out, ev, responding)


def jacobians(pt: Point, output: str = "tendon_force_N"):
    """Central-difference (A, B, C, D) of (responding derivatives, ``output``)."""
    n = len(pt.responding)

    def f(x, lp, dlp):
        d, out = pt.evaluate(x, lp, dlp)
        return np.r_[d[list(pt.responding)], out[output]]

    x, lp = pt.state, pt.path_m
    cols = []
    for i in pt.responding:
        e = np.zeros_like(x)
        e[i] = LENGTH_STEP_REL * abs(x[i])
        cols.append((f(x + e, lp, 0.0) - f(x - e, lp, 0.0)) / (2.0 * e[i]))
    hl = LENGTH_STEP_REL * lp
    cols.append((f(x, lp + hl, 0.0) - f(x, lp - hl, 0.0)) / (2.0 * hl))
    hv = VELOCITY_STEP_M_PER_S
    cols.append((f(x, lp, hv) - f(x, lp, -hv)) / (2.0 * hv))
    J = np.column_stack(cols)
    return J[:n, :n], J[:n, n:], J[n, :n], J[n, n:]


def fd_impedance(pt: Point, output: str = "tendon_force_N", omega=OMEGA_RAD_PER_S) -> complex:
    """Frequency response of ``output`` to ℓ^P at ``omega`` of the linearised model."""
    A, B, C, D = jacobians(pt, output)
    u = np.array([1.0, 1j * omega])
    z = D @ u
    if len(pt.responding):
        z = z + C @ np.linalg.solve(1j * omega * np.eye(len(pt.responding)) - A, B @ u)
    return complex(z)


def series(*z: complex) -> complex:
    """Elements in series (complex impedances)."""
    return 1.0 / sum(1.0 / v for v in z)


def assert_impedance(got: complex, want: complex, rtol: float = RTOL, what: str = "") -> None:
    """Stiffness (real) and damping (imaginary) parts each within ``rtol`` of ``want``."""
    assert got.real == pytest.approx(want.real, rel=rtol), (what, "stiffness", got, want)
    assert got.imag == pytest.approx(want.imag, rel=rtol), (what, "damping", got, want)


@functools.cache
def _points(model: str, tendon: str) -> tuple[Point, ...]:
    """The model's equilibrium at each of :data:`STATES` (cached; do not mutate)."""
    p = cat_soleus(tendon=tendon, model=model)
    lp0 = kirsch_operating_point(p)
    out = []
    for rule, offset in STATES:
        a = kirsch_activation(p, lp0, float(rule.split()[0])) if isinstance(rule, str) else rule
        pt = make_point(model, tendon, p, a, lp0 + offset)
        assert pt.outputs.get("compressive_force_N", 0.0) == 0.0  # f^KE inactive
        out.append(pt)
    return tuple(out)


def _held(pt: Point) -> Point:
    """``pt`` with every state held (no responding state)."""
    return dataclasses.replace(pt, responding=())


def _rigid_view(pt: Point, beta: float | None = None) -> Point:
    """The same fibre state evaluated by the rigid-tendon variant of the same parameter set
    (its fibre follows ℓ^P − ℓsT): the fibre alone as a function of the along-tendon
    kinematics."""
    lp = pt.outputs["fiber_length_along_tendon_m"] + pt.params.architecture.tendon_slack_length_m
    state = pt.state[1:] if pt.model == "vexat" else np.empty(0)
    return make_point(pt.model, "rigid", pt.params, pt.activation, lp, state=state,
                      beta=kirsch_hill_damping(pt.tendon) if beta is None else beta)  # fmt: skip


# ---- tests ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(("model", "tendon"), CASES)
def test_output_combination_rules(model, tendon):
    """The stated projection and series rules hold within the outputs (rtol 1e-12)."""
    for pt in _points(model, tendon):
        o, c = pt.outputs, pt.cos_alpha
        sin_a = math.sin(o["pennation_angle_rad"])
        dalpha = -sin_a / (c * o["fiber_length_m"])
        k_fat = o["fiber_stiffness_N_per_m"] * c - o["fiber_force_N"] * sin_a * dalpha
        assert o["fiber_stiffness_along_tendon_N_per_m"] == pytest.approx(k_fat, rel=1e-12)
        assert o["fiber_damping_along_tendon_Ns_per_m"] == pytest.approx(
            o["fiber_damping_Ns_per_m"] * c, rel=1e-12
        )
        z_fat = pt.z("fiber_stiffness_along_tendon_N_per_m", "fiber_damping_along_tendon_Ns_per_m")
        z_mt = pt.z("musculotendon_stiffness_N_per_m", "musculotendon_damping_Ns_per_m")
        if pt.tendon == "rigid":
            assert z_mt == z_fat
            assert o["tendon_stiffness_N_per_m"] == math.inf and o["tendon_damping_Ns_per_m"] == 0
        else:
            z_t = pt.z("tendon_stiffness_N_per_m", "tendon_damping_Ns_per_m")
            assert_impedance(z_mt, series(z_fat, z_t), rtol=1e-12)


@pytest.mark.parametrize("model", ["vexat", "hill"])
def test_rigid_tendon_outputs_are_the_linearised_tendon_force(model):
    """Rigid tendon: Z_FD(ω = 1) = cos α (k_mt + i d_mt)."""
    for pt in _points(model, "rigid"):
        z_mt = pt.z("musculotendon_stiffness_N_per_m", "musculotendon_damping_Ns_per_m")
        assert_impedance(fd_impedance(pt), pt.cos_alpha * z_mt, what=(pt.activation, pt.path_m))


@pytest.mark.parametrize("model", ["vexat", "hill"])
def test_elastic_fibre_outputs_are_the_linearised_fibre_force(model):
    """Elastic tendon, fibre branch: the same fibre state driven along the tendon (the
    rigid-tendon variant) linearises to cos α (k_fAT + i d_fAT) of the elastic model's outputs."""
    for pt in _points(model, "elastic"):
        z_fat = pt.z("fiber_stiffness_along_tendon_N_per_m", "fiber_damping_along_tendon_Ns_per_m")
        rigid = _rigid_view(pt)
        assert rigid.outputs["tendon_force_N"] == pytest.approx(pt.outputs["tendon_force_N"],
                                                                 rel=1e-6)  # fmt: skip
        assert_impedance(fd_impedance(rigid), pt.cos_alpha * z_fat, what=pt.activation)


@pytest.mark.parametrize("model", ["vexat", "hill"])
def test_elastic_musculotendon_linearisation_is_fibre_and_tendon_outputs_in_series(model):
    """Elastic tendon: Z_FD(ω = 1) = (1/(cos α z_fAT) + 1/z_T)⁻¹ with the outputs z_fAT, z_T
    (so, with the fibre check above, the tendon outputs k_T, d_T are the tendon's)."""
    for pt in _points(model, "elastic"):
        z_fat = pt.z("fiber_stiffness_along_tendon_N_per_m", "fiber_damping_along_tendon_Ns_per_m")
        z_t = pt.z("tendon_stiffness_N_per_m", "tendon_damping_Ns_per_m")
        assert_impedance(fd_impedance(pt), series(pt.cos_alpha * z_fat, z_t), what=pt.activation)


def test_hill_tendon_outputs_are_the_tendon_force_derivatives():
    """Hill, elastic tendon: with the fibre state held, ∂F_T/∂ℓ^P = k_T and ∂F_T/∂ℓ̇^P = 0 =
    d_T (the Hill tendon is purely elastic)."""
    for pt in _points("hill", "elastic"):
        _, _, _, D = jacobians(pt)
        assert D[0] == pytest.approx(pt.outputs["tendon_stiffness_N_per_m"], rel=RTOL)
        assert D[1] == 0.0 and pt.outputs["tendon_damping_Ns_per_m"] == 0.0


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_vexat_crossbridge_outputs_are_the_xe_force_derivatives(tendon):
    """VEXAT XE: with every state held (attachment fixed), the XE force a f^L (k_X ℓ^X + β_X
    v^X) differentiated w.r.t. ℓ^P and ℓ̇^P through ℓ^M (dℓ^M/dℓ^P = dℓ̇^M/dℓ̇^P = cos α along
    a rigid tendon) gives cos α k_X and cos α d_X (both half sarcomeres in series: the ×0.5 in
    the outputs)."""
    for pt in _points("vexat", tendon):
        rigid = _held(_rigid_view(pt) if tendon == "elastic" else pt)
        _, _, _, D = jacobians(rigid, "active_force_N")
        c = rigid.cos_alpha
        assert D[0] / c == pytest.approx(pt.outputs["crossbridge_stiffness_N_per_m"], rel=RTOL)
        assert D[1] / c == pytest.approx(pt.outputs["crossbridge_damping_Ns_per_m"], rel=RTOL)


@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_vexat_eq28_stiffness_is_the_fibre_force_derivative_with_titin_held(tendon):
    """Paper Eq. 28 (``ce_stiffness_eq28_N_per_m``): with every state held -- titin ℓ^1 too,
    so only titin segment 2 stretches -- ∂F_fibre/∂ℓ^M = ½(a f^L k_X + k_2 + k_ECM) f_o/ℓo."""
    for pt in _points("vexat", tendon):
        rigid = _held(_rigid_view(pt) if tendon == "elastic" else pt)
        _, _, _, D = jacobians(rigid, "fiber_force_N")
        assert D[0] / rigid.cos_alpha == pytest.approx(pt.outputs["ce_stiffness_eq28_N_per_m"],
                                                       rel=RTOL)  # fmt: skip


@pytest.mark.xfail(
    strict=True,
    reason=(
        "paper Eq. 29 (ce_damping_eq29_Ns_per_m = (½ a f^L β_X + β^ε) f_o/ℓo) counts the "
        "numerical damping β^ε in full, but the model applies it to the half-fibre velocity in "
        "the ECM force (spec model.md §8 item 6), so ∂F_fibre/∂ℓ̇^M is (½ a f^L β_X + ½ β^ε) "
        "f_o/ℓo: Eq. 29 is 0.0251 N·s/m (0.03-0.19 %) above the linearisation at these states"
    ),
)
@pytest.mark.parametrize("tendon", ["elastic", "rigid"])
def test_vexat_eq29_damping_is_the_fibre_force_derivative_with_titin_held(tendon):
    for pt in _points("vexat", tendon):
        rigid = _held(_rigid_view(pt) if tendon == "elastic" else pt)
        _, _, _, D = jacobians(rigid, "fiber_force_N")
        assert D[1] / rigid.cos_alpha == pytest.approx(
            pt.outputs["ce_damping_eq29_Ns_per_m"], rel=RTOL
        )


@pytest.mark.xfail(
    strict=True,
    reason=(
        "elastic tendon: the musculotendon output (1/z_fAT + 1/z_T)⁻¹ combines the fibre's "
        "derivative w.r.t. the fibre length with the tendon's w.r.t. the tendon length; the "
        "linearisation of F_T(ℓ^P) at ω = 1 rad/s is (1/(cos α z_fAT) + 1/z_T)⁻¹, so "
        "cos α (k_mt + i d_mt) misses it by −0.09 to −0.29 % (stiffness) and +0.07 to +0.19 % "
        "(damping) for VEXAT, +0.003 to +0.11 % and −0.007 to −0.015 % for Hill"
    ),
)
@pytest.mark.parametrize("model", ["vexat", "hill"])
def test_elastic_musculotendon_output_is_the_linearised_tendon_force(model):
    for pt in _points(model, "elastic"):
        z_mt = pt.z("musculotendon_stiffness_N_per_m", "musculotendon_damping_Ns_per_m")
        assert_impedance(fd_impedance(pt), pt.cos_alpha * z_mt, what=pt.activation)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "rigid-tendon Hill with fibre damping (β = 0.1, as Herzog & Leonard 2002 run it): the "
        "force has β v̂ but the damping output omits β (reference convention, spec "
        "experiments.md §0), so at 5 N d_mt is short of the linearisation by "
        "f_o β cos²α/(ℓo vmax) = 10.63 N·s/m (−5.98 %)"
    ),
)
def test_rigid_hill_damping_output_with_fibre_damping_is_the_linearisation():
    p = cat_soleus(tendon="rigid", model="hill")
    lp0 = kirsch_operating_point(p)
    pt = make_point("hill", "rigid", p, kirsch_activation(p, lp0, 5.0), lp0, beta=0.1)
    z_mt = pt.z("musculotendon_stiffness_N_per_m", "musculotendon_damping_Ns_per_m")
    assert_impedance(fd_impedance(pt), pt.cos_alpha * z_mt)
