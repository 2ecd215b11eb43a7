"""The OpenSim properties of a Hill muscle imported from (or meant for) an ``.osim`` file.

A :class:`~vexatlab.params.MuscleParameters` set with an :class:`OpenSimMillard` table is an
OpenSim ``Millard2012EquilibriumMuscle``: its four curves are OpenSim's families
(:mod:`vexatlab.curves.opensim_curves`) with OpenSim's parameter updates applied, and the Hill
model runs it with OpenSim's semantics (see :meth:`OpenSimMillard.kernel_settings`):

* its ``fiber_damping`` (below 0.001 the undamped model, as OpenSim), whatever the protocol's
  default damping is;
* its ``minimum_activation`` (the ``[activation]`` table), also without damping (the 2023
  reference's undamped Hill model uses 0.001 instead; that rule is not applied here);
* no activation dynamics when ``ignore_activation_dynamics`` is true (activation = excitation);
* with a rigid tendon, no compressive fibre force (``clamp_compressive_fiber_force``, OpenSim's
  saturation of the damping force; false gives the 2023 reference's unclamped form);
* OpenSim's minimum fibre length, max(``min_norm_active_fiber_length`` ℓo,
  h / sin(``maximum_pennation_angle``)).

In TOML the table is ``[opensim]`` with one sub-table per curve, named and keyed as OpenSim
names them::

    [opensim]
    source_class = "Millard2012EquilibriumMuscle"
    fiber_damping = 0.1
    ignore_activation_dynamics = false
    maximum_pennation_angle = 1.4706289056333368

    [opensim.ActiveForceLengthCurve]
    min_norm_active_fiber_length = 0.4441
    ...
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from vexatlab.curves.bezier import BezierCurve
from vexatlab.curves.opensim_curves import (
    MIN_NONZERO_DAMPING,
    OPENSIM_CURVE_NAMES,
    ActiveForceLengthCurve,
    FiberForceLengthCurve,
    ForceVelocityCurve,
    TendonForceLengthCurve,
    millard2012_effective_properties,
)

__all__ = ["CURVE_TABLES", "OPENSIM_CURVE_NAMES", "OpenSimMillard"]

#: TOML sub-table (OpenSim's property name) -> (attribute, class)
CURVE_TABLES = {
    "ActiveForceLengthCurve": ("active_force_length", ActiveForceLengthCurve),
    "ForceVelocityCurve": ("force_velocity", ForceVelocityCurve),
    "FiberForceLengthCurve": ("fiber_force_length", FiberForceLengthCurve),
    "TendonForceLengthCurve": ("tendon_force_length", TendonForceLengthCurve),
}
_SCALARS = {
    "source_class": str,
    "fiber_damping": float,
    "ignore_activation_dynamics": bool,
    "maximum_pennation_angle": float,
    "clamp_compressive_fiber_force": bool,
}


@dataclass(frozen=True)
class OpenSimMillard:
    """OpenSim ``Millard2012EquilibriumMuscle`` properties beyond the architecture.

    Attributes
    ----------
    source_class : str
        The OpenSim class ("Millard2012EquilibriumMuscle").
    fiber_damping : float
        Normalised fibre damping β [1] (OpenSim default 0.1); below 0.001, the undamped model.
    ignore_activation_dynamics : bool
        True: the activation is the excitation (OpenSim default false).
    maximum_pennation_angle : float
        [rad], sets the minimum fibre length (OpenSim default acos(0.1)).
    clamp_compressive_fiber_force : bool
        Rigid tendon: a fibre force below 0 (a damping force pushing) is 0, as OpenSim does
        (default true); false is the 2023 reference's unclamped rigid tendon. Not an OpenSim
        property: OpenSim always clamps.
    active_force_length, force_velocity, fiber_force_length, tendon_force_length
        The curves' properties as the file states them (before OpenSim's parameter updates).
    """

    source_class: str = "Millard2012EquilibriumMuscle"
    fiber_damping: float = 0.1
    ignore_activation_dynamics: bool = False
    maximum_pennation_angle: float = math.acos(0.1)
    clamp_compressive_fiber_force: bool = True
    active_force_length: ActiveForceLengthCurve = field(default_factory=ActiveForceLengthCurve)
    force_velocity: ForceVelocityCurve = field(default_factory=ForceVelocityCurve)
    fiber_force_length: FiberForceLengthCurve = field(default_factory=FiberForceLengthCurve)
    tendon_force_length: TendonForceLengthCurve = field(default_factory=TendonForceLengthCurve)

    def __post_init__(self) -> None:
        if self.source_class != "Millard2012EquilibriumMuscle":
            raise ValueError(
                f"[opensim] source_class = {self.source_class!r}; allowed "
                "'Millard2012EquilibriumMuscle'"
            )
        if not (math.isfinite(self.fiber_damping) and self.fiber_damping >= 0.0):
            raise ValueError(
                f"[opensim] fiber_damping = {self.fiber_damping!r} is outside the allowed range "
                "[0, inf)"
            )
        if not isinstance(self.ignore_activation_dynamics, bool):
            raise ValueError(
                f"[opensim] ignore_activation_dynamics = {self.ignore_activation_dynamics!r}; "
                "allowed true or false"
            )
        if not 0.0 <= self.maximum_pennation_angle <= 0.5 * math.pi:
            raise ValueError(
                f"[opensim] maximum_pennation_angle = {self.maximum_pennation_angle!r} rad is "
                "outside the allowed range [0, pi/2]"
            )
        if not isinstance(self.clamp_compressive_fiber_force, bool):
            raise ValueError(
                f"[opensim] clamp_compressive_fiber_force = "
                f"{self.clamp_compressive_fiber_force!r}; allowed true or false"
            )
        for table, (attr, cls) in CURVE_TABLES.items():
            if not isinstance(getattr(self, attr), cls):
                raise ValueError(f"[opensim.{table}]: {getattr(self, attr)!r} is not a {cls}")

    @property
    def damped(self) -> bool:
        """Whether OpenSim runs the damped model (β ≥ 0.001)."""
        return self.fiber_damping >= MIN_NONZERO_DAMPING

    @property
    def effective_fiber_damping(self) -> float:
        """β as OpenSim uses it: values below 0.001 become 0."""
        return self.fiber_damping if self.damped else 0.0

    def curves(self, elastic_tendon: bool) -> tuple[dict[str, BezierCurve], list[str]]:
        """The curves the muscle runs with, and OpenSim's parameter updates that were applied.

        ``force_velocity`` is the curve whose values the Hill equilibrium uses: OpenSim's
        ``ForceVelocityCurve`` in the damped model (and with a rigid tendon), the curve that
        OpenSim's ``fvInvCurve`` inverts in the undamped elastic model.
        """
        afl, fv, fv_inv, notes = millard2012_effective_properties(
            self.active_force_length, self.force_velocity, self.fiber_damping, elastic_tendon
        )
        velocity = fv if (self.damped or not elastic_tendon) else fv_inv
        out = {
            "active_force_length": afl.curve(),
            "force_velocity": velocity.curve(),
            "force_velocity_inverse": fv_inv.inverse_curve(),
            "fiber_force_length": self.fiber_force_length.curve(),
            "tendon_force_length": self.tendon_force_length.curve(),
        }
        return out, notes

    def minimum_fiber_length_m(self, optimal_fiber_length_m: float, pennation_rad: float):
        """(ℓ^M_min, ℓ^M_min cos α(ℓ^M_min)) [m], OpenSim's fibre-length clamp
        (``Millard2012EquilibriumMuscle::extendFinalizeFromProperties``)."""
        lo = optimal_fiber_length_m
        h = lo * math.sin(pennation_rad)
        if self.maximum_pennation_angle > 1e-14:
            pennated = h / math.sin(self.maximum_pennation_angle)
        else:
            pennated = 0.01 * lo
        active = self.active_force_length.min_norm_active_fiber_length * lo
        lmin = max(1e-14, active, pennated)
        sin_phi = min(h / lmin, 1.0)
        return lmin, lmin * math.sqrt(1.0 - sin_phi * sin_phi)

    # ---- TOML ---------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The ``[opensim]`` table (optional curve properties left empty are omitted)."""
        out: dict[str, Any] = {name: getattr(self, name) for name in _SCALARS}
        for table, (attr, _cls) in CURVE_TABLES.items():
            curve = getattr(self, attr)
            out[table] = {
                f.name: getattr(curve, f.name)
                for f in dataclasses.fields(curve)
                if getattr(curve, f.name) is not None
            }
        return out

    @classmethod
    def from_dict(cls, data: Any, source: str = "parameters") -> OpenSimMillard:
        """Inverse of :meth:`to_dict`; an unknown key or a value of the wrong type is an error
        naming it."""
        if not isinstance(data, dict):
            raise ValueError(f"{source}: opensim = {data!r}; allowed: a table [opensim]")
        allowed = set(_SCALARS) | set(CURVE_TABLES)
        bad = sorted(set(data) - allowed)
        if bad:
            raise ValueError(
                f"{source}: unknown key(s) {bad} in [opensim]; allowed {sorted(allowed)}"
            )
        kwargs: dict[str, Any] = {}
        for name, typ in _SCALARS.items():
            if name not in data:
                continue
            value = data[name]
            if typ is float and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if not isinstance(value, typ) or (typ is not bool and isinstance(value, bool)):
                raise ValueError(
                    f"{source}: [opensim] {name} = {value!r}; allowed: a {typ.__name__}"
                )
            kwargs[name] = value
        for table, (attr, curve_cls) in CURVE_TABLES.items():
            if table not in data:
                continue
            values = data[table]
            if not isinstance(values, dict):
                raise ValueError(f"{source}: [opensim] {table} = {values!r}; allowed: a table")
            names = {f.name for f in dataclasses.fields(curve_cls)}
            bad = sorted(set(values) - names)
            if bad:
                raise ValueError(
                    f"{source}: unknown key(s) {bad} in [opensim.{table}]; allowed {sorted(names)}"
                )
            clean = {}
            for key, value in values.items():
                if isinstance(value, int) and not isinstance(value, bool):
                    value = float(value)
                if not isinstance(value, float):
                    raise ValueError(
                        f"{source}: [opensim.{table}] {key} = {value!r}; allowed: a number"
                    )
                clean[key] = value
            try:
                kwargs[attr] = curve_cls(**clean)
            except ValueError as exc:
                raise ValueError(f"{source}: [opensim.{table}]: {exc}") from None
        try:
            return cls(**kwargs)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None
