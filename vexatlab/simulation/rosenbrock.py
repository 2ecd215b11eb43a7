"""Compiled, adaptive, L-stable Rosenbrock methods for stiff ODEs.

Two steppers share one driver:

* **RODAS** (default; Hairer & Wanner 1996, §IV.7): order 4 with an embedded order-3 solution,
  6 stages, stiffly accurate and L-stable, in the transformed formulation
  (I/(hγ) − J) U_i = f(t + α_i h, y + Σ a_ij U_j) + Σ (c_ij/h) U_j + d_i h ∂f/∂t, γ = 1/4;
* the **Shampine-Reichelt** modified Rosenbrock triple (MATLAB ``ode23s``): a second-order
  L-stable W-method with a third-order error estimate, d = 1/(2 + √2).

Both use one LU factorisation of the iteration matrix per step and a Jacobian ∂f/∂y and ∂f/∂t
(the inputs are time-dependent) refreshed every step: analytic by default
(:func:`vexatlab.simulation.system.system_jacobian`), or forward differences. The vector field
at an accepted step's end is the next step's first stage (ode23s evaluates it as part of its
error estimate; RODAS only once the step is accepted).

The pieces are separate so they can be swapped (diffrax style):

* the problem is one :class:`~vexatlab.simulation.system.Problem` (model kind, packed
  constants, curve bank, inputs, excitation) and the settings one :class:`Options`; the
  integrator knows nothing of any particular model;
* the vector field is :func:`vexatlab.simulation.system.system_eval` (model + inputs) without
  the model outputs (those are evaluated once per output sample, :func:`evaluate_outputs`) and
  with a per-trial curve cache (repeated arguments are not re-evaluated, and new ones warm-start
  their Bézier inversion from the last one, which agrees with a cold evaluation to the inversion
  tolerance; see :mod:`vexatlab.models._curve_cache`), so a finite-difference column only
  re-evaluates the curves whose argument the perturbed state changes;
* the steppers: RODAS is a :class:`RosenbrockTableau` (data: :data:`RODAS4`) consumed by the
  one stage loop :func:`_rosenbrock_step`; the Shampine-Reichelt triple is
  :func:`_ros23_step` (its error estimate reuses f at both ends of the step, which is not of
  the tableau form);
* the step-size controller is :func:`_propose_step` (elementary controller, safety 0.8,
  growth in [0.1, 5]) with the error norm :func:`_error_norm` (MATLAB ``NormControl`` 2-norm,
  or the per-component max norm);
* the driver :func:`integrate` (wrapped by :func:`solve`, which returns a :class:`Solution`)
  clips steps to input breakpoints (no step straddles an
  excitation step) and either to the output times too (``OUTPUT_STEP``: every output sample
  is a step end, no interpolation error) or not (``OUTPUT_DENSE``: free steps, the output
  samples from the stepper's continuous extension, RODAS's third-order dense output of code
  ``rodas``).

References
----------
Hairer, E., & Wanner, G. (1996). Solving Ordinary Differential Equations II, 2nd ed.,
Springer, §IV.7 (RODAS coefficients, Table 7.2 / code ``rodas``).
Shampine, L. F., & Reichelt, M. W. (1997). The MATLAB ODE suite. SIAM J. Sci. Comput.
18(1):1-22.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from vexatlab.simulation.system import _SQRT_EPS, Problem, system_eval, system_jacobian
from vexatlab.simulation.system import NO_OUTPUTS as _NO_OUTPUTS
from vexatlab.simulation.system import OUTPUTS as _OUTPUTS


class RosenbrockTableau(NamedTuple):
    """A Rosenbrock method in the transformed (U_i) formulation (Hairer & Wanner 1996, §IV.7):

    (I/(hγ) − J) U_i = f(t + α_i h, y + Σ_j a_ij U_j) + Σ_j (c_ij/h) U_j + d_i h ∂f/∂t,

    y1 = y + Σ m_i U_i, error estimate Σ e_i U_i, continuous extension
    y(t + θh) = (1 − θ) y + θ (y1 + (1 − θ)(Σ d2_j U_j + θ Σ d3_j U_j)). Rows of ``a`` and
    ``c`` are indexed by stage; only j < i is used.
    """

    gamma: float
    alpha: np.ndarray
    d: np.ndarray
    a: np.ndarray
    c: np.ndarray
    m: np.ndarray
    e: np.ndarray
    dense_d2: np.ndarray
    dense_d3: np.ndarray
    error_order: float


def _tableau(**fields) -> RosenbrockTableau:
    """A tableau with its coefficient tables as read-only float64 arrays (compiled code reads
    them as constants: a runtime index into a tuple argument compiles to a branch per entry)."""
    out = {}
    for key, value in fields.items():
        if isinstance(value, tuple):
            value = np.array(value, dtype=np.float64)
            value.setflags(write=False)
        out[key] = value
    return RosenbrockTableau(**out)


_RA = (
    (1.544, 0.0, 0.0, 0.0),
    (0.9466785280815826, 0.2557011698983284, 0.0, 0.0),
    (3.314825187068521, 2.896124015972201, 0.9986419139977817, 0.0),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895),
)
_RC = (
    (-5.6688, 0.0, 0.0, 0.0, 0.0),
    (-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0),
    (-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0),
    (7.496443313967647, -10.24680431464352, -33.99990352819905, 11.7089089320616, 0.0),
    (
        8.083246795921522,
        -7.981132988064893,
        -31.52159432874371,
        16.31930543123136,
        -6.058818238834054,
    ),
)

#: RODAS (Hairer & Wanner 1996, §IV.7, Table 7.2 "RODAS"): order 4, 6 stages, stiffly
#: accurate (stage 6 is evaluated at the embedded order-3 solution y + Σ a5j U_j + U_5, and
#: y1 adds U_6, which is also the error estimate), L-stable; γ = 1/4. Continuous extension:
#: Hairer & Wanner code ``rodas`` (D2j, D3j), order 3.
RODAS4 = _tableau(
    gamma=0.25,
    alpha=(0.0, 0.386, 0.21, 0.63, 1.0, 1.0),
    d=(0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0),
    a=(
        (0.0, 0.0, 0.0, 0.0, 0.0),
        (*_RA[0], 0.0),
        (*_RA[1], 0.0),
        (*_RA[2], 0.0),
        (*_RA[3], 0.0),
        (*_RA[3], 1.0),
    ),
    c=((0.0, 0.0, 0.0, 0.0, 0.0), *_RC),
    m=(*_RA[3], 1.0, 1.0),
    e=(0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
    dense_d2=(
        10.12623508344586,
        -7.487995877610167,
        -34.80091861555747,
        -7.992771707568823,
        1.025137723295662,
        0.0,
    ),
    dense_d3=(
        -0.6762803392801253,
        6.087714651680015,
        16.43084320892478,
        24.76722511418386,
        -6.594389125716872,
        0.0,
    ),
    error_order=4.0,
)

# Shampine & Reichelt (1997) modified Rosenbrock triple (MATLAB ode23s)
_D = 1.0 / (2.0 + math.sqrt(2.0))
_E32 = 6.0 + math.sqrt(2.0)
ROS23_ERROR_ORDER = 3.0

SCHEME_ROS23 = 0
SCHEME_RODAS4 = 1

#: Output modes of :func:`integrate`: every output time a step end, or free steps with the
#: stepper's continuous extension evaluated at the output times.
OUTPUT_STEP = 0
OUTPUT_DENSE = 1

#: Jacobian of :func:`integrate`: forward differences (n + 1 vector-field calls per step), or
#: the models' analytic Jacobian (:func:`vexatlab.simulation.system.system_jacobian`; falls back
#: to forward differences where it is not defined).
JACOBIAN_FD = 0
JACOBIAN_ANALYTIC = 1

STATUS_OK = 0
STATUS_STEP_TOO_SMALL = 1
STATUS_NOT_FINITE = 2
STATUS_MAX_STEPS = 3
STATUS_SINGULAR = 4


@njit(cache=True, _nrt=False)
def _lu_factor(A, piv):
    """In-place LU factorisation with partial pivoting; returns False if singular."""
    n = A.shape[0]
    for k in range(n):
        p = k
        m = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > m:
                m = abs(A[i, k])
                p = i
        piv[k] = p
        if m == 0.0 or not np.isfinite(m):
            return False
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
            f = A[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return True


@njit(cache=True, _nrt=False)
def _lu_solve(A, piv, b):
    """Solve LU x = b in place (b becomes x)."""
    n = A.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= A[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]


@njit(cache=True, _nrt=False)
def _lu_solve_row(A, piv, B, r):
    """:func:`_lu_solve` on row r of B in place (no row view: views cost reference counting)."""
    n = A.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = B[r, k]
            B[r, k] = B[r, p]
            B[r, p] = tmp
    for i in range(n):
        s = B[r, i]
        for j in range(i):
            s -= A[i, j] * B[r, j]
        B[r, i] = s
    for i in range(n - 1, -1, -1):
        s = B[r, i]
        for j in range(i + 1, n):
            s -= A[i, j] * B[r, j]
        B[r, i] = s / A[i, i]


@njit(cache=True, _nrt=False)
def _error_norm(err, y0, y1, rtol, atol, norm_control):
    """Scaled error norm (≤ 1 accepts the step)."""
    n = err.shape[0]
    if norm_control:
        # MATLAB NormControl: ||e|| ≤ max(rtol·max(||y0||, ||y1||), atol), 2-norms
        e2 = 0.0
        n0 = 0.0
        n1 = 0.0
        for i in range(n):
            e2 += err[i] * err[i]
            n0 += y0[i] * y0[i]
            n1 += y1[i] * y1[i]
        return math.sqrt(e2) / max(rtol * math.sqrt(max(n0, n1)), atol)
    worst = 0.0
    for i in range(n):
        sc = atol + rtol * max(abs(y0[i]), abs(y1[i]))
        r = abs(err[i]) / sc
        if r > worst:
            worst = r
    return worst


@njit(cache=True)
def _propose_step(h, err_norm, err_order):
    """Elementary step-size controller for an error estimate of O(h^err_order)."""
    if err_norm == 0.0:
        return 5.0 * h
    fac = 0.8 * err_norm ** (-1.0 / err_order)
    return h * min(5.0, max(0.1, fac))


class Options(NamedTuple):
    """Integrator settings (numba passes them as a struct).

    Attributes
    ----------
    rtol, atol : float
        Relative and absolute tolerance of the error norm.
    max_step_s : float
        Largest step [s].
    norm_control : bool
        MATLAB ``NormControl`` 2-norm (True) or the per-component max norm.
    max_steps : int
        Abort after this many attempted steps.
    scheme : int
        :data:`SCHEME_RODAS4` or :data:`SCHEME_ROS23`.
    output_mode : int
        :data:`OUTPUT_STEP` or :data:`OUTPUT_DENSE` (see :func:`integrate`).
    jacobian_mode : int
        :data:`JACOBIAN_ANALYTIC` or :data:`JACOBIAN_FD`.
    """

    rtol: float
    atol: float
    max_step_s: float
    norm_control: bool
    max_steps: int
    scheme: int
    output_mode: int
    jacobian_mode: int


@dataclass(frozen=True)
class Solution:
    """What :func:`solve` returns.

    Attributes
    ----------
    status : int
        :data:`STATUS_OK` or the failure code (:attr:`message` says it in words).
    t_reached_s : float
        Time the integration reached (the end time on success).
    states : numpy.ndarray, shape (m, n)
        The state at every output time (rows past a failure are undefined).
    last_state : numpy.ndarray, shape (n,)
        The state at ``t_reached_s`` (on failure: the last accepted state).
    n_steps, n_rejected, n_rhs, n_jacobian, n_jacobian_finite_difference : int
        Work counters: accepted and rejected steps, vector-field evaluations, Jacobian
        evaluations and those of them by finite differences.
    """

    status: int
    t_reached_s: float
    states: np.ndarray
    last_state: np.ndarray
    n_steps: int
    n_rejected: int
    n_rhs: int
    n_jacobian: int
    n_jacobian_finite_difference: int

    @property
    def ok(self) -> bool:
        return self.status == STATUS_OK

    @property
    def message(self) -> str:
        return STATUS_MESSAGES.get(self.status, f"status {self.status}")


STATUS_MESSAGES = {
    STATUS_OK: "ok",
    STATUS_STEP_TOO_SMALL: "step size underflow",
    STATUS_NOT_FINITE: "non-finite state",
    STATUS_MAX_STEPS: "maximum number of steps exceeded",
    STATUS_SINGULAR: "singular iteration matrix",
}


@njit(cache=True, _nrt=False)
def _jacobian(p, t, y, f0, J, ft, yp, fp, out, cache):
    """Forward-difference Jacobian ∂f/∂y into J and ∂f/∂t into ft."""
    n = y.shape[0]
    for j in range(n):
        yp[j] = y[j]
    for j in range(n):
        delta = _SQRT_EPS * max(abs(y[j]), 1e-5)
        yp[j] = y[j] + delta
        system_eval(p, t, yp, fp, out, cache, _NO_OUTPUTS)
        for i in range(n):
            J[i, j] = (fp[i] - f0[i]) / delta
        yp[j] = y[j]
    dt = _SQRT_EPS * max(abs(t), 1e-3)
    system_eval(p, t + dt, y, fp, out, cache, _NO_OUTPUTS)
    for i in range(n):
        ft[i] = (fp[i] - f0[i]) / dt


@njit(cache=True, _nrt=False)
def _ros23_step(p, t, h, y, f0, J, ft, W, piv, k1, k2, k3, f1, f2, ynew, err, tmp, out, cache):
    """One Shampine-Reichelt step from (t, y) with f0 = f(t, y); False if W is singular.

    Fills ynew, f2 = f(t + h, ynew) and the error estimate err.
    """
    n = y.shape[0]
    hd = h * _D
    for i in range(n):
        for j in range(n):
            W[i, j] = -hd * J[i, j]
        W[i, i] += 1.0
    if not _lu_factor(W, piv):
        return False
    for i in range(n):
        k1[i] = f0[i] + hd * ft[i]
    _lu_solve(W, piv, k1)
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    system_eval(p, t + 0.5 * h, tmp, f1, out, cache, _NO_OUTPUTS)
    for i in range(n):
        k2[i] = f1[i] - k1[i]
    _lu_solve(W, piv, k2)
    for i in range(n):
        k2[i] += k1[i]
        ynew[i] = y[i] + h * k2[i]
    system_eval(p, t + h, ynew, f2, out, cache, _NO_OUTPUTS)
    for i in range(n):
        k3[i] = f2[i] - _E32 * (k2[i] - f1[i]) - 2.0 * (k1[i] - f0[i]) + hd * ft[i]
    _lu_solve(W, piv, k3)
    for i in range(n):
        err[i] = h / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i])
    return True


@njit(cache=True, _nrt=False)
def _rosenbrock_step(tab, p, t, h, y, f0, J, ft, W, piv, K, ynew, err, tmp, fs, out, cache):
    """One step of the Rosenbrock method ``tab`` from (t, y) with f0 = f(t, y).

    K is an (n_stages, n) work array of the transformed stage vectors U_i. Fills ynew and err;
    f(t + h, ynew) is left to the driver, which needs it only if the step is accepted.
    Returns False if W is singular.
    """
    n = y.shape[0]
    n_stages = tab.alpha.shape[0]
    inv_hg = 1.0 / (h * tab.gamma)
    for i in range(n):
        for j in range(n):
            W[i, j] = -J[i, j]
        W[i, i] += inv_hg
    if not _lu_factor(W, piv):
        return False
    for st in range(n_stages):
        if st == 0:
            for i in range(n):
                fs[i] = f0[i]
        else:
            for i in range(n):
                acc = y[i]
                for j in range(st):
                    acc += tab.a[st, j] * K[j, i]
                tmp[i] = acc
            system_eval(p, t + tab.alpha[st] * h, tmp, fs, out, cache, _NO_OUTPUTS)
        for i in range(n):
            rhs = fs[i] + tab.d[st] * h * ft[i]
            for j in range(st):
                rhs += tab.c[st, j] / h * K[j, i]
            K[st, i] = rhs
        _lu_solve_row(W, piv, K, st)
    for i in range(n):
        acc = y[i]
        e = 0.0
        for j in range(n_stages):
            acc += tab.m[j] * K[j, i]
            if tab.e[j] != 0.0:
                e += tab.e[j] * K[j, i]
        ynew[i] = acc
        err[i] = e
    return True


@njit(cache=True, _nrt=False)
def _rosenbrock_dense(tab, y, ynew, K, s, y_out, k):
    """Continuous extension of ``tab`` at θ = s of the step y → ynew into row k of y_out."""
    n = y.shape[0]
    s1 = 1.0 - s
    for i in range(n):
        c2 = 0.0
        c3 = 0.0
        for j in range(tab.alpha.shape[0]):
            if tab.dense_d2[j] != 0.0 or tab.dense_d3[j] != 0.0:
                c2 += tab.dense_d2[j] * K[j, i]
                c3 += tab.dense_d3[j] * K[j, i]
        y_out[k, i] = y[i] * s1 + s * (ynew[i] + s1 * (c2 + s * c3))


@njit(cache=True, _nrt=False)
def _ros23_dense(y, h, k1, k2, s, y_out, k):
    """ode23s continuous extension (MATLAB ``ntrp23s``) at θ = s into row k of y_out:
    y0 + h (k1 s(1 − s) + k2 s(s − 2d))/(1 − 2d), second order."""
    n = y.shape[0]
    w1 = s * (1.0 - s) / (1.0 - 2.0 * _D)
    w2 = s * (s - 2.0 * _D) / (1.0 - 2.0 * _D)
    for i in range(n):
        y_out[k, i] = y[i] + h * (k1[i] * w1 + k2[i] * w2)


@njit(cache=True)
def _finish(stats, naccept, nreject, nrhs, njac, njac_fd, y, y_state):
    """Record the work counters and the current state on every exit of :func:`integrate`."""
    stats[0] = naccept
    stats[1] = nreject
    stats[2] = nrhs
    stats[3] = njac
    stats[4] = njac_fd
    for i in range(y.shape[0]):
        y_state[i] = y[i]


@njit(cache=True)
def integrate(p, o, y0, t_out, y_out, stats, y_state):
    """Integrate problem ``p`` with options ``o`` from t_out[0] to t_out[-1], writing the state
    at every t_out into y_out (use :func:`solve`, which allocates and decodes for you).

    Parameters
    ----------
    p : Problem
    o : Options
    y0 : float64[n]
    t_out : float64[m]
        Increasing output times; the integration starts at t_out[0].
    y_out : float64[m, n]
    stats : int64[5]
        Receives [accepted steps, rejected steps, rhs evaluations, jacobian evaluations,
        of those by finite differences].
    y_state : float64[n]
        Receives the state at t_reached (on failure: the last accepted state, for the message).

    Notes
    -----
    ``o.output_mode``: :data:`OUTPUT_STEP` clips the steps so every output time is a step end
    (no interpolation error; with max step h_max an output interval Δ costs ≥ ⌈Δ/h_max⌉
    steps). :data:`OUTPUT_DENSE`: steps end only at ``p.breaks_s`` and t_out[-1]; the states
    at the output times inside a step come from the stepper's continuous extension. A step
    ending exactly on an output time gives that sample its end state. No step straddles a
    time of ``p.breaks_s``.

    Returns
    -------
    (status, t_reached)
    """
    n = y0.shape[0]
    out = np.empty(p.n_outputs)
    # curve evaluations shared between the stage and finite-difference calls of one trial
    cache = np.full(p.cache_size, np.nan)
    y = y0.copy()
    f0 = np.empty(n)
    J = np.empty((n, n))
    W = np.empty((n, n))
    piv = np.empty(n, dtype=np.int64)
    ft = np.empty(n)
    yp = np.empty(n)
    fp = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    f1 = np.empty(n)
    f2 = np.empty(n)
    ynew = np.empty(n)
    err = np.empty(n)
    tmp = np.empty(n)
    K = np.empty((RODAS4.alpha.shape[0], n))
    fs = np.empty(n)
    dfda = np.empty(n)
    dfdlp = np.empty(n)
    dfddlp = np.empty(n)
    rodas = o.scheme == SCHEME_RODAS4
    analytic = o.jacobian_mode == JACOBIAN_ANALYTIC
    max_step = o.max_step_s
    max_steps = o.max_steps
    breaks = p.breaks_s
    njac_fd = np.int64(0)
    err_order = RODAS4.error_order if rodas else ROS23_ERROR_ORDER
    naccept = np.int64(0)
    nreject = np.int64(0)
    nrhs = np.int64(0)
    njac = np.int64(0)

    t = t_out[0]
    for i in range(n):
        y_out[0, i] = y[i]
    system_eval(p, t, y, f0, out, cache, _NO_OUTPUTS)
    nrhs += 1
    for i in range(n):
        if not np.isfinite(f0[i]):
            _finish(stats, naccept, nreject, nrhs, njac, njac_fd, y, y_state)
            return STATUS_NOT_FINITE, t
    nonfinite = False
    h = min(max_step, 1e-5)
    iout = np.int64(1)
    ibrk = 0
    nb = breaks.shape[0]
    while ibrk < nb and breaks[ibrk] <= t:
        ibrk += 1
    m = t_out.shape[0]
    dense = o.output_mode == OUTPUT_DENSE
    while iout < m:
        t_target = t_out[m - 1] if dense else t_out[iout]
        if ibrk < nb and breaks[ibrk] < t_target:
            t_target = breaks[ibrk]
        njac += 1
        if not (analytic and system_jacobian(p, t, y, J, ft, dfda, dfdlp, dfddlp, cache)):
            _jacobian(p, t, y, f0, J, ft, yp, fp, out, cache)
            njac_fd += 1
            nrhs += n + 1
        en = 0.0
        hit = False
        while True:
            h = min(h, max_step)
            h_want = h
            hit = False
            if t + h >= t_target - 1e-12 * max(1.0, abs(t_target)):
                h = t_target - t
                hit = True
            elif t + 2.0 * h > t_target:
                # avoid a sliver step before the target: split the remainder evenly
                h = 0.5 * (t_target - t)
            if h <= 1e-14 * max(1.0, abs(t)):
                _finish(stats, naccept, nreject, nrhs, njac, njac_fd, y, y_state)
                # the steps shrank because the stages kept leaving the finite numbers
                return (STATUS_NOT_FINITE if nonfinite else STATUS_STEP_TOO_SMALL), t
            if rodas:
                ok = _rosenbrock_step(
                    RODAS4, p, t, h, y, f0, J, ft, W, piv, K, ynew, err, tmp, fs, out, cache
                )
                nrhs += RODAS4.alpha.shape[0] - 1
            else:
                ok = _ros23_step(
                    p, t, h, y, f0, J, ft, W, piv, k1, k2, k3, f1, f2, ynew, err, tmp, out, cache
                )
                nrhs += 2
            if not ok:
                h *= 0.25
                nreject += 1
                continue
            finite = True
            for i in range(n):
                if not np.isfinite(ynew[i]) or not np.isfinite(err[i]):
                    finite = False
            nonfinite = not finite
            if not finite:
                h *= 0.25
                nreject += 1
                continue
            en = _error_norm(err, y, ynew, o.rtol, o.atol, o.norm_control)
            if en <= 1.0:
                break
            nreject += 1
            h = _propose_step(h, en, err_order)
            if naccept + nreject > max_steps:
                _finish(stats, naccept, nreject, nrhs, njac, njac_fd, y, y_state)
                return STATUS_MAX_STEPS, t
        # accept
        naccept += 1
        h_used = h
        t_old = t
        t = t_target if hit else t + h_used
        if rodas:
            # the next step's f(t, y), only for accepted steps
            system_eval(p, t, ynew, f2, out, cache, _NO_OUTPUTS)
            nrhs += 1
        if dense:
            # samples inside (t_old, t): continuous extension; a sample at t: the step end
            while iout < m and t_out[iout] < t:
                sk = (t_out[iout] - t_old) / h_used
                if rodas:
                    _rosenbrock_dense(RODAS4, y, ynew, K, sk, y_out, iout)
                else:
                    _ros23_dense(y, h_used, k1, k2, sk, y_out, iout)
                iout += 1
        for i in range(n):
            y[i] = ynew[i]
            f0[i] = f2[i]
        h = _propose_step(h_used, en, err_order)
        if hit and h_used < h_want:
            # a step shortened to land on a target says little about the next one: its small
            # error would over-grow the proposal (and the next step be rejected)
            h = min(h, h_want)
        if hit:
            if ibrk < nb and t >= breaks[ibrk]:
                ibrk += 1
                if not rodas:
                    # the vector field may jump at a breakpoint: ode23s evaluated it at t_old + h,
                    # which may differ from the breakpoint t in the last bit (RODAS already
                    # evaluated it at t after accepting the step)
                    system_eval(p, t, y, f0, out, cache, _NO_OUTPUTS)
                    nrhs += 1
            if iout < m and t >= t_out[iout]:
                for i in range(n):
                    y_out[iout, i] = y[i]
                iout += 1
        if naccept + nreject > max_steps:
            _finish(stats, naccept, nreject, nrhs, njac, njac_fd, y, y_state)
            return STATUS_MAX_STEPS, t
    _finish(stats, naccept, nreject, nrhs, njac, njac_fd, y, y_state)
    return STATUS_OK, t


def solve(problem: Problem, options: Options, y0: np.ndarray, t_out: np.ndarray) -> Solution:
    """Integrate ``problem`` with ``options`` from ``t_out[0]`` to ``t_out[-1]``.

    Parameters
    ----------
    problem : Problem
    options : Options
    y0 : numpy.ndarray, shape (n,)
        State at ``t_out[0]``.
    t_out : numpy.ndarray, shape (m,)
        Increasing output times [s].

    Returns
    -------
    Solution
    """
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    t_out = np.ascontiguousarray(t_out, dtype=np.float64)
    y_out = np.empty((t_out.size, y0.size))
    stats = np.zeros(5, dtype=np.int64)
    last = np.empty(y0.size)
    status, t_reached = integrate(problem, options, y0, t_out, y_out, stats, last)
    return Solution(
        status=int(status),
        t_reached_s=float(t_reached),
        states=y_out,
        last_state=last,
        n_steps=int(stats[0]),
        n_rejected=int(stats[1]),
        n_rhs=int(stats[2]),
        n_jacobian=int(stats[3]),
        n_jacobian_finite_difference=int(stats[4]),
    )


@njit(cache=True)
def evaluate_outputs(p, t_out, y_out, table, extra):
    """Model outputs at every output sample: table[m, n_outputs]; extra[m, 4] = (a, u, ℓ^P,
    ℓ̇^P)."""
    m = t_out.shape[0]
    n = y_out.shape[1]
    dy = np.empty(n)
    out = np.empty(p.n_outputs)
    y = np.empty(n)
    # consecutive samples are close: warm-start the curve inversions (and the Hill velocity
    # solve) from the previous sample, as inside the integration
    cache = np.full(p.cache_size, np.nan)
    for k in range(m):
        for i in range(n):
            y[i] = y_out[k, i]
        ac, u, lp, dlp = system_eval(p, t_out[k], y, dy, out, cache, _OUTPUTS)
        for j in range(p.n_outputs):
            table[k, j] = out[j]
        extra[k, 0] = ac
        extra[k, 1] = u
        extra[k, 2] = lp
        extra[k, 3] = dlp


#: The parts of :func:`compile_shared_kernels`: "steppers" and "outputs" call the vector field
#: (compile them after "vector-field", or they compile it again); the others are independent.
KERNEL_PARTS = ("vector-field", "steppers", "outputs", "jacobian", "step-control")


def compile_shared_kernels(parts: tuple[str, ...] = KERNEL_PARTS) -> None:
    """Compile (or load from numba's on-disk cache) the model-independent kernels by signature.

    The parts (:data:`KERNEL_PARTS`):

    * ``"vector-field"``: :func:`~vexatlab.simulation.system.system_eval` (with the registry's
      dispatch, hence every model's ``evaluate`` kernel);
    * ``"steppers"``: the two steppers and the finite-difference Jacobian, which call it;
    * ``"outputs"``: :func:`evaluate_outputs` and :func:`~vexatlab.simulation.system.system_rhs`,
      which call it too (:func:`vexatlab.simulate.simulate` uses them, the integrator does not);
    * ``"jacobian"``: the analytic :func:`~vexatlab.simulation.system.system_jacobian` (every
      model's ``jacobian`` kernel);
    * ``"step-control"``: the integrator's own small kernels (error norm, step proposal,
      continuous extensions, work counters).

    "jacobian" and "step-control" share no kernel with the vector field but the curve
    evaluation, so two processes can compile them at the same time
    (:func:`vexatlab.simulate.warm_up`); :func:`integrate`, which calls them all, then finds
    them in the cache. The signatures are those :func:`solve` and :func:`integrate` use, built
    from dummy arguments of the right types: nothing is executed. A signature that drifted from
    the callers' would only cost time (the caller compiles its own), never a wrong result.
    """
    for part in parts:
        if part not in KERNEL_PARTS:
            raise ValueError(f"part = {part!r}; allowed: {', '.join(KERNEL_PARTS)}")
    for part, kernel, signature in shared_kernel_signatures():
        if part in parts:
            kernel.compile(signature)


def shared_kernel_signatures() -> list[tuple[str, Any, tuple]]:
    """``(part, kernel, argument types)`` of every kernel :func:`compile_shared_kernels`
    compiles, in the order it compiles them (callees first)."""
    from numba import typeof
    from numba.core import types

    from vexatlab.simulation import system as _sys

    a1 = np.zeros(1)
    a2 = np.zeros((1, 1))
    p = typeof(
        Problem(0, 1, 1.0, 1.0, 0.0, a1, a2, a1, a1, a1, np.zeros(_sys.EXC_SIZE), a1, 1,
                activation_rule=0, activation_smoothing=0.0, evaluate_address=0,
                jacobian_address=0, cache_size=1)
    )
    f, v, m = types.float64, typeof(a1), typeof(a2)
    piv = typeof(np.zeros(1, dtype=np.int64))
    tab = typeof(RODAS4)
    flag = typeof(_NO_OUTPUTS)
    i64 = types.int64
    field, steppers, outputs, control = "vector-field", "steppers", "outputs", "step-control"
    return [
        (field, system_eval, (p, f, v, v, v, v, flag)),
        (steppers, _rosenbrock_step, (tab, p, f, f, v, v, m, v, m, piv, m, v, v, v, v, v, v)),
        (steppers, _ros23_step, (p, f, f, v, v, m, v, m, piv, v, v, v, v, v, v, v, v, v, v)),
        (steppers, _jacobian, (p, f, v, v, m, v, v, v, v, v)),
        (outputs, evaluate_outputs, (p, v, m, m, m)),
        (outputs, _sys.system_rhs, (p, f, v, v, v)),
        ("jacobian", _sys.system_jacobian, (p, f, v, m, v, v, v, v, v)),
        (control, _error_norm, (v, v, v, f, f, types.boolean)),
        (control, _propose_step, (f, f, f)),
        (control, _rosenbrock_dense, (tab, v, v, m, f, m, i64)),
        (control, _ros23_dense, (v, f, v, v, f, m, i64)),
        (control, _finish, (piv, i64, i64, i64, i64, i64, v, v)),
    ]
