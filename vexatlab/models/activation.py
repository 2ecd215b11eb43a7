"""First-order activation dynamics (Millard et al. 2013; reference
``calcFirstOrderActivationDerivative.m``, spec model.md §3).

* u = clamp(e, a_min, 1) and a_c = clamp(a, a_min, 1), inclusive bounds;
* τ = τ_A (0.5 + 1.5 a) when u ≥ a_c, else τ = τ_D / (0.5 + 1.5 a) -- the reference uses the
  *unclamped* state a here (spec §8 item 20), and so do we;
* ȧ = (u − a_c)/τ, forced to 0 when a_c sits on a bound and ȧ would push it further out.

The model always receives the clamped a_c.

References
----------
Millard, M., Uchida, T., Seth, A., & Delp, S. L. (2013). Flexing computational muscle: modeling
and simulation of musculotendon dynamics. J. Biomech. Eng. 135(2):021005.
"""

from __future__ import annotations

from numba import njit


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
