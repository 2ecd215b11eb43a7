"""The prescribed-path vector field: activation dynamics + a muscle model + time-varying inputs.

State y = [a, muscle states...] (the reference wrapper
``calcPrescribedMusculotendonStateDerivativeWrapper.m``). The inputs are

* the path length ℓ^P(t) and velocity ℓ̇^P(t): two separately given sampled signals, each
  interpolated linearly (``calcOffsetWaveform``; the velocity is *not* the derivative of the
  interpolated length), held constant outside the sample range;
* the excitation u(t): constant, or a step (``calcStepFunction``: magnitude for
  t_on ≤ t ≤ t_off inclusive, else a baseline).

The model is any registered one (:mod:`vexatlab.models.registry`): the vector field calls it
through the registry's compiled dispatch and knows nothing of its insides. A model with
activation dynamics gets y[0] = a and its own states from y[1]; one without gets the clamped
excitation as its activation argument and its states from y[0].

Everything here is numba-compiled and allocation-free; the integrator calls :func:`system_eval`
with a curve cache and without outputs, and :func:`system_jacobian` for the analytic ∂f/∂y and
∂f/∂t. Everything a trial needs travels in one :class:`Problem`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from vexatlab.models.activation import activation_rate
from vexatlab.models.registry import CACHE_SIZE as _CACHE_SIZE
from vexatlab.models.registry import model_evaluate, model_jacobian


class Problem(NamedTuple):
    """One prescribed-path trial as the compiled code sees it (numba passes it as a struct).

    Attributes
    ----------
    kind : int
        The model's dispatch number (:func:`vexatlab.models.registry.kind`).
    offset : int
        Index of the first model state in y: 1 with activation dynamics (y[0] = a), else 0.
    tau_act_s, tau_deact_s, min_activation : float
        Activation dynamics (unused when ``offset`` is 0; the excitation is then clamped to
        [min_activation, 1] = [0, 1]).
    constants, curves : numpy.ndarray
        The model's packed constants and curve bank (:meth:`vexatlab.models.contract.Model.pack`).
    input_time_s, path_length_m, path_velocity_m_per_s : numpy.ndarray
        Sampled inputs, each interpolated linearly (held constant outside the samples).
    excitation : numpy.ndarray
        The encoded excitation, float64[EXC_SIZE]: [EXC_CONSTANT, u, 0, 0, 0] or
        [EXC_STEP, magnitude, t_on, t_off, baseline].
    breaks_s : numpy.ndarray
        Times inside the trial at which a step must end (excitation discontinuities).
    n_outputs : int
        Number of model outputs (size of the output scratch buffer).
    activation_rule, activation_smoothing : int, float
        Which activation dynamics (:func:`vexatlab.models.activation.activation_rate`; 0 the
        first-order rule) and the De Groote rule's tanh steepness.
    evaluate_address, jacobian_address : int
        A model from outside the package (kind
        :data:`~vexatlab.models.registry.KIND_PLUGIN`): the addresses of its compiled
        callbacks (:mod:`vexatlab.models.plugins`); 0 for a built-in model.
    cache_size : int
        Slots of the per-trial curve cache (:func:`vexatlab.models.registry.cache_size`;
        default: the models registered when this module was imported).
    """

    kind: int
    offset: int
    tau_act_s: float
    tau_deact_s: float
    min_activation: float
    constants: np.ndarray
    curves: np.ndarray
    input_time_s: np.ndarray
    path_length_m: np.ndarray
    path_velocity_m_per_s: np.ndarray
    excitation: np.ndarray
    breaks_s: np.ndarray
    n_outputs: int
    activation_rule: int = 0
    activation_smoothing: float = 0.0
    evaluate_address: int = 0
    jacobian_address: int = 0
    cache_size: int = _CACHE_SIZE


#: Relative perturbation of a forward difference (√eps), shared by the finite-difference
#: Jacobian and the activation row of :func:`system_jacobian`.
_SQRT_EPS = 1.4901161193847656e-08

#: ``want_outputs`` of :func:`system_eval` as runtime booleans: a literal True/False argument
#: would make numba compile the vector field, the dispatch and every model twice (one
#: specialisation per value); the flag is an ordinary branch instead.
OUTPUTS = np.bool_(True)
NO_OUTPUTS = np.bool_(False)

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


@njit(cache=True)
def system_rhs(p, t, y, dy, out):
    """dy/dt of the prescribed-path system ``p`` at time t; model outputs go to ``out``."""
    return system_eval(p, t, y, dy, out, np.empty(0), OUTPUTS)


@njit(cache=True, _nrt=False)
def system_eval(p, t, y, dy, out, cache, want_outputs):
    """:func:`system_rhs` with a curve cache and optional outputs (the integrator's path).

    ``cache`` is a NaN-filled float64 array of :data:`CACHE_SIZE` slots kept for one curve bank
    (or empty: no caching); ``want_outputs`` False skips the model outputs. A model without
    states is not called when its outputs are not wanted (its derivative is empty). A kind
    no dispatch branch serves (which :func:`vexatlab.models.registry.dispatch` refuses before
    any step) writes NaN into the model's derivative and outputs, so the integrator stops
    with "not finite" instead of integrating a derivative nobody wrote.

    Returns (activation seen by the model, excitation, ℓ^P, ℓ̇^P) at t.
    """
    lp, dlp = interp_linear_pair(t, p.input_time_s, p.path_length_m, p.path_velocity_m_per_s)
    u = excitation_at(t, p.excitation)
    off = p.offset
    if off == 1:
        dadt, ac = activation_rate(p.activation_rule, p.activation_smoothing, u, y[0],
                                   p.tau_act_s, p.tau_deact_s, p.min_activation)  # fmt: skip
        dy[0] = dadt
    else:
        ac = min(max(u, 0.0), 1.0)
    # the models take the whole state with an offset: slicing y[off:] would create array views
    if want_outputs or y.shape[0] > off:
        done = model_evaluate(p.kind, p.evaluate_address, y, ac, lp, dlp, p.constants, p.curves,
                              dy, out, cache, want_outputs, off)  # fmt: skip
        if not done:
            for i in range(off, y.shape[0]):
                dy[i] = np.nan
            if want_outputs:
                for j in range(out.shape[0]):
                    out[j] = np.nan
    return ac, u, lp, dlp


@njit(cache=True, _nrt=False)
def system_jacobian(p, t, y, J, ft, dfda, dfdlp, dfddlp, cache):
    """Analytic ∂f/∂y (into J) and ∂f/∂t (into ft) of :func:`system_eval` at (t, y).

    The model rows come from the model's analytic Jacobian (the registry's
    :func:`~vexatlab.models.registry.model_jacobian`), chained through the activation clamp
    (∂a_c/∂a = 1 on [a_min, 1), else 0, the side a forward difference sees) and through the
    interpolated inputs (∂f/∂t = ∂f/∂ℓ^P · dℓ^P/dt + ∂f/∂ℓ̇^P · dℓ̇^P/dt with the slopes of the
    sample interval that starts at or before t, the one a forward difference sees; with
    output="step" and inputs sampled on the output grid that is the interval the whole step
    lies in. The excitation is piecewise constant and no step straddles a breakpoint, so
    ∂u/∂t = 0). The activation row ȧ(a) is a one-dimensional function with branch switches, so
    it gets the same forward difference as the finite-difference Jacobian (a scalar
    evaluation, not a model call).

    ``dfda``, ``dfdlp``, ``dfddlp`` are float64[n] scratch arrays. Returns False where the
    model has no analytic Jacobian at this point (the caller uses finite differences).
    """
    n = y.shape[0]
    off = p.offset
    dac = 0.0
    dadt = 0.0
    dadt_p = 0.0
    delta = 1.0
    if off == 1:
        u = excitation_at(t, p.excitation)
        a = y[0]
        dadt, ac = activation_rate(p.activation_rule, p.activation_smoothing, u, a,
                                   p.tau_act_s, p.tau_deact_s, p.min_activation)  # fmt: skip
        delta = _SQRT_EPS * max(abs(a), 1e-5)
        dadt_p, _ = activation_rate(p.activation_rule, p.activation_smoothing, u, a + delta,
                                    p.tau_act_s, p.tau_deact_s, p.min_activation)  # fmt: skip
        if n == 1:
            # the activation is the only state: ȧ depends on a and u alone
            J[0, 0] = (dadt_p - dadt) / delta
            ft[0] = 0.0
            return True
        dac = 1.0 if p.min_activation <= a < 1.0 else 0.0
    else:
        ac = min(max(excitation_at(t, p.excitation), 0.0), 1.0)
        if n == 0:
            return True
    lp, dlp, slp, sdlp = interp_pair_and_slopes(
        t, p.input_time_s, p.path_length_m, p.path_velocity_m_per_s
    )
    ok = model_jacobian(p.kind, p.jacobian_address, y, ac, lp, dlp, p.constants, p.curves,
                        cache, off, J, dfda, dfdlp, dfddlp)  # fmt: skip
    if not ok:
        return False
    if off == 1:
        J[0, 0] = (dadt_p - dadt) / delta
        ft[0] = 0.0
        for j in range(1, n):
            J[0, j] = 0.0
    for i in range(off, n):
        if off == 1:
            J[i, 0] = dfda[i] * dac
        ft[i] = dfdlp[i] * slp + dfddlp[i] * sdlp
    return True
