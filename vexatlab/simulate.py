"""Prescribed-length, prescribed-excitation simulation of one musculotendon trial.

:func:`simulate` integrates any registered model (:mod:`vexatlab.models.registry`: VEXAT,
Hill, spring-damper, ...; elastic or rigid tendon where the model has one) driven by a
sampled path length ℓ^P(t) and a separately sampled path velocity ℓ̇^P(t) (each interpolated
linearly, as the reference's ``calcOffsetWaveform`` does) and an excitation (constant, a step, or
any callable with the scipy path). The initial state is the model's equilibrium at t₀
(the model's :meth:`~vexatlab.models.contract.Model.initial_state`), with the activation
starting at the excitation u(t₀).

Two integrators run the *same* compiled vector field:

* ``method="compiled"`` (default): the numba RODAS order-4 Rosenbrock method of
  :mod:`vexatlab.simulation.rosenbrock` (``scheme="ros23"`` selects MATLAB ``ode23s``'s
  second-order scheme), with the reference settings rtol = atol = 1e-6, max step 1 ms and the
  MATLAB ``NormControl`` error norm;
* ``method="scipy"``: :func:`scipy.integrate.solve_ivp` with ``Radau`` -- slow and obviously
  correct; with tight tolerances it is the oracle the tests check the fast path against.

:func:`kirsch_operating_point` and :func:`kirsch_activation` (from :mod:`vexatlab.protocols`)
give the Kirsch et al. (1994) operating point and excitation of spec kirsch1994 §2.2.

References
----------
Millard, M., Franklin, D. W., & Herzog, W. (2023). eLife 12:RP88344.
Kirsch, R. F., Boskov, D., & Rymer, W. Z. (1994). IEEE Trans. Biomed. Eng. 41(8):758-770.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vexatlab.models import ModelError, registry
from vexatlab.protocols import StepExcitation, kirsch_activation, kirsch_operating_point, ramp
from vexatlab.simulation import rosenbrock as _ros
from vexatlab.simulation import system as _sys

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


@dataclass
class SimulationResult:
    """One simulated trial.

    Attributes
    ----------
    model, tendon : str
    time_s : numpy.ndarray
        Output times [s].
    path_length_m, path_velocity_m_per_s, excitation, activation : numpy.ndarray
        Inputs and the (clamped) activation at the output times (for a model without
        activation dynamics: the clamped excitation).
    states : numpy.ndarray, shape (n_times, n_states)
        Model states (activation excluded), columns named by ``state_names``.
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


def build_problem(
    model: str,
    params,
    time_s,
    path_length_m,
    path_velocity_m_per_s,
    excitation: float | StepExcitation = 0.0,
    *,
    tendon: str | None = None,
    model_options: Mapping[str, float] | None = None,
):
    """The compiled problem of one trial (for the simulator and for tests of its kernels).

    Returns
    -------
    (problem, packed) : (vexatlab.simulation.system.Problem, vexatlab.models.contract.PackedModel)
    """
    spec = registry.get(model)
    # a model without a compiled kernel is refused here, before any step
    dispatch = registry.dispatch(model)
    tendon = tendon if tendon is not None else getattr(params, "tendon", spec.tendons[0])
    try:
        spec.check_parameters(params, tendon)
        packed = spec.pack(params, tendon, **dict(model_options or {}))
    except ValueError as exc:
        raise ModelError(str(exc)) from None
    t, lp, dlp = _check_inputs(time_s, path_length_m, path_velocity_m_per_s)
    ex, breaks = _encode_excitation(excitation)
    brk = np.array(sorted(b for b in breaks if t[0] < b < t[-1]), dtype=float)
    act = packed.activation
    problem = _sys.Problem(
        kind=dispatch.kind,
        offset=1 if packed.has_activation_state else 0,
        tau_act_s=act.activation_time_constant_s if act is not None else 1.0,
        tau_deact_s=act.deactivation_time_constant_s if act is not None else 1.0,
        min_activation=act.minimum_activation if act is not None else 0.0,
        constants=np.ascontiguousarray(packed.constants, dtype=np.float64),
        curves=np.ascontiguousarray(packed.curves, dtype=np.float64),
        input_time_s=t,
        path_length_m=lp,
        path_velocity_m_per_s=dlp,
        excitation=ex,
        breaks_s=brk,
        n_outputs=len(spec.output_names),
        activation_rule=int(act.rule) if act is not None else 0,
        activation_smoothing=float(act.smoothing) if act is not None else 0.0,
        evaluate_address=dispatch.evaluate_address,
        jacobian_address=dispatch.jacobian_address,
        cache_size=registry.cache_size(),
    )
    return problem, packed


