"""Activation dynamics: the first-order rule (Millard et al. 2013; reference
``calcFirstOrderActivationDerivative.m``, spec model.md §3) and OpenSim's De Groote rule.

* u = clamp(e, a_min, 1) and a_c = clamp(a, a_min, 1), inclusive bounds;
* τ = τ_A (0.5 + 1.5 a) when u ≥ a_c, else τ = τ_D / (0.5 + 1.5 a) -- the reference uses the
  *unclamped* state a here (spec §8 item 20), and so do we;
* ȧ = (u − a_c)/τ, forced to 0 when a_c sits on a bound and ȧ would push it further out.

The model always receives the clamped a_c.

:func:`degroote2016_activation_derivative` is OpenSim's ``DeGrooteFregly2016Muscle`` rule
(``DeGrooteFregly2016Muscle.cpp``, ``computeStateVariableDerivatives``; De Groote et al. 2016,
Eqs 1-2): f = ½ tanh(b (u − a)), z = 0.5 + 1.5 a,
ȧ = [(f + ½)/(τ_A z) + (½ − f) z/τ_D] (u − a), b the ``activation_dynamics_smoothing``
(OpenSim's default 0.1, so both time constants act at once), with the same clamps to
[a_min, 1] as the first-order rule (OpenSim has no floor; inside [a_min, 1] the two agree).

References
----------
De Groote, F., Kinney, A. L., Rao, A. V., & Fregly, B. J. (2016). Evaluation of direct
collocation optimal control problem formulations for solving the muscle redundancy problem.
Ann. Biomed. Eng. 44(10):2922-2936.
Millard, M., Uchida, T., Seth, A., & Delp, S. L. (2013). Flexing computational muscle: modeling
and simulation of musculotendon dynamics. J. Biomech. Eng. 135(2):021005.
"""

from __future__ import annotations

import math

from numba import njit

#: ``ActivationConstants.rule`` values (the compiled dispatch in :func:`activation_rate`).
ACTIVATION_FIRST_ORDER = 0
ACTIVATION_DEGROOTE2016 = 1


@njit(cache=True)
def clamp_activation(a, a_min):
    """a clamped to [a_min, 1]."""
    if a < a_min:
        return a_min
    if a > 1.0:
        return 1.0
    return a


@njit(cache=True)
def activation_derivative(excitation, activation, tau_act_s, tau_deact_s, a_min):
    """Return (da/dt [1/s], clamped activation a_c) for excitation e and activation state a."""
    u = clamp_activation(excitation, a_min)
    ac = clamp_activation(activation, a_min)
    # the reference evaluates the time-constant scaling with the unclamped state (quirk kept)
    if u >= ac:
        tau = tau_act_s * (0.5 + 1.5 * activation)
    else:
        tau = tau_deact_s / (0.5 + 1.5 * activation)
    dadt = (u - ac) / tau
    if ac <= a_min and dadt < 0.0:
        dadt = 0.0
    if ac >= 1.0 and dadt > 0.0:
        dadt = 0.0
    return dadt, ac


@njit(cache=True)
def degroote2016_activation_derivative(excitation, activation, tau_act_s, tau_deact_s, a_min,
                                       smoothing):  # fmt: skip
    """Return (da/dt [1/s], clamped activation a_c): OpenSim's De Groote rule (module doc)."""
    u = clamp_activation(excitation, a_min)
    ac = clamp_activation(activation, a_min)
    f = 0.5 * math.tanh(smoothing * (u - activation))
    z = 0.5 + 1.5 * activation
    dadt = ((f + 0.5) / (tau_act_s * z) + (0.5 - f) * z / tau_deact_s) * (u - activation)
    if ac <= a_min and dadt < 0.0:
        dadt = 0.0
    if ac >= 1.0 and dadt > 0.0:
        dadt = 0.0
    return dadt, ac


@njit(cache=True)
def activation_rate(rule, smoothing, excitation, activation, tau_act_s, tau_deact_s, a_min):
    """(da/dt, a_c) of the rule ``rule`` (:data:`ACTIVATION_FIRST_ORDER` or
    :data:`ACTIVATION_DEGROOTE2016`, whose tanh steepness is ``smoothing``)."""
    if rule == ACTIVATION_DEGROOTE2016:
        return degroote2016_activation_derivative(excitation, activation, tau_act_s,
                                                  tau_deact_s, a_min, smoothing)  # fmt: skip
    return activation_derivative(excitation, activation, tau_act_s, tau_deact_s, a_min)
