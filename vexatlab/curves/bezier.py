"""Quintic Bézier "corner" curves: construction and evaluation.

The reference implementation (Millard 2023, ``curves/BezierCurveLibrary``) represents every
muscle curve as a chain of 2-D quintic Bézier segments that share their end knots, are C2 at
every knot, and are extrapolated linearly outside the end knots. This module holds:

* :func:`corner_control_points` -- the six control points of one segment from its end points,
  end slopes and a curviness ``c`` in [0, 1] (spec model.md §4.1).
* a packed ``float64`` layout of a curve that compiled (numba) code can evaluate without
  allocation (:data:`MAX_SEGMENTS`, :func:`pack`, :func:`curve_eval`), and
* :class:`BezierCurve`, the user-facing object (``c(x)``, ``c(x, der=1)``, control points).

Evaluation solves x(u) = x on the segment by a *deterministic* safeguarded Newton/bisection
iteration (the reference adds a random kick when Newton leaves [0, 1]; we bisect instead), then
evaluates y(u) and the chain-rule derivatives dy/dx and d²y/dx².

References
----------
Millard, M., Franklin, D. W., & Herzog, W. (2023). A three filament mechanistic model of
musculotendon force and impedance. eLife 12:RP88344, Appendix B.
Millard, M., Uchida, T., Seth, A., & Delp, S. L. (2013). Flexing computational muscle:
modeling and simulation of musculotendon dynamics. J. Biomech. Eng. 135(2):021005.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

#: Largest number of segments a packed curve may have (the active force-length curve has 5,
#: the WLC titin curves 2).
MAX_SEGMENTS = 5
_HEADER = 7  # n_segments, x_end[0], x_end[1], y_end[0], y_end[1], dydx_end[0], dydx_end[1]
#: Length of one packed curve row.
PACKED_SIZE = _HEADER + 12 * MAX_SEGMENTS

_EPS = float(np.finfo(float).eps)
_SQRT_EPS = math.sqrt(_EPS)


def curviness_to_c(curviness: float) -> float:
    """Map the reference's user curviness k in [0, 1] to the corner parameter c = 0.1 + 0.8 k."""
    return 0.1 + 0.8 * curviness


def corner_control_points(
    x0: float, y0: float, dydx0: float, x1: float, y1: float, dydx1: float, c: float
) -> np.ndarray:
    """Control points of one quintic Bézier corner segment (reference construction).

    Parameters
    ----------
    x0, y0, dydx0 : float
        Start knot and the slope there.
    x1, y1, dydx1 : float
        End knot and the slope there.
    c : float
        Corner parameter in [0, 1] (0: straight to the tangent intersection's chord, 1: sharp
        corner). Note this is the *scaled* value; use :func:`curviness_to_c` for a raw curviness.

    Returns
    -------
    numpy.ndarray, shape (6, 2)
        Control points P0..P5 as rows of (x, y). P0 = (x0, y0), P5 = (x1, y1); P1, P2 lie on the
        start tangent and P3, P4 on the end tangent, which makes the curve C2 with zero second
        derivative at both knots (curvatures are always 0 in the reference).
    """
    if not 0.0 <= c <= 1.0:
        raise ValueError(f"corner parameter c = {c!r} is outside the allowed range [0, 1]")
    if abs(dydx0 - dydx1) > _SQRT_EPS:
        xc = (y1 - y0 - x1 * dydx1 + x0 * dydx0) / (dydx0 - dydx1)
        yc1 = (xc - x1) * dydx1 + y1
        yc2 = yc1
    else:
        xc = 0.5 * (x0 + x1)
        yc1 = y0 + (xc - x0) * dydx0
        yc2 = y1 + (xc - x1) * dydx1
    p = np.empty((6, 2))
    p[0] = (x0, y0)
    p[5] = (x1, y1)
    p[1] = (x0 + c * (xc - x0), y0 + c * (yc1 - y0))
    p[4] = (x1 + c * (xc - x1), y1 + c * (yc2 - y1))
    p2x = p[1, 0] + 0.5 * (xc - p[1, 0])
    p[2] = (p2x, p[1, 1] + dydx0 * (p2x - p[1, 0]))
    p3x = p[4, 0] + 0.5 * (xc - p[4, 0])
    p[3] = (p3x, p[4, 1] + dydx1 * (p3x - p[4, 0]))
    return p


