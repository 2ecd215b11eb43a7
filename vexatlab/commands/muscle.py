"""`vexatlab muscle` (not built yet)."""

from vexatlab.commands._stub import not_built

command = not_built("muscle", 6)
