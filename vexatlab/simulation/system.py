"""The prescribed-path vector field: activation dynamics + a muscle model + time-varying inputs.

State y = [a, muscle states...] (the reference wrapper
``calcPrescribedMusculotendonStateDerivativeWrapper.m``). The inputs are

* the path length ℓ^P(t) and velocity ℓ̇^P(t): two separately given sampled signals, each
  interpolated linearly (``calcOffsetWaveform``; the velocity is *not* the derivative of the
  interpolated length), held constant outside the sample range;
* the excitation u(t): constant, or a step (``calcStepFunction``: magnitude for
  t_on ≤ t ≤ t_off inclusive, else a baseline).

Model kinds: :data:`KIND_VEXAT` and :data:`KIND_HILL` (the tendon type is in the constants).
Everything here is numba-compiled and allocation-free.
"""

from __future__ import annotations

from numba import njit

from vexatlab.models import hill as _hill
from vexatlab.models import vexat as _vx
from vexatlab.models.activation import activation_derivative

KIND_VEXAT = 0
KIND_HILL = 1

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
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if ts[mid] <= t:
            lo = mid
        else:
            hi = mid
    w = (t - ts[lo]) / (ts[hi] - ts[lo])
    return vs[lo] + w * (vs[hi] - vs[lo])


@njit(cache=True)
def excitation_at(t, ex):
    """Excitation u(t) from the encoded excitation vector."""
    if ex[0] == EXC_STEP:
        if ex[2] <= t <= ex[3]:
            return ex[1]
        return ex[4]
    return ex[1]


@njit(cache=True)
def activation_constants(kind, c):
    if kind == KIND_VEXAT:
        return c[_vx.C_TAUA], c[_vx.C_TAUD], c[_vx.C_AMIN]
    return c[_hill.H_TAUA], c[_hill.H_TAUD], c[_hill.H_AMIN]


@njit(cache=True)
def system_rhs(kind, t, y, c, bank, tin, lpv, dlpv, ex, dy, out):
    """dy/dt of the prescribed-path system at time t; model outputs go to ``out``."""
    lp = interp_linear(t, tin, lpv)
    dlp = interp_linear(t, tin, dlpv)
    u = excitation_at(t, ex)
    tau_a, tau_d, amin = activation_constants(kind, c)
    dadt, ac = activation_derivative(u, y[0], tau_a, tau_d, amin)
    dy[0] = dadt
    if kind == KIND_VEXAT:
        _vx.vexat_evaluate(y[1:], ac, lp, dlp, c, bank, dy[1:], out)
    else:
        if y.shape[0] > 1:
            _hill.hill_evaluate(y[1:], ac, lp, dlp, c, bank, dy[1:], out)
        else:
            # rigid-tendon Hill: stateless; evaluate into scratch slots of out
            _hill.hill_evaluate(y, ac, lp, dlp, c, bank, dy, out)
            dy[0] = dadt
    return ac, u, lp, dlp