# --------------------------------------------------------------------------------------------
# Compiled kernels. A packed curve is a 1-D float64 array of length PACKED_SIZE:
#   [n_seg, xe0, xe1, ye0, ye1, de0, de1, x(seg0,P0..P5), ..., y(seg0,P0..P5), ...]
# with the x block at offset _HEADER and the y block at _HEADER + 6 * MAX_SEGMENTS.
# --------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _bernstein5(p0, p1, p2, p3, p4, p5, u):
    v = 1.0 - u
    u2 = u * u
    v2 = v * v
    return (
        v2 * v2 * v * p0
        + 5.0 * u * v2 * v2 * p1
        + 10.0 * u2 * v2 * v * p2
        + 10.0 * u2 * u * v2 * p3
        + 5.0 * u2 * u2 * v * p4
        + u2 * u2 * u * p5
    )


@njit(cache=True, inline="always")
def _bernstein4(p0, p1, p2, p3, p4, u):
    v = 1.0 - u
    return (
        v**4 * p0 + 4.0 * u * v**3 * p1 + 6.0 * u * u * v * v * p2 + 4.0 * u**3 * v * p3 + u**4 * p4
    )


@njit(cache=True, inline="always")
def _bernstein3(p0, p1, p2, p3, u):
    v = 1.0 - u
    return v**3 * p0 + 3.0 * u * v * v * p1 + 3.0 * u * u * v * p2 + u**3 * p3


# The kernels address a curve as (bank, row) -- row ``row`` of a 2-D bank of packed curves, the
# layout of the models' compiled code -- rather than taking the packed row as a 1-D argument:
# every such row would be a new array view, whose reference counting costs more than the
# arithmetic on an integrator's hot path. The 1-D API below (curve_eval, curve_eval_pair)
# views a single packed curve as a one-row bank.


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
def _seg_d2(bank, row, off, u):
    return 20.0 * _bernstein3(
        bank[row, off + 2] - 2.0 * bank[row, off + 1] + bank[row, off],
        bank[row, off + 3] - 2.0 * bank[row, off + 2] + bank[row, off + 1],
        bank[row, off + 4] - 2.0 * bank[row, off + 3] + bank[row, off + 2],
        bank[row, off + 5] - 2.0 * bank[row, off + 4] + bank[row, off + 3],
        u,
    )


@njit(cache=True, inline="always")
def _find_segment(bank, row, x):
    """Last segment whose [P0.x, P5.x) holds x (right-hand segment wins at a shared knot)."""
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


@njit(cache=True, inline="always")
def _local_x(bank, row, offx, u):
    """x(u) − P0.x, evaluated on control points shifted to the segment's own origin.

    Working relative to P0.x keeps the rounding error proportional to the segment width rather
    than to |x| (x(u) of a tendon segment over [1, 1.035] would otherwise lose ~5 digits of u).
    """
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
def _solve_u(bank, row, offx, x, u0):
    """u in [0, 1] with x(u) = x: Newton safeguarded by bisection (x(u) is monotone).

    Starts from u0 when it is finite (a nearby earlier solution, the warm start of
    :mod:`vexatlab.models._curve_cache`), else from the linear guess (x − x₀)/width.
    Deterministic: a Newton step that leaves the current bracket is replaced by bisection
    (the reference adds a random kick instead).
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
        # keep the bracket [lo, hi] around the root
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


@njit(cache=True, _nrt=False)
def pair_from(bank, row, x, seg_hint, u_hint):
    """Value and slope of the packed curve ``bank[row]`` at x, optionally warm-started.

    Parameters
    ----------
    bank : float64[n_curves, PACKED_SIZE]
        Packed curves (:func:`pack` layout), one per row.
    row : int
    x : float
    seg_hint : int
        Segment of a previous, nearby argument (−1: none -- a cold evaluation).
    u_hint : float
        Its Bézier parameter u (NaN: none).

    Returns
    -------
    (value, slope, segment, u)
        segment is −1 and u NaN on the linear extrapolations outside the curve's domain. A
        warm start converges to the same tolerance as a cold one (a few ulp of u apart).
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
    u = _solve_u(bank, row, offx, x, u0)
    value = _seg_value(bank, row, offy, u)
    return value, _seg_d1(bank, row, offy, u) / _seg_d1(bank, row, offx, u), seg, u


