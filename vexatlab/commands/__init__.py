"""One module per CLI command; see :mod:`vexatlab.cli`."""
