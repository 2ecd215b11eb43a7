"""TOML save/load of :class:`~vexatlab.params.muscle.MuscleParameters` (exact round trip)."""

from __future__ import annotations

import dataclasses
import tomllib
from os import PathLike
from pathlib import Path
from typing import Any

import tomli_w

from vexatlab.params._io import atomic_write_text
from vexatlab.params.architecture import Architecture
from vexatlab.params.muscle import MuscleParameters
from vexatlab.params.sarcomere import ActivationParameters, CurveSettings, SarcomereParameters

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
        if f.name in _SECTIONS:
            out[f.name] = {g.name: getattr(value, g.name) for g in dataclasses.fields(value)}
        else:
            out["muscle"][f.name] = value
    return out


def from_dict(data: dict[str, Any], source: str = "parameters") -> MuscleParameters:
    """Inverse of :func:`to_dict`; unknown or missing keys raise ``ValueError``."""
    known = {"format_version", "muscle", *_SECTIONS}
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"{source}: unknown table(s) {sorted(unknown)}; allowed {sorted(known)}")
    if "muscle" not in data:
        raise ValueError(f"{source}: missing table [muscle]")
    kwargs: dict[str, Any] = dict(data["muscle"])
    top = {f.name for f in dataclasses.fields(MuscleParameters)} - set(_SECTIONS)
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
        except TypeError as exc:  # missing required field
            raise ValueError(f"{source}: [{section}]: {exc}") from None
    try:
        return MuscleParameters(**kwargs)
    except TypeError as exc:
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