@njit(cache=True)
def row_eval(bank, row, x, der):
    """:func:`curve_eval` of the packed curve ``bank[row]`` (no row view)."""
    if x <= bank[row, 1] or x > bank[row, 2]:
        i = 0 if x <= bank[row, 1] else 1
        if der == 0:
            return bank[row, 3 + i] + bank[row, 5 + i] * (x - bank[row, 1 + i])
        if der == 1:
            return bank[row, 5 + i]
        return 0.0
    seg = _find_segment(bank, row, x)
    offx = _HEADER + 6 * seg
    offy = _HEADER + 6 * MAX_SEGMENTS + 6 * seg
    u = _solve_u(bank, row, offx, x, math.nan)
    if der == 0:
        return _seg_value(bank, row, offy, u)
    dx = _seg_d1(bank, row, offx, u)
    dy = _seg_d1(bank, row, offy, u)
    if der == 1:
        return dy / dx
    ddx = _seg_d2(bank, row, offx, u)
    ddy = _seg_d2(bank, row, offy, u)
    return (ddy / dx - dy * ddx / (dx * dx)) / dx


@njit(cache=True)
def curve_eval(c, x, der):
    """Evaluate a packed curve: value (der=0), dy/dx (1) or d²y/dx² (2) at a scalar x."""
    return row_eval(c.reshape((1, c.shape[0])), 0, x, der)


@njit(cache=True)
def curve_eval_pair(c, x):
    """Value and slope of a packed curve at x in one segment search and one u solve."""
    f, d, _, _ = pair_from(c.reshape((1, c.shape[0])), 0, x, -1, math.nan)
    return f, d


@njit(cache=True)
def curve_eval_array(c, xs, der):
    """Compiled loop of :func:`curve_eval` over a 1-D array."""
    out = np.empty(xs.shape[0])
    for k in range(xs.shape[0]):
        out[k] = curve_eval(c, xs[k], der)
    return out


def pack(control_points: np.ndarray, x_end, y_end, dydx_end) -> np.ndarray:
    """Pack control points (n_seg, 6, 2) and end data into one :data:`PACKED_SIZE` row."""
    nseg = control_points.shape[0]
    row = np.zeros(PACKED_SIZE)
    row[0] = nseg
    row[1:3] = x_end
    row[3:5] = y_end
    row[5:7] = dydx_end
    row[_HEADER : _HEADER + 6 * nseg] = control_points[:, :, 0].ravel()
    oy = _HEADER + 6 * MAX_SEGMENTS
    row[oy : oy + 6 * nseg] = control_points[:, :, 1].ravel()
    return row


# --------------------------------------------------------------------------------------------
# Pure-numpy vectorised evaluation (an independent implementation used for plotting, analysis
# and as a cross-check of the compiled kernel).
# --------------------------------------------------------------------------------------------


