"""A two-entry cache of curve evaluations for the integrator's vector-field calls.

A finite-difference Jacobian perturbs one state at a time, and most curves of a model depend on
only one or two states: their arguments are then bit-for-bit the same as in the unperturbed
evaluation, and the curve (a Bézier inversion, the dominant cost of a model evaluation) need not
be evaluated again. Each curve row keeps its two most recent (argument, value, slope) triples;
the cached numbers are the ones :func:`vexatlab.curves.bezier.curve_eval_pair` returned for the
same argument, so a cached evaluation is identical to a fresh one.

A miss is evaluated by :func:`pair_from`, which inverts x(u) by the same safeguarded Newton
iteration as :func:`vexatlab.curves.bezier.curve_eval_pair` but starts it from the parameter u of
the row's previous evaluation: along an integration consecutive arguments are close, so Newton
needs about half the iterations of the cold start u = (x − x₀)/width. The converged u (and so the
value) then agrees with a cold evaluation to the Newton tolerance (a few ulp of u) rather than bit
for bit; the model functions called without a cache are unchanged.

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

from vexatlab.curves.bezier import (
    _EPS,
    _HEADER,
    MAX_SEGMENTS,
    _bernstein4,
    _bernstein5,
    curve_eval,
    curve_eval_pair,
)

#: Slots per curve row: (x, f, f') twice, the index of the most recently used entry, and the
#: segment and Bézier parameter u of the last evaluated argument (the warm start).
STRIDE = 9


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
    :func:`pair_from`, warm-started from the row's last evaluation.
    """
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
    seg_hint = cache[j + 7]
    f, d, seg, u = pair_from(bank, row, x, int(seg_hint) if seg_hint >= 0.0 else -1, cache[j + 8])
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


@njit(cache=True, _nrt=False, inline="always")
def cached_value(bank, row, x, cache):
    """``curve_eval(bank[row], x, 0)`` through the cache (the value of :func:`cached_pair`)."""
    if cache.shape[0] == 0:
        return curve_eval(bank[row], x, 0)
    f, _ = cached_pair(bank, row, x, cache)
    return f


# The functions below repeat the arithmetic of the packed-curve kernels of
# vexatlab.curves.bezier operation for operation (so the numbers are the same), but address a
# curve as (bank, row) instead of taking the row bank[row] as an argument: every such row is a
# new array view, and its reference counting was half the cost of an integrator step.


@njit(cache=True, inline="always")
def _seg_value(bank, row, off, u):
    return _bernstein5(
        bank[row, off],
        bank[row, off + 1],
        bank[row, off + 2],
        bank[row, off + 3],
        bank[row, off + 4],
        bank[row, off + 5],
        u,
    )


@njit(cache=True, inline="always")
def _seg_d1(bank, row, off, u):
    return 5.0 * _bernstein4(
        bank[row, off + 1] - bank[row, off],
        bank[row, off + 2] - bank[row, off + 1],
        bank[row, off + 3] - bank[row, off + 2],
        bank[row, off + 4] - bank[row, off + 3],
        bank[row, off + 5] - bank[row, off + 4],
        u,
    )


@njit(cache=True, inline="always")
def _local_x(bank, row, offx, u):
    x0 = bank[row, offx]
    return _bernstein5(
        0.0,
        bank[row, offx + 1] - x0,
        bank[row, offx + 2] - x0,
        bank[row, offx + 3] - x0,
        bank[row, offx + 4] - x0,
        bank[row, offx + 5] - x0,
        u,
    )


@njit(cache=True, inline="always")
def _find_segment(bank, row, x):
    """Last segment whose [P0.x, P5.x) holds x (``bezier._find_segment``)."""
    nseg = int(bank[row, 0])
    found = 0
    for i in range(nseg):
        off = _HEADER + 6 * i
        a = bank[row, off]
        b = bank[row, off + 5]
        lo = min(a, b)
        hi = max(a, b)
        if (lo <= x < hi) or abs(x - a) < _EPS or abs(x - b) < _EPS:
            found = i
    return found


@njit(cache=True, _nrt=False)
def pair_from(bank, row, x, seg_hint, u_hint):
    """Value and slope of a packed curve at x, with the u solve started from a previous solution.

    Parameters
    ----------
    bank : float64[n_curves, PACKED_SIZE]
        Packed curves (:mod:`vexatlab.curves.bezier` layout).
    row : int
        The curve's row in ``bank``.
    x : float
    seg_hint : int
        Segment of a previous, nearby argument (−1: none).
    u_hint : float
        Its Bézier parameter u (NaN: none).

    Returns
    -------
    (value, slope, segment, u)
        segment is −1 and u NaN on the linear extrapolations outside the curve's domain.
    """
    if x <= bank[row, 1] or x > bank[row, 2]:
        i = 0 if x <= bank[row, 1] else 1
        return (
            bank[row, 3 + i] + bank[row, 5 + i] * (x - bank[row, 1 + i]),
            bank[row, 5 + i],
            -1,
            math.nan,
        )
    seg = -1
    u0 = math.nan
    if seg_hint >= 0 and np.isfinite(u_hint):
        off = _HEADER + 6 * seg_hint
        lo = min(bank[row, off], bank[row, off + 5])
        hi = max(bank[row, off], bank[row, off + 5])
        # strictly inside the hinted segment; arguments at a shared knot take the full search,
        # which decides which segment owns them
        margin = 4.0 * _EPS * max(1.0, abs(lo), abs(hi))
        if lo + margin < x < hi - margin:
            seg = seg_hint
            u0 = u_hint
    if seg < 0:
        seg = _find_segment(bank, row, x)
    offx = _HEADER + 6 * seg
    offy = _HEADER + 6 * MAX_SEGMENTS + 6 * seg
    u = _solve_u_from(bank, row, offx, x, u0)
    value = _seg_value(bank, row, offy, u)
    return value, _seg_d1(bank, row, offy, u) / _seg_d1(bank, row, offx, u), seg, u


@njit(cache=True, inline="always")
def _solve_u_from(bank, row, offx, x, u0):
    """u in [0, 1] with x(u) = x, as ``bezier._solve_u`` but starting from u0 when finite.

    The iteration, the bracket safeguard and the stopping rules are those of ``_solve_u`` (so
    the converged u meets the same tolerance); only the starting point differs.
    """
    x0 = bank[row, offx]
    width = bank[row, offx + 5] - x0
    if width == 0.0:
        return 0.0
    target = x - x0
    if np.isfinite(u0):
        u = min(max(u0, 0.0), 1.0)
    else:
        u = min(max(target / width, 0.0), 1.0)
    lo = 0.0
    hi = 1.0
    increasing = width > 0.0
    tol = 2.0 * _EPS * abs(width)
    for _ in range(100):
        f = _local_x(bank, row, offx, u) - target
        df = _seg_d1(bank, row, offx, u)
        if abs(f) <= tol:
            # one Newton polish step: the derivatives are sensitive to the last bits of u
            if df != 0.0:
                un = u - f / df
                if 0.0 <= un <= 1.0:
                    u = un
            break
        if (f > 0.0) == increasing:
            hi = u
        else:
            lo = u
        un = u - f / df if df != 0.0 else -1.0
        if not (lo < un < hi):
            un = 0.5 * (lo + hi)
        if abs(un - u) <= 1e-17:
            u = un
            break
        u = un
    return u


@njit(cache=True, inline="always")
def curve_value(bank, row, x):
    """``curve_eval(bank[row], x, 0)`` without the row view: the same cold-started arithmetic."""
    f, _, _, _ = pair_from(bank, row, x, -1, math.nan)
    return f
