"""Atomic file writes (re-exported from :mod:`vexatlab._io`)."""

from vexatlab._io import atomic_write_bytes, atomic_write_text

__all__ = ["atomic_write_bytes", "atomic_write_text"]