def _bern(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Bernstein polynomial of degree len(points)-1; points has shape (n, k+1)."""
    deg = points.shape[1] - 1
    out = np.zeros_like(u)
    for i in range(deg + 1):
        out += math.comb(deg, i) * u**i * (1.0 - u) ** (deg - i) * points[:, i]
    return out


def _eval_numpy(curve: BezierCurve, x: np.ndarray, der: int) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    flat = x.ravel()
    out = np.empty_like(flat)
    (xe0, xe1), (ye0, ye1), (de0, de1) = curve.x_end, curve.y_end, curve.dydx_end
    left = flat <= xe0
    right = flat > xe1
    inside = ~(left | right)
    if der == 0:
        out[left] = ye0 + de0 * (flat[left] - xe0)
        out[right] = ye1 + de1 * (flat[right] - xe1)
    elif der == 1:
        out[left] = de0
        out[right] = de1
    else:
        out[left | right] = 0.0
    xi = flat[inside]
    cp = curve.control_points
    px = cp[:, :, 0]
    seg = np.zeros(xi.shape, dtype=int)
    for i in range(cp.shape[0]):
        a, b = px[i, 0], px[i, 5]
        lo, hi = min(a, b), max(a, b)
        hit = ((xi >= lo) & (xi < hi)) | (np.abs(xi - a) < _EPS) | (np.abs(xi - b) < _EPS)
        seg[hit] = i
    sx = px[seg]
    sy = cp[seg, :, 1]
    # solve in the segment's own origin (see _local_x): rounding ∝ segment width, not |x|
    xi = xi - sx[:, 0]
    sx = sx - sx[:, :1]
    # vectorised bisection to near machine precision, then two Newton polish steps
    lo = np.zeros_like(xi)
    hi = np.ones_like(xi)
    increasing = sx[:, 5] > sx[:, 0]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        above = (_bern(sx, mid) > xi) == increasing
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
    u = 0.5 * (lo + hi)
    dsx = 5.0 * np.diff(sx, axis=1)
    for _ in range(2):
        d = _bern(dsx, u)
        u = np.clip(u - (_bern(sx, u) - xi) / np.where(d == 0.0, 1.0, d), 0.0, 1.0)
    if der == 0:
        out[inside] = _bern(sy, u)
    else:
        dx = _bern(dsx, u)
        dy = _bern(5.0 * np.diff(sy, axis=1), u)
        if der == 1:
            out[inside] = dy / dx
        else:
            ddx = _bern(20.0 * np.diff(sx, n=2, axis=1), u)
            ddy = _bern(20.0 * np.diff(sy, n=2, axis=1), u)
            out[inside] = (ddy / dx - dy * ddx / dx**2) / dx
    return out.reshape(x.shape)


@dataclass(frozen=True, eq=False)
class BezierCurve:
    """A C2 chain of quintic Bézier segments with linear extrapolation.

    Parameters
    ----------
    control_points : numpy.ndarray, shape (n_segments, 6, 2)
        P0..P5 of every segment as (x, y); consecutive segments share knots.
    name : str
        Curve name (e.g. ``"active_force_length"``), used in messages and tables.
    x_end, y_end, dydx_end : tuple of float, optional
        End knots, values and the extrapolation slopes. Default: from the control points.

    Notes
    -----
    ``c(x)`` evaluates the curve, ``c(x, der=1)`` / ``der=2`` its derivatives, for a scalar
    (through the compiled kernel, the same one the simulator uses) or an array (pure numpy).
    """

    control_points: np.ndarray
    name: str = "curve"
    x_end: tuple[float, float] = field(default=None)  # type: ignore[assignment]
    y_end: tuple[float, float] = field(default=None)  # type: ignore[assignment]
    dydx_end: tuple[float, float] = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        cp = np.array(self.control_points, dtype=float)
        if cp.ndim != 3 or cp.shape[1:] != (6, 2):
            raise ValueError(
                f"{self.name}: control_points has shape {cp.shape}; allowed (n_segments, 6, 2)"
            )
        if not 1 <= cp.shape[0] <= MAX_SEGMENTS:
            raise ValueError(
                f"{self.name}: n_segments = {cp.shape[0]} outside the allowed range "
                f"[1, {MAX_SEGMENTS}]"
            )
        if not np.all(np.isfinite(cp)):
            raise ValueError(f"{self.name}: control points must be finite")
        knots = np.concatenate([cp[:, 0, 0], cp[-1:, 5, 0]])
        if np.any(np.diff(knots) <= 0):
            raise ValueError(
                f"{self.name}: knot x values {knots.tolist()} are not strictly increasing"
            )
        cp.setflags(write=False)
        object.__setattr__(self, "control_points", cp)
        if self.x_end is None:
            object.__setattr__(self, "x_end", (float(cp[0, 0, 0]), float(cp[-1, 5, 0])))
        if self.y_end is None:
            object.__setattr__(self, "y_end", (float(cp[0, 0, 1]), float(cp[-1, 5, 1])))
        if self.dydx_end is None:
            d0 = (cp[0, 1, 1] - cp[0, 0, 1]) / (cp[0, 1, 0] - cp[0, 0, 0])
            d1 = (cp[-1, 5, 1] - cp[-1, 4, 1]) / (cp[-1, 5, 0] - cp[-1, 4, 0])
            object.__setattr__(self, "dydx_end", (float(d0), float(d1)))
        for attr in ("x_end", "y_end", "dydx_end"):
            object.__setattr__(self, attr, tuple(float(v) for v in getattr(self, attr)))
        packed = pack(cp, self.x_end, self.y_end, self.dydx_end)
        packed.setflags(write=False)
        object.__setattr__(self, "_packed", packed)

    @classmethod
    def from_knots(
        cls,
        knots: list[tuple[float, float, float]],
        c: float | list[float],
        name: str = "curve",
    ) -> BezierCurve:
        """Build a multi-segment curve through knots (x, y, dy/dx) with corner parameter(s) c."""
        n = len(knots) - 1
        cs = [c] * n if np.isscalar(c) else list(c)
        segs = [
            corner_control_points(*knots[i], *knots[i + 1], cs[i])  # type: ignore[misc]
            for i in range(n)
        ]
        return cls(
            np.array(segs),
            name=name,
            x_end=(knots[0][0], knots[-1][0]),
            y_end=(knots[0][1], knots[-1][1]),
            dydx_end=(knots[0][2], knots[-1][2]),
        )

    @property
    def packed(self) -> np.ndarray:
        """Read-only packed row for compiled code (see :func:`curve_eval`)."""
        return self._packed  # type: ignore[attr-defined]

    @property
    def n_segments(self) -> int:
        return int(self.control_points.shape[0])

    def __call__(self, x, der: int = 0):
        if der not in (0, 1, 2):
            raise ValueError(f"{self.name}: der = {der!r}; allowed 0, 1 or 2")
        if np.ndim(x) == 0:
            return float(curve_eval(self.packed, float(x), der))
        return _eval_numpy(self, np.asarray(x, dtype=float), der)

    def evaluate_compiled(self, x: np.ndarray, der: int = 0) -> np.ndarray:
        """Evaluate an array through the compiled kernel (the simulator's code path)."""
        xs = np.ascontiguousarray(np.asarray(x, dtype=float).ravel())
        return curve_eval_array(self.packed, xs, der).reshape(np.shape(x))

    def integral(self, x0: float, x1: float) -> float:
        """Definite integral of the curve from x0 to x1 (adaptive Gauss-Kronrod quadrature)."""
        from scipy.integrate import quad

        knots = [k for k in np.concatenate([self.control_points[:, 0, 0], [self.x_end[1]]])]
        inner = [k for k in knots if min(x0, x1) < k < max(x0, x1)]
        val, _ = quad(lambda s: self(s), x0, x1, points=inner or None, epsabs=1e-13, limit=200)
        return float(val)

    def x_given_y(self, y: float) -> float:
        """The x at which a monotone curve reaches y (bracketed Brent root find)."""
        from scipy.optimize import brentq

        xe0, xe1 = self.x_end
        lo, hi = xe0, xe1
        f = lambda s: self(s) - y  # noqa: E731
        # widen into the linear extrapolation regions when y lies outside the knot values
        span = max(xe1 - xe0, 1.0)
        k = 0
        while f(lo) * f(hi) > 0 and k < 60:
            lo -= span
            hi += span
            span *= 2.0
            k += 1
        if f(lo) * f(hi) > 0:
            raise ValueError(f"{self.name}: y = {y!r} is not reached by the curve")
        return float(brentq(f, lo, hi, xtol=1e-15, rtol=4 * _EPS, maxiter=200))

    def inverse(self, name: str | None = None) -> BezierCurve:
        """The inverse curve x(y) built by swapping control-point coordinates (reference
        ``createInverseCurve``); valid for a monotone increasing curve."""
        cp = self.control_points[:, :, ::-1].copy()
        d0, d1 = self.dydx_end
        return BezierCurve(
            cp,
            name=name or f"{self.name}_inverse",
            x_end=self.y_end,
            y_end=self.x_end,
            dydx_end=(1.0 / d0 if d0 != 0 else np.inf, 1.0 / d1 if d1 != 0 else np.inf),
        )

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "control_points": self.control_points.tolist(),
            "x_end": list(self.x_end),
            "y_end": list(self.y_end),
            "dydx_end": list(self.dydx_end),
        }

    def __repr__(self) -> str:
        return (
            f"BezierCurve(name={self.name!r}, n_segments={self.n_segments}, "
            f"x_end={self.x_end}, y_end={self.y_end})"
        )
