"""The conformance suite every model passes (``vexatlab models check NAME|PATH.py``).

Each check runs the model through the same compiled vector field the simulator uses
(:mod:`vexatlab.simulation.system`, so a plugin model is checked through its C callbacks) and
returns one :class:`CheckResult`:

``contract``
    The contract's class attributes, the required outputs, lower-snake-case state and output
    names (those without a unit suffix are dimensionless, and counted), parameter checks and a
    TOML round trip of the default set (:func:`vexatlab.models.registry.load_parameters`).
``initial-residual``
    At every tendon's operating point (:data:`TARGET_FORCE_N`) with the path held still, the
    model's initial state has ``|dx/dt| * HOLD_S <= STATE_TOL * max(1, |x|)`` for every state.
``jacobian``
    The analytic ∂f/∂y and ∂f/∂t (:func:`~vexatlab.simulation.system.system_jacobian`) against
    central differences of the vector field at states of a random stretch, for the default set
    and random sets inside the parameter schema's declared ``RANGES``; worst error relative to
    each row's largest entry below :data:`JACOBIAN_TOL`.
``hold-drift``
    The path held still at the operating point's constant excitation for :data:`HOLD_S`: the
    force and the states stay where they started (:data:`DRIFT_TOL`).
``finite-outputs``
    Every output finite over a sinusoidal stretch, for the default set, the presets and random
    sets inside the declared ranges.
``determinism``
    Two runs of the same random-stretch trial give identical bytes (states and outputs).
``passivity``
    A model without activation dynamics absorbs non-negative energy ∮ F dℓ^P over a sinusoidal
    stretch cycle (after two settling cycles); models with activation are skipped.
"""

from __future__ import annotations

