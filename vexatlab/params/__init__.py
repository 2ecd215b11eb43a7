"""Parameter sets: architecture, normalised constants, activation, curves, TOML I/O."""

from vexatlab.params.architecture import Architecture
from vexatlab.params.curves import CURVE_NAMES
from vexatlab.params.muscle import MuscleParameters
from vexatlab.params.sarcomere import ActivationParameters, CurveSettings, SarcomereParameters

__all__ = [
    "CURVE_NAMES",
    "ActivationParameters",
    "Architecture",
    "CurveSettings",
    "MuscleParameters",
    "SarcomereParameters",
]
