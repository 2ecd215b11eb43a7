"""A two-entry cache of curve evaluations for the integrator's vector-field calls.

A finite-difference Jacobian perturbs one state at a time, and most curves of a model depend on
only one or two states: their arguments are then bit-for-bit the same as in the unperturbed
evaluation, and the curve (a Bézier inversion, the dominant cost of a model evaluation) need not
be evaluated again. Each curve row keeps its two most recent (argument, value, slope) triples;
the cached numbers are the ones :func:`vexatlab.curves.bezier.curve_eval_pair` returned for the
same argument, so a cached evaluation is identical to a fresh one.

The cache is a flat float64 array (:func:`new_curve_cache`); an empty array switches caching off.
Its entries are only valid for one curve bank: make a fresh cache per bank.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vexatlab.curves.bezier import curve_eval, curve_eval_pair

#: Slots per curve row: (x, f, f') twice and the index of the most recently used entry.
STRIDE = 7


def new_curve_cache(n_curves: int, n_extra: int = 0) -> np.ndarray:
    """An empty cache for ``n_curves`` rows followed by ``n_extra`` model-specific slots (NaN)."""
    return np.full(STRIDE * n_curves + n_extra, np.nan)


@njit(cache=True)
def cached_pair(bank, row, x, cache):
    """``curve_eval_pair(bank[row], x)`` through the cache (no caching when it is empty)."""
    if cache.shape[0] == 0:
        return curve_eval_pair(bank[row], x)
    j = STRIDE * row
    # NaN (an unused entry) never compares equal, so the first call always evaluates
    if cache[j] == x:
        cache[j + 6] = 0.0
        return cache[j + 1], cache[j + 2]
    if cache[j + 3] == x:
        cache[j + 6] = 1.0
        return cache[j + 4], cache[j + 5]
    f, d = curve_eval_pair(bank[row], x)
    # replace the least recently used entry: the unperturbed argument stays cached while the
    # Jacobian loop cycles through perturbed ones
    k = j if cache[j + 6] == 1.0 else j + 3
    cache[k] = x
    cache[k + 1] = f
    cache[k + 2] = d
    cache[j + 6] = 0.0 if k == j else 1.0
    return f, d


@njit(cache=True)
def cached_value(bank, row, x, cache):
    """``curve_eval(bank[row], x, 0)`` through the cache (the value of :func:`cached_pair`)."""
    if cache.shape[0] == 0:
        return curve_eval(bank[row], x, 0)
    f, _ = cached_pair(bank, row, x, cache)
    return f
