"""Muscle models: VEXAT (Millard, Franklin & Herzog 2023) and the Millard 2012 damped-equilibrium
Hill model, each with an elastic or a rigid tendon, first-order activation dynamics and the
Appendix C initialisation.

Every model is a parameter set plus pure (numba-compiled, allocation-free) functions of the state,
the activation and the path inputs; the simulator (:mod:`vexatlab.simulate`) knows nothing of
their insides.
"""

from __future__ import annotations

from vexatlab.models._numba_cache import invalidate_stale_caches

# before any compiled model or simulator function is loaded from numba's on-disk cache
invalidate_stale_caches()


class ModelError(ValueError):
    """A model cannot be evaluated or initialised as asked (no equilibrium, integrator failure,
    a state outside the model's domain)."""


__all__ = ["ModelError"]
