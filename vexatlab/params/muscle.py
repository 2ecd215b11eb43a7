"""The complete parameter set of one muscle model: :class:`MuscleParameters`, and its TOML
form (exact round trip)."""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from os import PathLike
from pathlib import Path
from typing import Any

import tomli_w

from vexatlab._io import atomic_write_text
from vexatlab.curves.bezier import BezierCurve
from vexatlab.params.architecture import Architecture
from vexatlab.params.opensim import OpenSimMillard
from vexatlab.params.sarcomere import ActivationParameters, CurveSettings, SarcomereParameters
from vexatlab.params.validation import check_choice

TENDON_TYPES = ("elastic", "rigid")


@dataclass(frozen=True)
class MuscleParameters:
    """Architecture, normalised constants, activation constants and curve settings of a muscle.

    Attributes
    ----------
    name : str
        Human-readable name of the set.
    tendon : {"elastic", "rigid"}
        Tendon model.
    fit : str
        Which crossbridge fit the set carries ("fig12", "fig3", "default", "fibril", ...).
    architecture : Architecture
        SI-unit architecture (f_o^M, ℓ_o, α_o, v_max, ℓ_s^T, tendon damping).
    sarcomere : SarcomereParameters
        Normalised sarcomere/crossbridge/titin/ECM constants.
    activation : ActivationParameters
        Activation dynamics constants.
    curve_settings : CurveSettings
        Inputs of the curve constructors (f^V targets, f^PE fit, tendon shape).
    model : str
        Which registered model the set is meant for (``"vexat"`` or ``"hill"``; checked against
        the model registry where a set enters a simulation or a file is read).
    use_calibrated_curves : bool
        Whether the model evaluates the calibrated f^L / f^V (True for every VEXAT preset).
    use_wlc_titin : bool
        Whether the titin curves carry the worm-like-chain extension.
    notes : str
        Free-form provenance notes (reference departures, fits).
    opensim : OpenSimMillard, optional
        OpenSim ``Millard2012EquilibriumMuscle`` properties (a Hill set imported from, or meant
        for, OpenSim): its curves are then OpenSim's families and the Hill model runs it with
        OpenSim's damping, minimum activation and activation switch
        (:mod:`vexatlab.params.opensim`). None for every vexatlab preset.

    Notes
    -----
    :attr:`curves` is built (and thereby validated) at construction and cached; it is a
    read-only mapping from the names in :data:`vexatlab.params.curves.CURVE_NAMES` to
    :class:`BezierCurve` objects.
    """

    name: str
    tendon: str
    fit: str
    architecture: Architecture
    sarcomere: SarcomereParameters
    activation: ActivationParameters
    curve_settings: CurveSettings
    model: str = "vexat"
    use_calibrated_curves: bool = True
    use_wlc_titin: bool = False
    notes: str = field(default="", compare=False)
    opensim: OpenSimMillard | None = None

    def __post_init__(self) -> None:
        check_choice(self, "tendon", TENDON_TYPES)
        if not (isinstance(self.model, str) and self.model):
            raise ValueError(f"MuscleParameters.model = {self.model!r}; allowed: a model name")
        for attr, cls in (
            ("architecture", Architecture),
            ("sarcomere", SarcomereParameters),
            ("activation", ActivationParameters),
            ("curve_settings", CurveSettings),
        ):
            if not isinstance(getattr(self, attr), cls):
                raise ValueError(
                    f"MuscleParameters.{attr} = {getattr(self, attr)!r}; allowed: a "
                    f"{cls.__name__}"
                )
        if self.tendon == "elastic" and not self.architecture.tendon_slack_length_m > 0.0:
            raise ValueError(
                f"Architecture.tendon_slack_length_m = "
                f"{self.architecture.tendon_slack_length_m!r} is outside the allowed range "
                "(0.0, inf) for an elastic tendon"
            )
        for attr in ("name", "fit", "notes"):
            if not isinstance(getattr(self, attr), str):
                raise ValueError(
                    f"MuscleParameters.{attr} = {getattr(self, attr)!r}; allowed: a string"
                )
        for attr in ("use_calibrated_curves", "use_wlc_titin"):
            if not isinstance(getattr(self, attr), bool):
                raise ValueError(
                    f"MuscleParameters.{attr} = {getattr(self, attr)!r}; allowed: true or false"
                )
        s = self.curve_settings
        m = self.sarcomere
        if not m.titin_fixed_length_norm < 0.5 * s.passive_length_zero_norm:
            raise ValueError(
                f"SarcomereParameters.titin_fixed_length_norm = {m.titin_fixed_length_norm!r} "
                f"must be below half the passive slack length "
                f"{0.5 * s.passive_length_zero_norm!r}"
            )
        if self.opensim is not None:
            self._check_opensim()
        # build (and so validate) every curve now: a bad geometry fails at construction
        _ = self.curves

    def _check_opensim(self) -> None:
        if not isinstance(self.opensim, OpenSimMillard):
            raise ValueError(
                f"MuscleParameters.opensim = {self.opensim!r}; allowed: an OpenSimMillard or None"
            )
        if self.model != "hill":
            raise ValueError(
                f"MuscleParameters.model = {self.model!r} with an [opensim] table; OpenSim's "
                "Millard curves are run by the 'hill' model only"
            )
        e_arch = self.architecture.tendon_strain_at_one_norm_force
        e_curve = self.opensim.tendon_force_length.strain_at_one_norm_force
        if e_arch != e_curve:
            raise ValueError(
                f"Architecture.tendon_strain_at_one_norm_force = {e_arch!r} differs from "
                f"[opensim.TendonForceLengthCurve] strain_at_one_norm_force = {e_curve!r}; "
                "they must be equal"
            )

    @cached_property
    def curves(self) -> Mapping[str, BezierCurve]:
        """Read-only mapping curve name -> :class:`BezierCurve` (built once, then cached).

        A construction failure (e.g. knots that are not increasing) is re-raised as a
        ``ValueError`` naming the parameter set."""
        from vexatlab.params.curves import build_curves

        try:
            return build_curves(self)
        except ValueError as exc:
            raise ValueError(f"{self.name}: cannot build the curves: {exc}") from exc

    def __getstate__(self) -> dict[str, Any]:
        # the cached curve mapping (a mappingproxy) is not picklable; it is rebuilt on access
        state = dict(self.__dict__)
        state.pop("curves", None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def replace(self, **changes: Any) -> MuscleParameters:
        """A copy with top-level fields replaced; a nested change goes through
        ``dataclasses.replace`` on the sub-object (e.g. ``sarcomere=replace(p.sarcomere, ...)``).
        Unknown names are also looked up in the sub-objects, so ``p.replace(
        titin_actin_damping_active_max=77.7)`` works too."""
        top = {f.name for f in dataclasses.fields(self)}
        sub: dict[str, dict[str, Any]] = {}
        direct: dict[str, Any] = {}
        for key, value in changes.items():
            if key in top:
                direct[key] = value
                continue
            for part in ("architecture", "sarcomere", "activation", "curve_settings"):
                if key in {f.name for f in dataclasses.fields(getattr(self, part))}:
                    sub.setdefault(part, {})[key] = value
                    break
            else:
                raise ValueError(f"MuscleParameters.replace: unknown field {key!r}")
        for part, kw in sub.items():
            direct[part] = dataclasses.replace(direct.get(part, getattr(self, part)), **kw)
        return dataclasses.replace(self, **direct)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict of every field (floats, strings, bools)."""
        return to_dict(self)

    def to_toml(self, path: str | PathLike[str]) -> None:
        """Write the set as TOML (atomic; floats round-trip exactly)."""
        save_toml(self, path)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "parameters") -> MuscleParameters:
        """Inverse of :meth:`to_dict`; unknown or missing keys raise ``ValueError``."""
        return from_dict(data, source)

    @classmethod
    def from_toml(cls, path: str | PathLike[str]) -> MuscleParameters:
        """Read a set written by :meth:`to_toml` (validated on construction)."""
        return load_toml(path)


# ---- TOML ------------------------------------------------------------------------------------

_SECTIONS = {
    "architecture": Architecture,
    "sarcomere": SarcomereParameters,
    "activation": ActivationParameters,
    "curve_settings": CurveSettings,
}
FORMAT_VERSION = 1


def to_dict(p: MuscleParameters) -> dict[str, Any]:
    """Nested dict: top-level scalars under ``[muscle]``, one table per sub-object."""
    out: dict[str, Any] = {"format_version": FORMAT_VERSION, "muscle": {}}
    for f in dataclasses.fields(p):
        value = getattr(p, f.name)
        if f.name == "opensim":
            if value is not None:
                out["opensim"] = value.to_dict()
            continue
        if f.name in _SECTIONS:
            out[f.name] = {g.name: getattr(value, g.name) for g in dataclasses.fields(value)}
        else:
            out["muscle"][f.name] = value
    return out


def from_dict(data: dict[str, Any], source: str = "parameters") -> MuscleParameters:
    """Inverse of :func:`to_dict`; unknown or missing keys raise ``ValueError``."""
    known = {"format_version", "muscle", "opensim", *_SECTIONS}
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"{source}: unknown table(s) {sorted(unknown)}; allowed {sorted(known)}")
    if "muscle" not in data:
        raise ValueError(f"{source}: missing table [muscle]")
    for section in ("muscle", *_SECTIONS):
        if section in data and not isinstance(data[section], dict):
            raise ValueError(
                f"{source}: {section} = {data[section]!r} is a plain value; allowed: a table "
                f"[{section}]"
            )
    kwargs: dict[str, Any] = dict(data["muscle"])
    top = {f.name for f in dataclasses.fields(MuscleParameters)} - set(_SECTIONS) - {"opensim"}
    bad = set(kwargs) - top
    if bad:
        raise ValueError(
            f"{source}: unknown key(s) {sorted(bad)} in [muscle]; allowed {sorted(top)}"
        )
    for section, cls in _SECTIONS.items():
        if section not in data:
            raise ValueError(f"{source}: missing table [{section}]")
        table = data[section]
        names = {f.name for f in dataclasses.fields(cls)}
        bad = set(table) - names
        if bad:
            raise ValueError(
                f"{source}: unknown key(s) {sorted(bad)} in [{section}]; allowed {sorted(names)}"
            )
        values = {}
        for key, value in table.items():
            if isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if not isinstance(value, float):
                raise ValueError(
                    f"{source}: [{section}] {key} = {value!r}; allowed: a number"
                )
            values[key] = value
        try:
            kwargs[section] = cls(**values)
        except (TypeError, ValueError) as exc:  # a missing field, a value out of range
            raise ValueError(f"{source}: [{section}]: {exc}") from None
    if "opensim" in data:
        kwargs["opensim"] = OpenSimMillard.from_dict(data["opensim"], source)
    try:
        return MuscleParameters(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{source}: [muscle]: {exc}") from None


def save_toml(p: MuscleParameters, path: str | PathLike[str]) -> None:
    """Write ``p`` to ``path`` atomically (temporary file in the same folder + ``os.replace``).
    tomli_w writes floats with ``repr``, so reading back gives bit-identical values."""
    atomic_write_text(path, tomli_w.dumps(to_dict(p)))


def load_toml(path: str | PathLike[str]) -> MuscleParameters:
    """Read a parameter set written by :func:`save_toml`; malformed files raise ``ValueError``."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML ({exc})") from None
    return from_dict(data, source=str(path))
