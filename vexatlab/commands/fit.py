"""`vexatlab fit` (not built yet)."""

from vexatlab.commands._stub import not_built

command = not_built("fit", 6)