def simulate(
    model: str,
    params,
    time_s,
    path_length_m,
    path_velocity_m_per_s,
    excitation: float | StepExcitation | Callable[[float], float],
    hill_fiber_damping: float | None = None,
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
    model : str
        A registered model name (:func:`vexatlab.models.registry.names`).
    params
        A parameter set of that model's schema (its ``tendon`` selects the variant unless
        ``tendon`` is given).
    time_s : array_like, shape (m,)
        Output times [s], strictly increasing; the trial runs from time_s[0] to time_s[-1].
    path_length_m, path_velocity_m_per_s : array_like, shape (m,)
        ℓ^P and ℓ̇^P sampled on time_s, each interpolated linearly in between.
    excitation : float, StepExcitation or callable
        Excitation u(t) in [0, 1]. A general callable needs ``method="scipy"``.
    hill_fiber_damping : float, optional
        Hill fiber damping β (0.1 Kirsch ET; 0 Kirsch RT, which sets a_min = 0.001); passed to
        every model that has a ``fiber_damping`` option (see ``Model.options``). Default: the
        model's default option (Hill 0.1), or, for an OpenSim muscle (a Hill set with an
        ``[opensim]`` table), its own ``fiber_damping``; a different value for such a set is a
        ``ModelError``, not silently replaced.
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
        Model state at time_s[0] (default: the model's equilibrium state).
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
    for name, value, allowed in (
        ("method", method, METHODS),
        ("scheme", scheme, SCHEMES),
        ("output", output, OUTPUTS),
        ("jacobian", jacobian, JACOBIANS),
    ):
        if value not in allowed:
            raise ModelError(f"{name} = {value!r} is not allowed; allowed: {', '.join(allowed)}")
    for name, v in (("rtol", rtol), ("atol", atol), ("max_step_s", max_step_s)):
        if not (np.isfinite(v) and v > 0.0):
            raise ModelError(f"{name} = {v!r}; allowed range (0, inf)")
    spec = registry.get(model)
    tendon = tendon if tendon is not None else getattr(params, "tendon", spec.tendons[0])
    callable_exc = callable(excitation) and not isinstance(excitation, StepExcitation)
    if callable_exc and method == "compiled":
        raise ModelError(
            "excitation: a general callable needs method='scipy'; the compiled integrator takes "
            "a float or a StepExcitation"
        )
    options = (
        {"fiber_damping": hill_fiber_damping}
        if "fiber_damping" in spec.options and hill_fiber_damping is not None
        else {}
    )
    problem, packed = build_problem(
        model, params, time_s, path_length_m, path_velocity_m_per_s,
        0.0 if callable_exc else excitation, tendon=tendon, model_options=options,
    )  # fmt: skip
    has_activation = packed.has_activation_state
    y0 = _initial_value(spec, params, problem, packed, tendon, excitation, initial_state)
    t = problem.input_time_s
    state_names = spec.state_names(tendon)
    wall0 = time.perf_counter()
    if y0.size == 0 or (method == "compiled" and _at_rest(problem, y0)):
        # nothing to integrate: no states at all, or an activation at rest under a constant
        # excitation as the only state (a Rosenbrock step would return it unchanged)
        y_out = np.repeat(y0[None, :], t.size, axis=0)
        solver = {
            "method": method,
            "scheme": _SCHEME_NAMES[scheme] if method == "compiled" else "scipy Radau",
            "integration_skipped": "the state is constant (no states, or an activation at rest)",
            "n_steps": 0,
            "n_rejected": 0,
            "n_rhs": 0 if y0.size == 0 else 1,
            "n_jacobian": 0,
            "n_jacobian_finite_difference": 0,
            "jacobian": jacobian,
            "norm_control": bool(norm_control),
            "output": output,
        }
    elif method == "compiled":
        opts = _ros.Options(
            rtol=float(rtol),
            atol=float(atol),
            max_step_s=float(max_step_s),
            norm_control=bool(norm_control),
            max_steps=int(max_steps),
            scheme=_SCHEME_CODES[scheme],
            output_mode=_ros.OUTPUT_DENSE if output == "dense" else _ros.OUTPUT_STEP,
            jacobian_mode=_ros.JACOBIAN_ANALYTIC if jacobian == "analytic" else _ros.JACOBIAN_FD,
        )
        sol = _ros.solve(problem, opts, y0, t)
        if not sol.ok:
            why = sol.message
            if sol.status == _ros.STATUS_MAX_STEPS:
                why = f"more than {max_steps} steps"
            names = (("activation",) if has_activation else ()) + state_names
            state = ", ".join(f"{k} = {v:.9g}" for k, v in zip(names, sol.last_state, strict=True))
            raise ModelError(
                f"{model} {tendon}-tendon integration failed at t = {sol.t_reached_s:.6g} s "
                f"({why}); state at that time: {state}"
            )
        y_out = sol.states
        solver = {
            "method": "compiled",
            "scheme": _SCHEME_NAMES[scheme],
            "n_steps": sol.n_steps,
            "n_rejected": sol.n_rejected,
            "n_rhs": sol.n_rhs,
            "n_jacobian": sol.n_jacobian,
            "n_jacobian_finite_difference": sol.n_jacobian_finite_difference,
            "jacobian": jacobian,
            "norm_control": bool(norm_control),
            "output": output,
        }
    else:
        y_out, solver = _scipy_integrate(
            problem, y0, excitation if callable_exc else None, rtol, atol, max_step_s
        )
    wall = time.perf_counter() - wall0
    solver.update(
        rtol=float(rtol), atol=float(atol), max_step_s=float(max_step_s), wall_time_s=wall
    )
    n_out = problem.n_outputs
    table = np.empty((t.size, n_out))
    extra = np.empty((t.size, 4))
    if callable_exc:
        for k in range(t.size):
            ex_k = np.array([_sys.EXC_CONSTANT, float(excitation(float(t[k]))), 0, 0, 0])
            _ros.evaluate_outputs(
                problem._replace(excitation=ex_k), t[k : k + 1], y_out[k : k + 1],
                table[k : k + 1], extra[k : k + 1],
            )  # fmt: skip
    else:
        _ros.evaluate_outputs(problem, t, y_out, table, extra)
    outputs = {name: table[:, i].copy() for i, name in enumerate(spec.output_names)}
    outputs["activation"] = extra[:, 0].copy()
    first = 1 if has_activation else 0
    return SimulationResult(
        model=model,
        tendon=tendon,
        time_s=t,
        path_length_m=extra[:, 2].copy(),
        path_velocity_m_per_s=extra[:, 3].copy(),
        excitation=extra[:, 1].copy(),
        activation=extra[:, 0].copy(),
        states=y_out[:, first:].copy(),
        state_names=state_names,
        outputs=outputs,
        solver=solver,
    )


def _initial_value(spec, params, problem, packed, tendon, excitation, initial_state) -> np.ndarray:
    """The state y(t₀) of a trial: [a₀, model states] with activation dynamics, else the model
    states; a₀ is the excitation at t₀ clamped to [a_min, 1], and the model states are
    ``initial_state`` or else the model's equilibrium at t₀."""
    t0 = float(problem.input_time_s[0])
    if callable(excitation) and not isinstance(excitation, StepExcitation):
        u0 = float(excitation(t0))
    else:
        u0 = float(_sys.excitation_at(t0, problem.excitation))
    a0 = min(max(u0, problem.min_activation), 1.0)
    if initial_state is None:
        x0 = spec.initial_state(
            params, packed, a0, float(problem.path_length_m[0]),
            float(problem.path_velocity_m_per_s[0]), tendon,
        )  # fmt: skip
    else:
        x0 = np.asarray(initial_state, dtype=float).reshape(-1)
        if x0.shape != (packed.n_states,):
            raise ModelError(f"initial_state has shape {x0.shape}; expected ({packed.n_states},)")
    return np.concatenate([[a0], x0]) if packed.has_activation_state else np.asarray(x0, float)


def _at_rest(problem, y0: np.ndarray) -> bool:
    """Whether the activation is the only state, the excitation is constant and ȧ(t₀) = 0."""
    if not (problem.offset == 1 and y0.size == 1 and problem.breaks_s.size == 0):
        return False
    if problem.excitation[0] != _sys.EXC_CONSTANT:
        return False
    dy = np.empty(1)
    _sys.system_rhs(problem, float(problem.input_time_s[0]), y0.copy(), dy,
                    np.empty(problem.n_outputs))  # fmt: skip
    return dy[0] == 0.0


def _scipy_integrate(problem, y0, exc_fun, rtol, atol, max_step):
    """The oracle: scipy Radau on the same compiled vector field."""
    from scipy.integrate import solve_ivp

    t = problem.input_time_s
    out = np.empty(problem.n_outputs)

    def fun(tt, y):
        dy = np.empty_like(y)
        p = problem
        if exc_fun is not None:
            p = problem._replace(
                excitation=np.array([_sys.EXC_CONSTANT, float(exc_fun(tt)), 0.0, 0.0, 0.0])
            )
        _sys.system_rhs(p, float(tt), np.ascontiguousarray(y), dy, out)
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


def for_tendon(params: Any, tendon: str) -> tuple[Any, str | None]:
    """(the set for ``tendon``, the tendon the set states when it is another, else None).

    A set that states its tendon (a ``tendon`` field: the VEXAT/Hill ``[muscle]`` sets, De
    Groote's) is rewritten to the tendon that runs, every other value kept, so that what a
    trial records of its parameters is what ran (the simulator itself runs the ``tendon`` it
    is given). A set without a ``tendon`` field is returned as it is.
    """
    stated = getattr(params, "tendon", None)
    if stated is None or stated == tendon:
        return params, None
    return params.replace(tendon=tendon), stated


__all__ = [
    "COMPILE_EXPECTED_S",
    "SimulationResult",
    "StepExcitation",
    "announce_compile",
    "build_problem",
    "for_tendon",
    "kernels_cached",
    "kirsch_activation",
    "kirsch_operating_point",
    "ramp",
    "simulate",
    "warm_up",
]


#: Wall time of a compile of every kernel on a fresh install [s]: 76 s measured
#: (``vexatlab study kirsch1994 --quick --models hill --jobs 2`` in a fresh worktree, 2 cores
#: shared with other work, load ~5.7, the compile helper on; issue 27 reports 69 s). Only
#: for the message before the compile (:func:`announce_compile`).
COMPILE_EXPECTED_S = 75.0


def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds every shared kernel, fresh (index present, of
    this numba, stamped with the source file's current time and size): False when the next
    simulation will compile them (a fresh install or a changed source file). Reads the cache
    indexes only (~1 ms); numba's cache internals changing answers False."""
    try:
        kernels = [k for _, k, _ in _ros.shared_kernel_signatures()] + [_ros.integrate]
        return all(bool(k._cache._cache_file._load_index()) for k in kernels)
    except Exception:  # noqa: BLE001 - a guess for a message: never stop a run over it
        return False


def announce_compile() -> bool:
    """Say, before it starts, that the kernels will be compiled and for how long (via
    :func:`vexatlab.progress.note`: stderr unless ``--quiet``, and the log); True if so."""
    from vexatlab import progress

    if kernels_cached():
        return False
    progress.note(
        f"compiling the numerical kernels: expected ~{COMPILE_EXPECTED_S:.0f} s on 2 cores "
        "(once after an install or a code change; cached for later runs)"
    )
    return True


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every kernel a simulation uses.

    When they are not in the cache, it says so before it starts (:func:`announce_compile`),
    and how long it took when done; the running progress lines name the compile.

    Runs a 20-sample isometric hold of every registered model and tendon variant on its
    default parameters (the integrator is one compiled function for every model, scheme and
    option; the models' initialisation kernels are separate). A study calls this once in its
    main process before starting worker processes (:func:`vexatlab.study.run_trials`), so that
    on a fresh install the kernels are compiled once rather than by every worker at the same
    time; with a warm cache it takes about a second.

    On more than one core the compile is split in two
    (:func:`vexatlab.simulation.rosenbrock.compile_shared_kernels` names the parts): a forked
    helper process compiles the vector field (every model's ``evaluate`` kernel) and then the
    steppers, while this process builds the default parameter sets and operating points (the
    curve kernels), compiles the analytic Jacobian and the step control, finds every trial's
    initial state (the models' initialisation kernels) and, once the helper has the vector
    field in the cache, the output kernels. It then waits for the helper and compiles the
    integrator, which finds all of these in the cache. ``VEXATLAB_COMPILE_HELPER=0`` compiles
    everything here, one after another (the compiled code is the same).
    """
    from vexatlab import progress

    compiling = announce_compile()
    t0 = time.perf_counter()
    with progress.phase(f"compiling the kernels, ~{COMPILE_EXPECTED_S:.0f} s expected"
                        if compiling else "loading the kernels"):  # fmt: skip
        _warm_up()
    if compiling:
        progress.note(f"compiled the numerical kernels in {time.perf_counter() - t0:.0f} s "
                      "(cached for later runs)")  # fmt: skip


def _warm_up() -> None:
    from vexatlab.protocols import operating_point

    helper, vector_field_ready = _start_compile_helper()
    t = np.linspace(0.0, 0.019, 20)
    cases = []
    try:
        for spec in registry.MODELS:
            for tendon in spec.tendons:
                p = spec.default_parameters(tendon)
                op = operating_point(spec.name, p, tendon, 5.0)
                cases.append((spec.name, p, tendon, op))
        if helper is not None:
            _ros.compile_shared_kernels(("jacobian", "step-control"))
            for name, p, tendon, op in cases:
                problem, packed = build_problem(name, p, t, np.full_like(t, op.path_length_m),
                                                np.zeros_like(t), op.excitation, tendon=tendon)
                _initial_value(registry.get(name), p, problem, packed, tendon, op.excitation,
                               None)  # fmt: skip
            # the output kernels call the vector field: compiled here before the helper has
            # it in the cache, they would compile it a second time
            while not vector_field_ready.wait(0.1):
                if not helper.is_alive():
                    break
            _ros.compile_shared_kernels(("outputs",))
    except BaseException:
        if helper is not None:
            helper.terminate()
        raise
    finally:
        if helper is not None:
            helper.join()
    for name, p, tendon, op in cases:
        lp = np.full_like(t, op.path_length_m)
        simulate(name, p, t, lp, np.zeros_like(t), op.excitation, tendon=tendon)


def _compile_vector_field_and_steppers(vector_field_ready, parent_pid: int) -> None:
    """The helper's share of :func:`warm_up`: the vector field, then (``vector_field_ready``
    set: it is in the cache) the steppers. It ends with its parent (which may hold an output
    folder's lock, shared with this forked helper)."""
    from vexatlab._io import die_with_parent

    die_with_parent(parent_pid)
    _ros.compile_shared_kernels(("vector-field",))
    vector_field_ready.set()
    _ros.compile_shared_kernels(("steppers",))


def _start_compile_helper():
    """A started helper process running :func:`_compile_vector_field_and_steppers` and its
    event, or (None, None) on one core, without ``fork``, in a daemonic process -- a Dask or
    process-pool worker, which may not have children -- when it cannot start, or when
    ``VEXATLAB_COMPILE_HELPER=0``. Its failure costs only time: whatever it did not compile,
    the integrator compiles when it is first called."""
    import multiprocessing
    import os

    if os.environ.get("VEXATLAB_COMPILE_HELPER", "1") == "0" or (os.cpu_count() or 1) < 2:
        return None, None
    if "fork" not in multiprocessing.get_all_start_methods():
        return None, None
    if multiprocessing.current_process().daemon:
        return None, None
    ctx = multiprocessing.get_context("fork")
    vector_field_ready = ctx.Event()
    proc = ctx.Process(
        target=_compile_vector_field_and_steppers,
        args=(vector_field_ready, os.getpid()),
        name="vexatlab-compile",
        daemon=True,
    )
    try:
        proc.start()
    except (OSError, AssertionError):
        return None, None
    return proc, vector_field_ready
