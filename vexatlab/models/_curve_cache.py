"""A two-entry cache of curve evaluations for the integrator's vector-field calls.

A finite-difference Jacobian perturbs one state at a time, and most curves of a model depend on
only one or two states: their arguments are then bit-for-bit the same as in the unperturbed
evaluation, and the curve (a Bézier inversion, the dominant cost of a model evaluation) need not
be evaluated again. Each curve row keeps its two most recent (argument, value, slope) triples;
the cached numbers are the ones :func:`vexatlab.curves.bezier.curve_eval_pair` returned for the
same argument, so a cached evaluation is identical to a fresh one.

A miss is evaluated by :func:`vexatlab.curves.bezier.pair_from`, the same safeguarded Newton
inversion of x(u) as every other curve evaluation, started from the parameter u of the row's
previous evaluation: along an integration consecutive arguments are close, so Newton needs about
half the iterations of the cold start u = (x − x₀)/width. The converged u (and so the value) then
agrees with a cold evaluation to the Newton tolerance (a few ulp of u) rather than bit for bit;
the model functions called without a cache evaluate cold, exactly as ``curve_eval``.

The cache is a flat float64 array (:func:`new_curve_cache`); an empty array switches caching off.
Its entries are only valid for one curve bank: make a fresh cache per bank.

Allocation-free kernels on the integrator's hot path (here, the models' ``*_cached`` functions,
the vector field and the Rosenbrock stages) are compiled with ``_nrt=False``: with numba's
runtime every array argument and every row view is reference counted with an atomic
increment/decrement pair, and those pairs were half of the time of an integrator step. Such a
kernel must not allocate arrays or return them; the arrays it receives are owned by its caller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vexatlab.curves.bezier import pair_from

#: Slots per curve row: (x, f, f') twice, the index of the most recently used entry, and the
#: segment and Bézier parameter u of the last evaluated argument (the warm start).
STRIDE = 9

# Compile-time constants passed to a compiled function make numba compile one specialisation per
# value (a module-level int is typed ``Literal[int](k)``): every curve row would get its own copy
# of the Bézier inversion, twice. The rows are therefore passed as ``np.int64(row)`` (a runtime
# int64) and "no segment hint" as this numpy scalar, so ``pair_from`` and the miss/cold paths
# are compiled once each. The arithmetic is the same; only the number of compiled copies changes.
_NO_SEGMENT = np.int64(-1)


def curve_bank(curves) -> np.ndarray:
    """Stack the packed rows of ``curves`` (in the model's row order) into one C-contiguous
    float64 bank, the layout every compiled model kernel addresses as ``(bank, row)``."""
    return np.ascontiguousarray(np.stack([c.packed for c in curves]).astype(np.float64))


def new_curve_cache(n_curves: int, n_extra: int = 0) -> np.ndarray:
    """An empty cache for ``n_curves`` rows followed by ``n_extra`` model-specific slots (NaN)."""
    return np.full(STRIDE * n_curves + n_extra, np.nan)


@njit(cache=True, _nrt=False, inline="always")
def cached_pair(bank, row, x, cache):
    """``curve_eval_pair(bank[row], x)`` through the cache (no caching when it is empty).

    A repeated argument returns the stored numbers; a new one is evaluated by
    :func:`_cache_miss`, warm-started from the row's last evaluation. Only this lookup is
    inlined into the model kernels (a hit is a few loads, and a call costs more than that); the
    miss path stays one compiled function, which keeps the kernels' compile time down.
    """
    if cache.shape[0] == 0:
        return _cold_pair(bank, np.int64(row), x)
    j = STRIDE * row
    # NaN (an unused entry) never compares equal, so the first call always evaluates
    if cache[j] == x:
        cache[j + 6] = 0.0
        return cache[j + 1], cache[j + 2]
    if cache[j + 3] == x:
        cache[j + 6] = 1.0
        return cache[j + 4], cache[j + 5]
    return _cache_miss(bank, np.int64(row), x, cache)


@njit(cache=True, _nrt=False)
def _cold_pair(bank, row, x):
    f, d, _, _ = pair_from(bank, row, x, _NO_SEGMENT, math.nan)
    return f, d


@njit(cache=True, _nrt=False)
def _cache_miss(bank, row, x, cache):
    """Evaluate ``bank[row]`` at a new argument x from the row's warm start and store it."""
    j = STRIDE * row
    seg_hint = cache[j + 7]
    f, d, seg, u = pair_from(bank, row, x, int(seg_hint) if seg_hint >= 0.0 else _NO_SEGMENT,
                             cache[j + 8])  # fmt: skip
    cache[j + 7] = seg
    cache[j + 8] = u
    # replace the least recently used entry: the unperturbed argument stays cached while the
    # Jacobian loop cycles through perturbed ones
    k = j if cache[j + 6] == 1.0 else j + 3
    cache[k] = x
    cache[k + 1] = f
    cache[k + 2] = d
    cache[j + 6] = 0.0 if k == j else 1.0
    return f, d


@njit(cache=True)
def row_pair(c, x):
    """``curve_eval_pair(c, x)`` of one packed curve ``c`` (a 1-D row): the same cold
    ``pair_from`` call, through its one compiled (int64 row, int64 hint) specialisation."""
    f, d, _, _ = pair_from(c.reshape((1, c.shape[0])), np.int64(0), x, _NO_SEGMENT, math.nan)
    return f, d


@njit(cache=True, _nrt=False, inline="always")
def cached_value(bank, row, x, cache):
    """``curve_eval(bank[row], x, 0)`` through the cache (the value of :func:`cached_pair`)."""
    f, _ = cached_pair(bank, row, x, cache)
    return f


@njit(cache=True, inline="always")
def curve_value(bank, row, x):
    """``curve_eval(bank[row], x, 0)`` without the row view: the same cold-started arithmetic."""
    f, _, _, _ = pair_from(bank, np.int64(row), x, _NO_SEGMENT, math.nan)
    return f
