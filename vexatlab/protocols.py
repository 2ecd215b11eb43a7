"""Protocol building blocks below the simulator: time grids, ramps, step excitations and the
Kirsch et al. (1994) operating point.

These are the inputs every experiment composes; :func:`vexatlab.simulate.simulate` takes the
sampled path and the excitation they give. Model-specific statics (which path length puts a
muscle's fiber at ℓo, which excitation reaches a force) come from the model itself
(:meth:`vexatlab.models.contract.Model.operating_point`), so the Kirsch protocol runs on any
registered model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vexatlab.models import ModelError, registry
from vexatlab.models.contract import OperatingPoint
from vexatlab.models.muscles import passive_operating_point_m, static_excitation

__all__ = [
    "OperatingPoint",
    "StepExcitation",
    "kirsch_activation",
    "kirsch_operating_point",
    "operating_point",
    "ramp",
    "time_grid",
]


def ramp(
    time_s: NDArray[np.float64] | float,
    t_start_s: float,
    t_end_s: float,
    value_start: float,
    value_end: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Sharp ramp (reference ``calcRampStateSharp``): value and its exact time derivative.

    Parameters
    ----------
    time_s : array_like
        Sample times [s].
    t_start_s, t_end_s : float
        Ramp start and end [s], ``t_end_s >= t_start_s``.
    value_start, value_end : float
        Held value before and after the ramp (any unit, e.g. m).

    Returns
    -------
    value, rate : numpy.ndarray
        The ramp and its derivative [unit/s]: the slope on ``[t_start_s, t_end_s]`` (both
        ends inclusive, as the reference), 0 elsewhere.
    """
    t = np.asarray(time_s, dtype=float)
    if not t_end_s >= t_start_s:
        raise ValueError(f"ramp end {t_end_s!r} s is before its start {t_start_s!r} s")
    duration = t_end_s - t_start_s
    slope = (value_end - value_start) / duration if duration > 0 else 0.0
    value = np.where(
        t < t_start_s,
        value_start,
        np.where(t > t_end_s, value_end, value_start + slope * (t - t_start_s)),
    )
    rate = np.where((t >= t_start_s) & (t <= t_end_s), slope, 0.0)
    return value.astype(float), rate.astype(float)


@dataclass(frozen=True)
class StepExcitation:
    """Excitation step (reference ``calcStepFunction``): ``magnitude`` for
    t_on ≤ t ≤ t_off (both inclusive), ``baseline`` otherwise.

    Parameters
    ----------
    magnitude : float
        Excitation during the step, in [0, 1].
    t_on_s, t_off_s : float
        Step start and end [s] (default: always on).
    baseline : float
        Excitation outside the step, in [0, 1].
    """

    magnitude: float
    t_on_s: float = -math.inf
    t_off_s: float = math.inf
    baseline: float = 0.0

    def __call__(self, t_s: float) -> float:
        return self.magnitude if self.t_on_s <= t_s <= self.t_off_s else self.baseline

    def sample(self, time_s: NDArray[np.float64]) -> NDArray[np.float64]:
        """The excitation at an array of times [s]."""
        t = np.asarray(time_s, dtype=float)
        return np.where((t >= self.t_on_s) & (t <= self.t_off_s), self.magnitude, self.baseline)


def time_grid(t0_s: float, t1_s: float, n: int, key_times_s: Sequence[float] = ()) -> NDArray:
    """``linspace(t0, t1, n)`` [s] with the key times (ramp corners, steps) inserted exactly.

    Inserting the corners makes the sampled path, which the simulator interpolates between
    samples, reproduce the sharp ramp exactly.
    """
    base = np.linspace(t0_s, t1_s, int(n))
    keys = [float(k) for k in key_times_s if t0_s < k < t1_s]
    grid = np.unique(np.concatenate([base, keys]))
    # drop base samples closer than 1e-9 s to a key time (duplicates up to round-off)
    if keys:
        keep = np.ones(grid.size, dtype=bool)
        for k in keys:
            close = np.abs(grid - k) < 1e-9
            close[np.argmin(np.abs(grid - k))] = False
            keep &= ~close
        grid = grid[keep]
    return grid


def _tendon(params: Any) -> str:
    t = getattr(params, "tendon", "elastic")
    if t not in ("elastic", "rigid"):
        raise ModelError(f"params.tendon = {t!r}; allowed 'elastic' or 'rigid'")
    return t


def kirsch_operating_point(params: Any) -> float:
    """Path length ℓ^P_0 [m] of the Kirsch protocol for a muscle parameter set (spec
    kirsch1994 §2.2 steps 1-4): the fiber at ℓo under passive force alone."""
    return passive_operating_point_m(params, _tendon(params))


def kirsch_activation(params: Any, path_length_m: float, target_force_N: float) -> float:
    """Excitation for a nominal tendon force (spec kirsch1994 §2.2 steps 5-6): the closed-form
    static Hill equilibrium with the *uncalibrated* f^L and f^V of the set (as the reference
    does for both models). The realised force of a VEXAT model differs from the target (it runs
    with the calibrated curves).

    Parameters
    ----------
    params : MuscleParameters
    path_length_m : float
        ℓ^P_0 [m], usually :func:`kirsch_operating_point`.
    target_force_N : float
        Nominal tendon force [N], > 0.
    """
    return static_excitation(params, _tendon(params), path_length_m, target_force_N)


def operating_point(
    model: str, params: Any, tendon: str, target_force_N: float
) -> OperatingPoint:
    """The Kirsch operating point of any registered model: the path length and constant
    excitation that hold ``target_force_N`` [N] (the model's own
    :meth:`~vexatlab.models.contract.Model.operating_point`)."""
    return registry.get(model).operating_point(params, tendon, target_force_N)
