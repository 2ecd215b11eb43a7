"""Prescribed-length, prescribed-excitation simulation of one musculotendon trial.

:func:`simulate` integrates a model (VEXAT or Hill, elastic or rigid tendon) driven by a
sampled path length ℓ^P(t) and a separately sampled path velocity ℓ̇^P(t) (each interpolated
linearly, as the reference's ``calcOffsetWaveform`` does) and an excitation (constant, a step, or
any callable with the scipy path). The initial state is the model's equilibrium at t₀
(:mod:`vexatlab.models.initialisation`), with the activation starting at the excitation u(t₀).

Two integrators run the *same* compiled vector field:

* ``method="compiled"`` (default): the numba RODAS order-4 Rosenbrock method of
  :mod:`vexatlab.simulation.rosenbrock` (``scheme="ros23"`` selects MATLAB ``ode23s``'s
  second-order scheme), with the reference settings rtol = atol = 1e-6, max step 1 ms and the
  MATLAB ``NormControl`` error norm;
* ``method="scipy"``: :func:`scipy.integrate.solve_ivp` with ``Radau`` -- slow and obviously
  correct; with tight tolerances it is the oracle the tests check the fast path against.

:func:`kirsch_operating_point` and :func:`kirsch_activation` give the Kirsch et al. (1994)
operating point and excitation of spec kirsch1994 §2.2.

References
----------
Millard, M., Franklin, D. W., & Herzog, W. (2023). eLife 12:RP88344.
Kirsch, R. F., Boskov, D., & Rymer, W. Z. (1994). IEEE Trans. Biomed. Eng. 41(8):758-770.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vexatlab.models import ModelError
from vexatlab.models import hill as _hill
from vexatlab.models import vexat as _vx
from vexatlab.models.initialisation import hill_initial_state, vexat_initial_state
from vexatlab.models.kinematics import fiber_from_along_tendon, fixed_width_m
from vexatlab.simulation import rosenbrock as _ros
from vexatlab.simulation import system as _sys

MODELS = ("vexat", "hill")
METHODS = ("compiled", "scipy")
SCHEMES = ("rodas4", "ros23")
_SCHEME_CODES = {
    "rodas4": _ros.SCHEME_RODAS4,
    "ros23": _ros.SCHEME_ROS23,
}
_SCHEME_NAMES = {
    "rodas4": "RODAS order 4(3) Rosenbrock (Hairer-Wanner), numba",
    "ros23": "Rosenbrock W-method order 2(3) (Shampine-Reichelt ode23s), numba",
}
#: Compiled path: how the output samples are produced (see :func:`simulate`).
OUTPUTS = ("step", "dense")
JACOBIANS = ("analytic", "finite-difference")

STATE_NAMES = {
    ("vexat", "elastic"): (
        "fiber_length_m",
        "sliding_velocity_half_m_per_s",
        "sliding_length_half_m",
        "titin1_length_half_m",
    ),
    ("vexat", "rigid"): (
        "sliding_velocity_half_m_per_s",
        "sliding_length_half_m",
        "titin1_length_half_m",
    ),
    ("hill", "elastic"): ("fiber_length_along_tendon_m",),
    ("hill", "rigid"): (),
}


@dataclass(frozen=True)
class StepExcitation:
    """Excitation ``magnitude`` for t_on ≤ t ≤ t_off (inclusive), ``baseline`` otherwise
    (reference ``calcStepFunction``)."""

    magnitude: float
    t_on_s: float = -math.inf
    t_off_s: float = math.inf
    baseline: float = 0.0

    def __call__(self, t: float) -> float:
        return self.magnitude if self.t_on_s <= t <= self.t_off_s else self.baseline


@dataclass
class SimulationResult:
    """One simulated trial.

    Attributes
    ----------
    model, tendon : str
    time_s : numpy.ndarray
        Output times [s].
    path_length_m, path_velocity_m_per_s, excitation, activation : numpy.ndarray
        Inputs and the (clamped) activation at the output times.
    states : numpy.ndarray, shape (n_times, n_states)
        Muscle states (activation excluded), columns named by ``state_names``.
    outputs : dict[str, numpy.ndarray]
        Every model output (names carry units), e.g. ``tendon_force_N``,
        ``musculotendon_stiffness_N_per_m``.
    solver : dict
        Method, tolerances, step statistics, wall time.
    """

    model: str
    tendon: str
    time_s: np.ndarray
    path_length_m: np.ndarray
    path_velocity_m_per_s: np.ndarray
    excitation: np.ndarray
    activation: np.ndarray
    states: np.ndarray
    state_names: tuple[str, ...]
    outputs: dict[str, np.ndarray]
    solver: dict[str, Any] = field(default_factory=dict)

    @property
    def tendon_force_N(self) -> np.ndarray:
        """Force along the path [N] (the analysed output of the Kirsch study)."""
        return self.outputs["tendon_force_N"]

    def to_dataframe(self):
        """A :class:`pandas.DataFrame` with one row per output time; column names carry units."""
        import pandas as pd

        cols: dict[str, np.ndarray] = {
            "time_s": self.time_s,
            "path_length_m": self.path_length_m,
            "path_velocity_m_per_s": self.path_velocity_m_per_s,
            "excitation": self.excitation,
            "activation": self.activation,
        }
        for i, name in enumerate(self.state_names):
            cols[f"state_{name}"] = self.states[:, i]
        for name, values in self.outputs.items():
            cols.setdefault(name, values)
        return pd.DataFrame(cols)


# ---- Kirsch operating point ---------------------------------------------------------------------


def _tendon(params) -> str:
    t = getattr(params, "tendon", "elastic")
    if t not in ("elastic", "rigid"):
        raise ModelError(f"params.tendon = {t!r}; allowed 'elastic' or 'rigid'")
    return t


def _fixed_width(params) -> float:
    arch = params.architecture
    return fixed_width_m(float(arch.optimal_fiber_length_m), float(arch.pennation_angle_rad))


def kirsch_operating_point(params) -> float:
    """Path length ℓ^P_0 [m] of the Kirsch protocol (spec kirsch1994 §2.2 steps 1-4).

    The fiber sits at ℓo under passive force alone: ℓ^M_AT = ℓo cos α, the passive force
    f^PE(1) cos α stretches the tendon (inverse tendon curve; a rigid tendon stays at ℓsT), and
    ℓ^P_0 = ℓ^M_AT + ℓ̃^T ℓsT.
    """
    arch = params.architecture
    lo = float(arch.optimal_fiber_length_m)
    h = _fixed_width(params)
    lat0 = math.sqrt(lo * lo - h * h)
    cos_a = lat0 / lo
    if _tendon(params) == "elastic":
        ft0 = params.curves["fiber_force_length"](1.0) * cos_a
        ltN0 = params.curves["tendon_force_length"].x_given_y(ft0)
    else:
        ltN0 = 1.0
    return lat0 + ltN0 * float(arch.tendon_slack_length_m)


def kirsch_activation(params, path_length_m: float, target_force_N: float) -> float:
    """Excitation for a nominal tendon force (spec kirsch1994 §2.2 steps 5-6).

    Closed-form static Hill equilibrium with the *uncalibrated* f^L and f^V of the parameter set
    being simulated (as the reference does for both models): the target force fixes the tendon
    length, the path length then fixes the fiber, and
    a = max((f_T/cos α − f^PE(ℓ̃^M)) / (f^L(ℓ̃^M) f^V(0)), 0). The realised force of a VEXAT
    model differs from the target (it runs with the calibrated curves).

    Parameters
    ----------
    params : MuscleParameters
    path_length_m : float
        ℓ^P_0 [m], usually :func:`kirsch_operating_point`.
    target_force_N : float
        Nominal tendon force [N], > 0.
    """
    if not (np.isfinite(target_force_N) and target_force_N > 0):
        raise ModelError(f"target_force_N = {target_force_N!r}; allowed range (0, inf) N")
    arch = params.architecture
    lo = float(arch.optimal_fiber_length_m)
    fiso = float(arch.max_isometric_force_N)
    ft1 = float(target_force_N) / fiso
    if _tendon(params) == "elastic":
        ltN1 = params.curves["tendon_force_length"].x_given_y(ft1)
    else:
        ltN1 = 1.0
    lat1 = float(path_length_m) - ltN1 * float(arch.tendon_slack_length_m)
    lce1, cos_a, _ = fiber_from_along_tendon(lat1, _fixed_width(params))
    lceN = lce1 / lo
    cv = params.curves
    num = ft1 / cos_a - cv["fiber_force_length"](lceN)
    den = cv["active_force_length"](lceN) * cv["force_velocity"](0.0)
    if num <= 0.0:
        return 0.0
    if not den > 0.0:
        raise ModelError(
            f"target_force_N = {target_force_N!r}: at path length {path_length_m!r} m the fiber "
            f"({lceN:.4g} ℓo) develops no active force, so no activation reaches the target"
        )
    return num / den


# ---- inputs -------------------------------------------------------------------------------------


def ramp(time_s, start_length_m: float, end_length_m: float, t_start_s: float, t_end_s: float):
    """Path length and velocity of a sharp ramp on a time grid (reference
    ``calcRampStateSharp``): ℓ0 before t_start, linear to ℓ1 at t_end, held after.

    Returns
    -------
    (length_m, velocity_m_per_s) : tuple of numpy.ndarray
    """
    t = np.asarray(time_s, dtype=float)
    if not t_end_s > t_start_s:
        raise ModelError(f"ramp t_end_s = {t_end_s!r} must be > t_start_s = {t_start_s!r}")
    slope = (end_length_m - start_length_m) / (t_end_s - t_start_s)
    length = np.where(
        t < t_start_s,
        start_length_m,
        np.where(t > t_end_s, end_length_m, start_length_m + slope * (t - t_start_s)),
    )
    vel = np.where((t >= t_start_s) & (t <= t_end_s), slope, 0.0)
    return length, vel


def _encode_excitation(excitation) -> tuple[np.ndarray, list[float]]:
    ex = np.zeros(_sys.EXC_SIZE)
    if isinstance(excitation, StepExcitation):
        vals = (excitation.magnitude, excitation.baseline)
        ex[:] = (
            _sys.EXC_STEP,
            excitation.magnitude,
            excitation.t_on_s,
            excitation.t_off_s,
            excitation.baseline,
        )
        breaks = [b for b in (excitation.t_on_s, excitation.t_off_s) if np.isfinite(b)]
    elif np.isscalar(excitation) and not callable(excitation):
        vals = (float(excitation),)
        ex[:] = (_sys.EXC_CONSTANT, float(excitation), 0.0, 0.0, 0.0)
        breaks = []
    else:
        raise TypeError("compiled excitation must be a float or a StepExcitation")
    for v in vals:
        if not (np.isfinite(v) and 0.0 <= v <= 1.0):
            raise ModelError(f"excitation = {v!r} is outside the allowed range [0, 1]")
    return ex, breaks


def _check_inputs(time_s, path_length_m, path_velocity_m_per_s):
    t = np.ascontiguousarray(np.asarray(time_s, dtype=float))
    lp = np.ascontiguousarray(np.asarray(path_length_m, dtype=float))
    dlp = np.ascontiguousarray(np.asarray(path_velocity_m_per_s, dtype=float))
    if t.ndim != 1 or t.size < 2:
        raise ModelError(f"time_s must be 1-D with at least 2 samples; got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ModelError("time_s must be finite and strictly increasing")
    for name, arr in (("path_length_m", lp), ("path_velocity_m_per_s", dlp)):
        if arr.shape != t.shape:
            raise ModelError(f"{name} has shape {arr.shape}; it must match time_s {t.shape}")
        if not np.all(np.isfinite(arr)):
            raise ModelError(f"{name} contains NaN or inf")
    if np.any(lp <= 0):
        raise ModelError(f"path_length_m min {lp.min()!r} m; allowed range (0, inf) m")
    return t, lp, dlp


def _system(model: str, params, tendon: str, hill_fiber_damping: float):
    if model == "vexat":
        sysm = _vx.build_vexat_system(params, tendon)
        return _sys.KIND_VEXAT, sysm, _vx.OUTPUT_NAMES
    sysm = _hill.build_hill_system(params, tendon, hill_fiber_damping)
    return _sys.KIND_HILL, sysm, _hill.OUTPUT_NAMES


def simulate(
    model: str,
    params,
    time_s,
    path_length_m,
    path_velocity_m_per_s,
    excitation: float | StepExcitation | Callable[[float], float],
    hill_fiber_damping: float = 0.1,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    max_step_s: float = 1e-3,
    method: str = "compiled",
    *,
    tendon: str | None = None,
    norm_control: bool = True,
    initial_state=None,
    max_steps: int = 5_000_000,
    scheme: str = "rodas4",
    output: str = "step",
    jacobian: str = "analytic",
) -> SimulationResult:
    """Simulate one prescribed-path trial.

    Parameters
    ----------
    model : {"vexat", "hill"}
    params : MuscleParameters
        A parameter set for that model (its ``tendon`` selects the variant unless ``tendon`` is
        given).
    time_s : array_like, shape (m,)
        Output times [s], strictly increasing; the trial runs from time_s[0] to time_s[-1].
    path_length_m, path_velocity_m_per_s : array_like, shape (m,)
        ℓ^P and ℓ̇^P sampled on time_s, each interpolated linearly in between.
    excitation : float, StepExcitation or callable
        Excitation u(t) in [0, 1]. A general callable needs ``method="scipy"``.
    hill_fiber_damping : float
        Hill fiber damping β (0.1 Kirsch ET; 0 Kirsch RT, which sets a_min = 0.001).
    rtol, atol : float
        Integrator tolerances (reference Kirsch settings 1e-6 / 1e-6).
    max_step_s : float
        Largest step [s] (reference 1 ms).
    method : {"compiled", "scipy"}
    tendon : {"elastic", "rigid"}, optional
    norm_control : bool
        Compiled path: MATLAB ``NormControl`` error norm (as the reference) or the per-component
        max norm.
    initial_state : array_like, optional
        Muscle state at time_s[0] (default: the equilibrium state).
    max_steps : int
        Compiled path: abort after this many attempted steps.
    scheme : {"rodas4", "ros23"}
        Compiled path: the stepper -- RODAS (order 4, stiffly accurate, Hairer & Wanner) or
        the Shampine-Reichelt ``ode23s`` W-method (order 2).
    output : {"step", "dense"}
        Compiled path: ``"step"`` (default) clips the steps so every output time is a step end
        (no interpolation error; every output interval costs at least ⌈Δt/max_step_s⌉ steps);
        ``"dense"`` lets the integrator step freely (max step ``max_step_s``; steps still end
        on excitation breakpoints) and evaluates the stepper's continuous extension at the
        output times (RODAS: third order, Hairer & Wanner code ``rodas``; ode23s: MATLAB
        ``ntrp23s``). The path inputs are interpolated linearly between their samples, so
        their velocity kinks at every sample time; with inputs sampled on the output grid
        (the Kirsch trials) "step" lands on every kink while "dense" steps across them, is
        rejected more often and is slower there.
    jacobian : {"analytic", "finite-difference"}
        Compiled path: the models' analytic Jacobian (default; one chain-rule pass per step,
        :mod:`vexatlab.models.jacobians`, falling back to finite differences where it is not
        defined, e.g. a Hill fiber at its length clamp) or forward differences (n + 1
        vector-field calls per step, as MATLAB's solvers do without a Jacobian function).
        ``solver["n_jacobian_finite_difference"]`` counts the finite-difference ones.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ModelError
        Bad input, no initial equilibrium, or integrator failure.
    """
    if model not in MODELS:
        raise ModelError(f"model = {model!r} is not allowed; allowed: {', '.join(MODELS)}")
    if method not in METHODS:
        raise ModelError(f"method = {method!r} is not allowed; allowed: {', '.join(METHODS)}")
    if scheme not in SCHEMES:
        raise ModelError(f"scheme = {scheme!r} is not allowed; allowed: {', '.join(SCHEMES)}")
    if output not in OUTPUTS:
        raise ModelError(f"output = {output!r} is not allowed; allowed: {', '.join(OUTPUTS)}")
    if jacobian not in JACOBIANS:
        raise ModelError(f"jacobian = {jacobian!r} is not allowed; allowed: {', '.join(JACOBIANS)}")
    for name, v, lo in (("rtol", rtol, 0.0), ("atol", atol, 0.0), ("max_step_s", max_step_s, 0.0)):
        if not (np.isfinite(v) and v > lo):
            raise ModelError(f"{name} = {v!r}; allowed range (0, inf)")
    tendon = tendon if tendon is not None else _tendon(params)
    if tendon not in ("elastic", "rigid"):
        raise ModelError(f"tendon = {tendon!r}; allowed 'elastic' or 'rigid'")
    t, lp, dlp = _check_inputs(time_s, path_length_m, path_velocity_m_per_s)
    kind, sysm, out_names = _system(model, params, tendon, hill_fiber_damping)
    callable_exc = callable(excitation) and not isinstance(excitation, StepExcitation)
    if callable_exc and method == "compiled":
        raise ModelError(
            "excitation: a general callable needs method='scipy'; the compiled integrator takes "
            "a float or a StepExcitation"
        )
    if callable_exc:
        ex, breaks = np.zeros(_sys.EXC_SIZE), []
        u0 = float(excitation(float(t[0])))
    else:
        ex, breaks = _encode_excitation(excitation)
        u0 = float(_sys.excitation_at(float(t[0]), ex))

    c, bank = sysm.constants, sysm.curves
    amin = float(c[_vx.C_AMIN] if model == "vexat" else c[_hill.H_AMIN])
    a0 = min(max(u0, amin), 1.0)
    if initial_state is None:
        if model == "vexat":
            x0 = vexat_initial_state(params, a0, lp[0], dlp[0], tendon=tendon, system=sysm)
        else:
            x0 = hill_initial_state(params, a0, lp[0], dlp[0], tendon=tendon, system=sysm)
    else:
        x0 = np.asarray(initial_state, dtype=float).reshape(-1)
        if x0.shape != (sysm.n_states,):
            raise ModelError(f"initial_state has shape {x0.shape}; expected ({sysm.n_states},)")
    y0 = np.concatenate([[a0], x0])
    n_out = len(out_names)
    wall0 = time.perf_counter()
    if method == "compiled":
        y_out = np.empty((t.size, y0.size))
        stats = np.zeros(5, dtype=np.int64)
        y_state = np.empty(y0.size)
        brk = np.array(sorted(b for b in breaks if t[0] < b < t[-1]), dtype=float)
        status, t_reached = _ros.integrate(
            kind,
            y0,
            t,
            brk,
            c,
            bank,
            t,
            lp,
            dlp,
            ex,
            float(rtol),
            float(atol),
            float(max_step_s),
            bool(norm_control),
            int(max_steps),
            n_out,
            y_out,
            stats,
            _SCHEME_CODES[scheme],
            y_state,
            _ros.OUTPUT_DENSE if output == "dense" else _ros.OUTPUT_STEP,
            _ros.JACOBIAN_ANALYTIC if jacobian == "analytic" else _ros.JACOBIAN_FD,
        )
        if status != _ros.STATUS_OK:
            why = {
                _ros.STATUS_STEP_TOO_SMALL: "step size underflow",
                _ros.STATUS_NOT_FINITE: "non-finite state",
                _ros.STATUS_MAX_STEPS: f"more than {max_steps} steps",
                _ros.STATUS_SINGULAR: "singular iteration matrix",
            }.get(status, f"status {status}")
            names = ("activation", *STATE_NAMES[(model, tendon)])
            state = ", ".join(f"{k} = {v:.9g}" for k, v in zip(names, y_state, strict=True))
            raise ModelError(
                f"{model} {tendon}-tendon integration failed at t = {t_reached:.6g} s ({why}); "
                f"state at that time: {state}"
            )
        solver = {
            "method": "compiled",
            "scheme": _SCHEME_NAMES[scheme],
            "n_steps": int(stats[0]),
            "n_rejected": int(stats[1]),
            "n_rhs": int(stats[2]),
            "n_jacobian": int(stats[3]),
            "n_jacobian_finite_difference": int(stats[4]),
            "jacobian": jacobian,
            "norm_control": bool(norm_control),
            "output": output,
        }
    else:
        y_out, solver = _scipy_integrate(
            kind,
            y0,
            t,
            c,
            bank,
            lp,
            dlp,
            ex,
            excitation if callable_exc else None,
            rtol,
            atol,
            max_step_s,
            n_out,
        )
    wall = time.perf_counter() - wall0
    solver.update(
        rtol=float(rtol), atol=float(atol), max_step_s=float(max_step_s), wall_time_s=wall
    )
    table = np.empty((t.size, n_out))
    extra = np.empty((t.size, 4))
    if callable_exc:
        for k in range(t.size):
            ex_k = np.array([_sys.EXC_CONSTANT, float(excitation(float(t[k]))), 0, 0, 0])
            _ros.evaluate_outputs(
                kind,
                t[k : k + 1],
                y_out[k : k + 1],
                c,
                bank,
                t,
                lp,
                dlp,
                ex_k,
                n_out,
                table[k : k + 1],
                extra[k : k + 1],
            )
    else:
        _ros.evaluate_outputs(kind, t, y_out, c, bank, t, lp, dlp, ex, n_out, table, extra)
    outputs = {name: table[:, i].copy() for i, name in enumerate(out_names)}
    outputs["activation"] = extra[:, 0].copy()
    return SimulationResult(
        model=model,
        tendon=tendon,
        time_s=t,
        path_length_m=extra[:, 2].copy(),
        path_velocity_m_per_s=extra[:, 3].copy(),
        excitation=extra[:, 1].copy(),
        activation=extra[:, 0].copy(),
        states=y_out[:, 1:].copy(),
        state_names=STATE_NAMES[(model, tendon)],
        outputs=outputs,
        solver=solver,
    )


def _scipy_integrate(kind, y0, t, c, bank, lp, dlp, ex, exc_fun, rtol, atol, max_step, n_out):
    """The oracle: scipy Radau on the same compiled vector field."""
    from scipy.integrate import solve_ivp

    out = np.empty(n_out)
    nfev = [0]

    def fun(tt, y):
        dy = np.empty_like(y)
        exk = ex
        if exc_fun is not None:
            exk = np.array([_sys.EXC_CONSTANT, float(exc_fun(tt)), 0.0, 0.0, 0.0])
        _sys.system_rhs(kind, float(tt), np.ascontiguousarray(y), c, bank, t, lp, dlp, exk, dy, out)
        nfev[0] += 1
        return dy

    sol = solve_ivp(
        fun,
        (float(t[0]), float(t[-1])),
        y0,
        method="Radau",
        t_eval=t,
        rtol=rtol,
        atol=atol,
        max_step=max_step,
    )
    if not sol.success or sol.y.shape[1] != t.size:
        raise ModelError(f"scipy Radau integration failed: {sol.message}")
    return np.ascontiguousarray(sol.y.T), {
        "method": "scipy",
        "scheme": "scipy.integrate.solve_ivp Radau IIA (order 5)",
        "n_output_times": int(sol.t.size),
        "n_rhs": int(sol.nfev),
        "n_jacobian": int(sol.njev),
        "n_lu": int(sol.nlu),
    }


__all__ = [
    "SimulationResult",
    "StepExcitation",
    "kirsch_activation",
    "kirsch_operating_point",
    "ramp",
    "simulate",
]


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every kernel a simulation uses.

    Runs a 20-sample isometric hold of each model × tendon variant of the cat soleus presets
    (the integrator is one compiled function for every model, scheme and option; the models'
    initialisation kernels are separate). A study calls this once in its main process before
    starting worker processes (:func:`vexatlab.study.run_trials`), so that on a fresh install
    the kernels are compiled once rather than by every worker at the same time; with a warm
    cache it takes about a second.
    """
    from vexatlab.presets import cat_soleus

    t = np.linspace(0.0, 0.019, 20)
    for model in MODELS:
        for tendon in ("elastic", "rigid"):
            p = cat_soleus(tendon=tendon, model=model)
            lp = np.full_like(t, kirsch_operating_point(p))
            simulate(model, p, t, lp, np.zeros_like(t), 0.2)
