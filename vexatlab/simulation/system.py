"""The prescribed-path vector field: activation dynamics + a muscle model + time-varying inputs.

State y = [a, muscle states...] (the reference wrapper
``calcPrescribedMusculotendonStateDerivativeWrapper.m``). The inputs are

* the path length ℓ^P(t) and velocity ℓ̇^P(t): two separately given sampled signals, each
  interpolated linearly (``calcOffsetWaveform``; the velocity is *not* the derivative of the
  interpolated length), held constant outside the sample range;
* the excitation u(t): constant, or a step (``calcStepFunction``: magnitude for
  t_on ≤ t ≤ t_off inclusive, else a baseline).

Model kinds: :data:`KIND_VEXAT` and :data:`KIND_HILL` (the tendon type is in the constants).
Everything here is numba-compiled and allocation-free; the integrator calls
:func:`system_eval` with a curve cache and without outputs, and :func:`system_jacobian` for the
analytic ∂f/∂y and ∂f/∂t.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vexatlab.models import hill as _hill
from vexatlab.models import vexat as _vx
from vexatlab.models._curve_cache import STRIDE
from vexatlab.models.activation import activation_derivative
from vexatlab.models.jacobians import hill_jacobian_cached, vexat_jacobian_cached

KIND_VEXAT = 0
KIND_HILL = 1

#: Relative perturbation of a forward difference (√eps), shared by the finite-difference
#: Jacobian and the activation row of :func:`system_jacobian`.
_SQRT_EPS = 1.4901161193847656e-08

EXC_CONSTANT = 0.0
EXC_STEP = 1.0
# excitation vector layout: [kind, magnitude, t_on, t_off, baseline]
EXC_SIZE = 5


@njit(cache=True)
def interp_linear(t, ts, vs):
    """Linear interpolation of samples vs at times ts (increasing), constant outside."""
    n = ts.shape[0]
    if t <= ts[0]:
        return vs[0]
    if t >= ts[n - 1]:
        return vs[n - 1]
    lo = _bracket(t, ts)
    hi = lo + 1
    w = (t - ts[lo]) / (ts[hi] - ts[lo])
    return vs[lo] + w * (vs[hi] - vs[lo])


@njit(cache=True, inline="always")
def _bracket(t, ts):
    """lo with ts[lo] ≤ t < ts[lo + 1] for ts[0] < t < ts[-1] (bisection)."""
    lo = 0
    hi = ts.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if ts[mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def interp_linear_pair(t, ts, vs, ws):
    """:func:`interp_linear` of two sample sets on the same times with one search."""
    n = ts.shape[0]
    if t <= ts[0]:
        return vs[0], ws[0]
    if t >= ts[n - 1]:
        return vs[n - 1], ws[n - 1]
    lo = _bracket(t, ts)
    hi = lo + 1
    w = (t - ts[lo]) / (ts[hi] - ts[lo])
    return vs[lo] + w * (vs[hi] - vs[lo]), ws[lo] + w * (ws[hi] - ws[lo])


@njit(cache=True, inline="always")
def interp_pair_and_slopes(t, ts, vs, ws):
    """:func:`interp_linear_pair` of vs and ws at t together with their slopes on the interval
    that starts at or before t (the one a step from t lies in), from one search; the slopes are
    0 outside the sample range, where the inputs are held constant."""
    n = ts.shape[0]
    if t < ts[0] or t >= ts[n - 1]:
        v, w = interp_linear_pair(t, ts, vs, ws)
        return v, w, 0.0, 0.0
    lo = _bracket(t, ts)
    hi = lo + 1
    dt = ts[hi] - ts[lo]
    r = (t - ts[lo]) / dt
    dv = vs[hi] - vs[lo]
    dw = ws[hi] - ws[lo]
    # the same arithmetic as interp_linear_pair (t == ts[0] lands here with r = 0)
    return vs[lo] + r * dv, ws[lo] + r * dw, dv / dt, dw / dt


@njit(cache=True, inline="always")
def excitation_at(t, ex):
    """Excitation u(t) from the encoded excitation vector."""
    if ex[0] == EXC_STEP:
        if ex[2] <= t <= ex[3]:
            return ex[1]
        return ex[4]
    return ex[1]


@njit(cache=True, inline="always")
def activation_constants(kind, c):
    if kind == KIND_VEXAT:
        return c[_vx.C_TAUA], c[_vx.C_TAUD], c[_vx.C_AMIN]
    return c[_hill.H_TAUA], c[_hill.H_TAUD], c[_hill.H_AMIN]


#: Size of a curve cache that serves every model kind (see :func:`system_eval`).
CACHE_SIZE = max(STRIDE * _vx.N_CURVES, _hill.CACHE_SIZE)


@njit(cache=True)
def system_rhs(kind, t, y, c, bank, tin, lpv, dlpv, ex, dy, out):
    """dy/dt of the prescribed-path system at time t; model outputs go to ``out``."""
    return system_eval(kind, t, y, c, bank, tin, lpv, dlpv, ex, dy, out, np.empty(0), True)


@njit(cache=True, _nrt=False)
def system_eval(kind, t, y, c, bank, tin, lpv, dlpv, ex, dy, out, cache, want_outputs):
    """:func:`system_rhs` with a curve cache and optional outputs (the integrator's path).

    ``cache`` is a NaN-filled float64 array of :data:`CACHE_SIZE` slots kept for one curve bank
    (or empty: no caching); ``want_outputs`` False skips the model outputs.

    Returns (clamped activation, excitation, ℓ^P, ℓ̇^P) at t.
    """
    lp, dlp = interp_linear_pair(t, tin, lpv, dlpv)
    u = excitation_at(t, ex)
    tau_a, tau_d, amin = activation_constants(kind, c)
    dadt, ac = activation_derivative(u, y[0], tau_a, tau_d, amin)
    dy[0] = dadt
    # the models take the whole state with an offset: slicing y[1:] would create array views
    if kind == KIND_VEXAT:
        _vx.vexat_evaluate_cached(y, ac, lp, dlp, c, bank, dy, out, cache, want_outputs, 1)
    else:
        if y.shape[0] > 1:
            _hill.hill_evaluate_cached(y, ac, lp, dlp, c, bank, dy, out, cache, want_outputs, 1)
        elif want_outputs:
            # rigid-tendon Hill: stateless, so the derivative is the activation's alone and the
            # model only runs for its outputs; evaluate into scratch slots of out
            _hill.hill_evaluate_cached(y, ac, lp, dlp, c, bank, dy, out, cache, want_outputs, 0)
            dy[0] = dadt
    return ac, u, lp, dlp


@njit(cache=True, _nrt=False)
def system_jacobian(kind, t, y, c, bank, tin, lpv, dlpv, ex, J, ft, dfda, dfdlp, dfddlp, cache):
    """Analytic ∂f/∂y (into J) and ∂f/∂t (into ft) of :func:`system_eval` at (t, y).

    The muscle rows come from the model's analytic Jacobian
    (:mod:`vexatlab.models.jacobians`), chained through the activation clamp (∂a_c/∂a = 1 on
    [a_min, 1), else 0, the side a forward difference sees) and through the interpolated inputs
    (∂f/∂t = ∂f/∂ℓ^P · dℓ^P/dt + ∂f/∂ℓ̇^P · dℓ̇^P/dt with the slopes of the sample interval
    that starts at or before t, the one a forward difference sees; with output="step" and
    inputs sampled on the output grid that is the interval the whole step lies in. The
    excitation is piecewise constant and no step straddles a breakpoint, so ∂u/∂t = 0).
    The activation row ȧ(a) is a one-dimensional function with branch switches, so it gets the
    same forward difference as the finite-difference Jacobian (a scalar evaluation, not a
    model call).

    ``dfda``, ``dfdlp``, ``dfddlp`` are float64[n] scratch arrays. Returns False where the
    model has no analytic Jacobian at this point (the caller uses finite differences).
    """
    n = y.shape[0]
    u = excitation_at(t, ex)
    tau_a, tau_d, amin = activation_constants(kind, c)
    a = y[0]
    dadt, ac = activation_derivative(u, a, tau_a, tau_d, amin)
    delta = _SQRT_EPS * max(abs(a), 1e-5)
    dadt_p, _ = activation_derivative(u, a + delta, tau_a, tau_d, amin)
    if n == 1:
        # activation is the only state (rigid-tendon Hill): ȧ depends on a and u alone
        J[0, 0] = (dadt_p - dadt) / delta
        ft[0] = 0.0
        return True
    lp, dlp, slp, sdlp = interp_pair_and_slopes(t, tin, lpv, dlpv)
    if kind == KIND_VEXAT:
        ok = vexat_jacobian_cached(y, ac, lp, dlp, c, bank, cache, 1, J, dfda, dfdlp, dfddlp)
    else:
        ok = hill_jacobian_cached(y, ac, lp, dlp, c, bank, cache, 1, J, dfda, dfdlp, dfddlp)
    if not ok:
        return False
    J[0, 0] = (dadt_p - dadt) / delta
    ft[0] = 0.0
    dac = 1.0 if amin <= a < 1.0 else 0.0
    for j in range(1, n):
        J[0, j] = 0.0
    for i in range(1, n):
        J[i, 0] = dfda[i] * dac
        ft[i] = dfdlp[i] * slp + dfddlp[i] * sdlp
    return True
