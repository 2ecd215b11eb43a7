"""Field validation helpers: every error names the field, the value and the allowed range."""

from __future__ import annotations

import math
from typing import Any


def _fmt(low: float, high: float, low_open: bool, high_open: bool) -> str:
    low_open = low_open or low == -math.inf
    high_open = high_open or high == math.inf
    return f"{'(' if low_open else '['}{low!r}, {high!r}{')' if high_open else ']'}"


def check_finite(obj: Any, name: str) -> None:
    """Raise ``ValueError`` if a float field of ``obj`` is not a finite number."""
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return
    if not math.isfinite(value):
        raise ValueError(
            f"{type(obj).__name__}.{name} = {value!r} is not finite; allowed: a finite number"
        )


def check_range(
    obj: Any,
    name: str,
    low: float,
    high: float,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Raise ``ValueError`` unless ``low <= getattr(obj, name) <= high`` (open ends optional)."""
    value = getattr(obj, name)
    ok = (value > low if low_open else value >= low) and (
        value < high if high_open else value <= high
    )
    if not ok:
        raise ValueError(
            f"{type(obj).__name__}.{name} = {value!r} is outside the allowed range "
            f"{_fmt(low, high, low_open, high_open)}"
        )


def check_choice(obj: Any, name: str, choices: tuple[str, ...]) -> None:
    """Raise ``ValueError`` unless the field is one of ``choices``."""
    value = getattr(obj, name)
    if value not in choices:
        raise ValueError(
            f"{type(obj).__name__}.{name} = {value!r}; allowed values: {', '.join(choices)}"
        )


#: What a muscle's lengths can be, in metres: (lowest, highest) plausible value of each length
#: field. The highest bounds are generous (the longest fibres known, human sartorius, are about
#: 0.5 m; the longest tendons, in horses, about 1 m), so a value above them is a unit error, most
#: likely millimetres typed as metres (a 42.9 mm cat soleus fibre given as 42.9 reads as 42.9 m).
#: The perturbation amplitude is the peak path-length change of an impedance protocol (Kirsch
#: et al. 1994: 0.4-1.6 mm; 100 mm would tear any muscle).
PLAUSIBLE_LENGTHS_M: dict[str, tuple[float, float]] = {
    "optimal_fiber_length_m": (0.0, 1.0),
    "tendon_slack_length_m": (0.0, 2.0),
    "perturbation_amplitude_m": (0.0, 0.1),
}


_SMALLER_UNIT = {"m": ("mm", 1e-3), "mm": ("µm", 1e-3)}
_TO_M = {"m": 1.0, "mm": 1e-3}


#: Length fields of the parameter schemas -> the :data:`PLAUSIBLE_LENGTHS_M` entry they are
#: checked against (:func:`check_plausible_lengths`).
LENGTH_FIELDS: dict[str, str] = {
    "optimal_fiber_length_m": "optimal_fiber_length_m",
    "tendon_slack_length_m": "tendon_slack_length_m",
    "optimal_ce_length_m": "optimal_fiber_length_m",  # EHTM contractile element
    "see_rest_length_m": "tendon_slack_length_m",  # EHTM serial elastic element
}


def check_plausible_lengths(obj: Any, where: str = "") -> None:
    """:func:`check_plausible_length` on every field of ``obj`` named in
    :data:`LENGTH_FIELDS` (any parameter schema: muscle architecture, De Groote, EHTM)."""
    for name, kind in LENGTH_FIELDS.items():
        value = getattr(obj, name, None)
        if isinstance(value, int | float) and not isinstance(value, bool):
            check_plausible_length(name, value, where, kind=kind)


def check_plausible_length(
    field: str, value: float, where: str = "", unit: str = "m", kind: str | None = None
) -> None:
    """Refuse a length that no muscle can have, naming the likely unit mistake.

    The one magnitude check of every entry point that reads a muscle length (parameter
    dataclasses, and so TOML files, ``muscle new`` and imports; the protocol amplitudes): a
    value above :data:`PLAUSIBLE_LENGTHS_M` is almost always given in the next smaller unit
    (millimetres typed as metres, micrometres as millimetres).

    Parameters
    ----------
    field : str
        The field's name (shown in the message); a key of :data:`PLAUSIBLE_LENGTHS_M` unless
        ``kind`` is given.
    value : float
        The value as read, in ``unit``.
    where : str, optional
        Prefix naming the source in the message (``"Architecture."``, a file name, an option).
    unit : {"m", "mm"}
        The unit the value is given in.
    kind : str, optional
        The key of :data:`PLAUSIBLE_LENGTHS_M` to check against (default ``field``).

    Raises
    ------
    ValueError
        ``"<where><field> = 42.9 m is above what a muscle can have (plausible (0, 1] m):
        was it given in mm? 42.9 mm = 0.0429 m"``.
    """
    low, high = PLAUSIBLE_LENGTHS_M[kind or field]
    value = float(value)
    value_m = value * _TO_M[unit]
    if math.isfinite(value_m) and value_m > high:
        smaller, factor = _SMALLER_UNIT[unit]
        raise ValueError(
            f"{where}{field} = {value:g} {unit} is above what a muscle can have (plausible "
            f"({low:g}, {high:g}] m); was it given in {smaller}? {value:g} {smaller} = "
            f"{value * factor:g} {unit}"
        )
