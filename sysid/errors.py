"""Exception classes of :mod:`sysid`."""

from __future__ import annotations


class SysIdInputError(ValueError):
    """An input signal or setting is unusable (too short, NaN/inf, constant, out of range).

    The message is one line naming the field, the value and the allowed range.
    """
