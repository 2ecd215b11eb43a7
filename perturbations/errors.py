"""Exception classes of :mod:`perturbations`."""

from __future__ import annotations


class PerturbationInputError(ValueError):
    """A waveform or derivative parameter is outside its allowed range.

    The message names the field, the value given and the allowed range.
    """
