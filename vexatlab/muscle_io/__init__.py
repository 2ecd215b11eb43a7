"""Reading muscles from other tools' model files (OpenSim ``.osim``)."""

from vexatlab.muscle_io.opensim import (
    SUPPORTED_TYPES,
    OpenSimMuscle,
    OsimError,
    list_muscles,
    muscle_parameters_from_osim,
    read_osim_muscle,
)

__all__ = [
    "SUPPORTED_TYPES",
    "OpenSimMuscle",
    "OsimError",
    "list_muscles",
    "muscle_parameters_from_osim",
    "read_osim_muscle",
]
