"""`vexatlab experiment` (not built yet)."""

from vexatlab.commands._stub import not_built

command = not_built("experiment", 5)
