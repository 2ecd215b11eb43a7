"""The one error class of the reference data."""

from __future__ import annotations


class ReferenceDataError(ValueError):
    """A reference-data folder or file is missing or malformed.

    The message is one line and names the folder or file (and, for a malformed file, the
    line number and what was wrong), e.g. ``.../Fig3_gain.csv:12: y value 'abc' is not a
    number``.
    """
