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