import math
import re
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Target force of the operating points the checks run at [N] (the Kirsch study's middle).
TARGET_FORCE_N = 5.0
#: Held-path duration of the drift and initial-residual checks [s].
HOLD_S = 0.2
#: Largest state change over HOLD_S at the initial state, relative to max(1, |x|).
STATE_TOL = 1e-6
#: Largest force drift over HOLD_S, relative to max(1 N, |F|).
DRIFT_TOL = 1e-6
#: Largest analytic-vs-central-difference Jacobian error, relative to each row's largest entry.
JACOBIAN_TOL = 1e-5
#: Random parameter sets drawn inside the declared ranges (besides the defaults and presets).
N_RANDOM_SETS = 4
REQUIRED_OUTPUTS = (
    "tendon_force_N",
    "musculotendon_stiffness_N_per_m",
    "musculotendon_damping_Ns_per_m",
)
_NAME = re.compile(r"^[a-z0-9]+(-[a-z0-9]+)*$")
_QUANTITY = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class CheckResult:
    """One check: its name, ``"pass"``, ``"fail"`` or ``"skip"``, and what it measured."""

    check: str
    status: str
    detail: str

    def line(self) -> str:
        """``PASS check: detail`` (the command's output line)."""
        return f"{self.status.upper():4s} {self.check}: {self.detail}"


def run_checks(name: str, seed: int = 0) -> list[CheckResult]:
    """Every check of the registered model ``name`` (a failing check never stops the others)."""
    checks: tuple[tuple[str, Callable[[Any, np.random.Generator], str | None]], ...] = (
        ("contract", _check_contract),
        ("initial-residual", _check_initial_residual),
        ("jacobian", _check_jacobian),
        ("hold-drift", _check_hold_drift),
        ("finite-outputs", _check_finite_outputs),
        ("determinism", _check_determinism),
        ("passivity", _check_passivity),
    )
    from vexatlab.models import registry

    model = registry.get(name)
    results = []
    for check, fun in checks:
        rng = np.random.default_rng(seed)
        try:
            detail = fun(model, rng)
        except _Skip as skip:
            results.append(CheckResult(check, "skip", str(skip)))
        except Exception as exc:  # noqa: BLE001 - a check that raises has failed
            message = f"{type(exc).__name__}: {exc}".replace("\n", " ")
            results.append(CheckResult(check, "fail", message))
        else:
            results.append(CheckResult(check, "pass", detail or "ok"))
    return results


class _Skip(Exception):
    """A check that does not apply to this model."""


class _Failed(AssertionError):
    """A check's measured value outside its tolerance."""


# ---- parameter sets and trials -------------------------------------------------------------
def _declared_ranges(model) -> tuple:
    return tuple(getattr(model.parameter_type, "RANGES", ()) or ())


def _random_set(model, tendon: str, rng: np.random.Generator) -> Any:
    """The default set with every field of the schema's ``RANGES`` drawn inside its range
    (log-uniform over the top three decades of a positive range, else uniform)."""
    params = model.default_parameters(tendon)
    changes = {}
    for key, lo, _lo_open, hi, _hi_open in _declared_ranges(model):
        if not (math.isfinite(hi) and math.isfinite(lo)) and lo >= 0.0:
            hi = 1e3 * max(abs(getattr(params, key)), 1.0) if not math.isfinite(hi) else hi
        if lo >= 0.0 and hi > 0.0:
            lo_eff = max(lo, hi * 1e-3)
            changes[key] = float(math.exp(rng.uniform(math.log(lo_eff), math.log(hi))))
        elif math.isfinite(lo) and math.isfinite(hi):
            changes[key] = float(rng.uniform(lo, hi))
    return params.replace(**changes) if changes else params


def _parameter_sets(model, tendon: str, rng: np.random.Generator) -> list[tuple[str, Any]]:
    sets = [("default", model.default_parameters(tendon))]
    for preset, factory in dict(model.presets).items():
        p = factory()
        if getattr(p, "tendon", tendon) == tendon:
            sets.append((f"preset {preset}", p))
    if _declared_ranges(model):
        sets += [(f"random set {i}", _random_set(model, tendon, rng)) for i in range(N_RANDOM_SETS)]
    return sets


def _stretch(lp0: float, rng: np.random.Generator | None, n: int = 601, fs_hz: float = 1000.0):
    """A sum-of-sines stretch (random phases; 1 % of the path length) or, with ``rng`` None, a
    10 Hz sine; sampled at ``fs_hz``."""
    t = np.arange(n) / fs_hz
    amp = 0.01 * lp0
    if rng is None:
        w = 2 * np.pi * 10.0
        return t, lp0 + amp * np.sin(w * t), amp * w * np.cos(w * t)
    freqs = np.array([3.0, 7.0, 13.0, 29.0])
    phase = rng.uniform(0.0, 2 * np.pi, freqs.size)
    w = 2 * np.pi * freqs[:, None]
    lp = lp0 + amp / freqs.size * np.sum(np.sin(w * t + phase[:, None]), axis=0)
    dlp = amp / freqs.size * np.sum(w * np.cos(w * t + phase[:, None]), axis=0)
    return t, lp, dlp


def _simulate(model, params, tendon, t, lp, dlp, excitation):
    from vexatlab.simulate import simulate

    return simulate(model.name, params, t, lp, dlp, excitation, tendon=tendon)


def _operating_point(model, params, tendon):
    op = model.operating_point(params, tendon, TARGET_FORCE_N)
    return float(op.path_length_m), float(op.excitation)


# ---- the checks ----------------------------------------------------------------------------
def _check_contract(model, rng) -> str:
    from vexatlab.models import registry
    from vexatlab.models.contract import unit_of

    problems = []
    if not _NAME.match(str(getattr(model, "name", ""))):
        problems.append(f"name = {model.name!r} is not lower case with hyphens")
    for attr in ("title", "description"):
        if not isinstance(getattr(model, attr, None), str) or not getattr(model, attr):
            problems.append(f"{attr} is not a non-empty string")
    if not model.tendons or not set(model.tendons) <= {"elastic", "rigid"}:
        problems.append(f"tendons = {model.tendons!r}; allowed a subset of elastic, rigid")
    missing = [o for o in REQUIRED_OUTPUTS if o not in model.output_names]
    if missing:
        problems.append(f"output_names lacks {', '.join(missing)}")
    names = list(model.output_names) + [s for t in model.tendons for s in model.state_names(t)]
    bad = [n for n in names if not _QUANTITY.match(n)]
    if bad:
        problems.append(f"names that are not identifiers: {bad}")
    if len(set(model.output_names)) != len(model.output_names):
        problems.append("output_names has duplicates")
    if int(model.cache_size) < 0:
        problems.append(f"cache_size = {model.cache_size!r} < 0")
    n_states = {}
    for tendon in model.tendons:
        params = model.default_parameters(tendon)
        model.check_parameters(params, tendon)
        packed = model.pack(params, tendon)
        n_states[tendon] = packed.n_states
        if packed.n_states != len(model.state_names(tendon)):
            problems.append(f"{tendon}: pack() gives {packed.n_states} states, state_names "
                            f"{len(model.state_names(tendon))}")  # fmt: skip
        if packed.has_activation_state != bool(model.has_activation_dynamics):
            problems.append(f"{tendon}: has_activation_dynamics disagrees with pack()")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "params.toml"
            params.to_toml(path)
            again = registry.load_parameters(path)
        if again != params:
            problems.append(f"{tendon}: the default set does not survive a TOML round trip")
    if problems:
        raise _Failed("; ".join(problems))
    dimensionless = [n for n in names if not unit_of(n)]
    return (f"{len(model.output_names)} outputs, states {n_states}, required outputs present, "
            f"TOML round trip exact; {len(set(dimensionless))} dimensionless name(s)")  # fmt: skip


def _initial_state_rates(model, params, tendon):
    """(state names, initial state, its derivative) at the operating point, path held still."""
    from vexatlab.simulate import _initial_value, build_problem
    from vexatlab.simulation.system import system_rhs

    lp0, u = _operating_point(model, params, tendon)
    t = np.array([0.0, HOLD_S])
    problem, packed = build_problem(model.name, params, t, np.full(2, lp0), np.zeros(2), u,
                                    tendon=tendon)  # fmt: skip
    y0 = _initial_value(model, params, problem, packed, tendon, u, None)
    dy = np.empty_like(y0)
    system_rhs(problem, 0.0, y0.copy(), dy, np.empty(problem.n_outputs))
    names = (("activation",) if packed.has_activation_state else ()) + model.state_names(tendon)
    return names, y0, dy


def _check_initial_residual(model, rng) -> str:
    worst, where = 0.0, ""
    for tendon in model.tendons:
        names, y0, dy = _initial_state_rates(model, model.default_parameters(tendon), tendon)
        if y0.size == 0:
            continue
        rel = np.abs(dy) * HOLD_S / np.maximum(1.0, np.abs(y0))
        i = int(np.argmax(rel))
        if rel[i] > worst:
            worst, where = float(rel[i]), f"{tendon} {names[i]}"
    if worst > STATE_TOL:
        raise _Failed(f"|dx/dt| * {HOLD_S} s = {worst:.3g} (relative) at {where}; allowed "
                      f"{STATE_TOL:g}")  # fmt: skip
    return f"worst |dx/dt| * {HOLD_S} s = {worst:.3g} (relative{', ' + where if where else ''})"


def _check_jacobian(model, rng) -> str:
    if not model.has_analytic_jacobian:
        raise _Skip("the model declares no analytic Jacobian (finite differences are used)")
    from vexatlab.simulate import build_problem
    from vexatlab.simulation.system import NO_OUTPUTS, system_eval, system_jacobian

    worst, n_points, n_fallback, where = 0.0, 0, 0, ""
    for tendon in model.tendons:
        for label, params in _parameter_sets(model, tendon, rng)[:3]:
            lp0, u = _operating_point(model, params, tendon)
            t, lp, dlp = _stretch(lp0, rng)
            sim = _simulate(model, params, tendon, t, lp, dlp, u)
            y_all = (
                np.column_stack(
                    ([sim.activation] if model.has_activation_dynamics else []) + [sim.states]
                )
                if sim.states.size or model.has_activation_dynamics
                else np.zeros((t.size, 0))
            )
            off = 1 if model.has_activation_dynamics else 0
            if y_all.shape[1] <= off:
                continue  # the activation is the only state (not the model's)
            for k in rng.choice(np.arange(10, t.size - 10), size=4, replace=False):
                s1, s2 = (lp[k + 1] - lp[k]) * 1000.0, (dlp[k + 1] - dlp[k]) * 1000.0
                tt = np.array([t[k] - 1.0, t[k] + 1.0])
                problem, _ = build_problem(
                    model.name, params, tt, np.array([lp[k] - s1, lp[k] + s1]),
                    np.array([dlp[k] - s2, dlp[k] + s2]), u, tendon=tendon,
                )  # fmt: skip
                y = np.ascontiguousarray(y_all[k], dtype=float)
                n = y.size
                out = np.empty(problem.n_outputs)
                cache = np.full(problem.cache_size, np.nan)
                system_eval(problem, t[k], y.copy(), np.empty(n), out, cache, NO_OUTPUTS)
                J, ft = np.full((n, n), np.nan), np.full(n, np.nan)
                scratch = [np.full(n, np.nan) for _ in range(3)]
                if not system_jacobian(problem, t[k], y.copy(), J, ft, *scratch, cache):
                    n_fallback += 1
                    continue

                def f(yy, tk, problem=problem, n=n, out=out):
                    d = np.empty(n)
                    system_eval(problem, tk, yy, d, out, np.empty(0), NO_OUTPUTS)
                    return d

                num = np.empty((n, n + 1))
                for j in range(n):
                    h = 1e-7 * max(abs(y[j]), 1e-6)
                    yp, ym = y.copy(), y.copy()
                    yp[j] += h
                    ym[j] -= h
                    num[:, j] = (f(yp, t[k]) - f(ym, t[k])) / (2 * h)
                h = 1e-7
                num[:, n] = (f(y.copy(), t[k] + h) - f(y.copy(), t[k] - h)) / (2 * h)
                ana = np.column_stack([J, ft])
                rows = slice(off, n)
                scale = np.maximum(np.abs(num[rows]).max(axis=1, keepdims=True), 1e-300)
                err = float(np.max(np.abs(ana[rows] - num[rows]) / scale))
                n_points += 1
                if err > worst:
                    worst, where = err, f"{tendon}, {label}, t = {t[k]:.3f} s"
    if n_points == 0:
        raise _Skip("no states to differentiate" if not n_fallback else
                    f"the analytic Jacobian declined all {n_fallback} points")  # fmt: skip
    if worst > JACOBIAN_TOL:
        raise _Failed(f"worst relative error {worst:.3g} at {where}; allowed {JACOBIAN_TOL:g}")
    return (
        f"{n_points} random states, worst relative error {worst:.3g} (allowed "
        f"{JACOBIAN_TOL:g}){f'; {n_fallback} fell back to differences' if n_fallback else ''}"
    )


def _check_hold_drift(model, rng) -> str:
    worst, where = 0.0, ""
    for tendon in model.tendons:
        params = model.default_parameters(tendon)
        lp0, u = _operating_point(model, params, tendon)
        t = np.linspace(0.0, HOLD_S, 201)
        sim = _simulate(model, params, tendon, t, np.full(t.size, lp0), np.zeros(t.size), u)
        f = sim.tendon_force_N
        drift = float(np.max(np.abs(f - f[0]))) / max(1.0, abs(float(f[0])))
        if sim.states.size:
            x = sim.states
            drift = max(drift, float(np.max(np.abs(x - x[0]) / np.maximum(1.0, np.abs(x[0])))))
        if drift > worst:
            worst, where = drift, tendon
    if worst > DRIFT_TOL:
        raise _Failed(f"force/state drift {worst:.3g} (relative) over {HOLD_S} s ({where}); "
                      f"allowed {DRIFT_TOL:g}")  # fmt: skip
    return f"worst force/state drift over {HOLD_S} s held: {worst:.3g} (relative)"


def _check_finite_outputs(model, rng) -> str:
    n_sets = 0
    infinite: set[str] = set()
    for tendon in model.tendons:
        for label, params in _parameter_sets(model, tendon, rng):
            lp0, u = _operating_point(model, params, tendon)
            t, lp, dlp = _stretch(lp0, None)
            sim = _simulate(model, params, tendon, t, lp, dlp, u)
            # an output identically +inf is a rigid element's (a rigid tendon's stiffness)
            rigid = {k for k, v in sim.outputs.items() if k not in REQUIRED_OUTPUTS
                     and v.size and np.all(v == np.inf)}  # fmt: skip
            infinite |= rigid
            bad = [k for k, v in sim.outputs.items()
                   if k not in rigid and not np.all(np.isfinite(v))]  # fmt: skip
            if not np.all(np.isfinite(sim.states)):
                bad.append("states")
            if bad:
                raise _Failed(f"{tendon}, {label}: non-finite {', '.join(bad)}")
            n_sets += 1
    ranged = "declared RANGES" if _declared_ranges(model) else "no declared RANGES"
    rigid = f"; identically +inf (rigid): {', '.join(sorted(infinite))}" if infinite else ""
    return f"{n_sets} parameter set(s) x sinusoidal stretch, outputs finite ({ranged}){rigid}"


def _check_determinism(model, rng) -> str:
    tendon = model.tendons[0]
    params = model.default_parameters(tendon)
    lp0, u = _operating_point(model, params, tendon)
    t, lp, dlp = _stretch(lp0, rng)
    runs = [_simulate(model, params, tendon, t, lp, dlp, u) for _ in range(2)]
    blobs = [r.states.tobytes() + b"".join(v.tobytes() for v in r.outputs.values()) for r in runs]
    if blobs[0] != blobs[1]:
        raise _Failed("two runs of the same trial differ")
    return f"two runs identical ({len(blobs[0])} bytes of states and outputs)"


def _check_passivity(model, rng) -> str:
    if model.has_activation_dynamics:
        raise _Skip("an active model (it has activation dynamics)")
    worst, where = math.inf, ""
    for tendon in model.tendons:
        for label, params in _parameter_sets(model, tendon, rng):
            lp0, u = _operating_point(model, params, tendon)
            t, lp, dlp = _stretch(lp0, None, n=301)  # 10 Hz: three cycles
            sim = _simulate(model, params, tendon, t, lp, dlp, u)
            last = slice(200, 301)
            f, v = sim.tendon_force_N[last], dlp[last]
            work = float(np.trapezoid(f * v, t[last])) if hasattr(np, "trapezoid") else float(
                np.trapz(f * v, t[last]))  # fmt: skip
            scale = float(np.max(np.abs(f - f.mean())) * np.ptp(lp[last])) or 1.0
            if work / scale < worst:
                worst, where = work / scale, f"{tendon}, {label}: {work:.4g} J"
    if worst < -1e-9:
        raise _Failed(f"negative energy absorbed over a stretch cycle ({where})")
    return f"energy absorbed per 10 Hz cycle >= 0 (least {where}; relative {worst:.3g})"


__all__ = ["CheckResult", "run_checks"]
