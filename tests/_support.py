"""Helpers shared by several test modules (not tests themselves)."""

from __future__ import annotations

from pathlib import Path

import pytest

import reports.figures_kirsch as fk


def spy_legends(monkeypatch: pytest.MonkeyPatch) -> dict[str, set[str]]:
    """Record, per PNG file name written by :mod:`reports.figures_kirsch`, its legend texts."""
    seen: dict[str, set[str]] = {}
    real = fk.atomic_savefig

    def spy(path, fig, **kwargs):
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        seen[Path(path).name] = {t.get_text() for lg in legends for t in lg.get_texts()}
        return real(path, fig, **kwargs)

    monkeypatch.setattr(fk, "atomic_savefig", spy)
    # the spy sees this process only: draw the figures here, not in worker processes
    monkeypatch.setattr(fk, "DEFAULT_WORKERS", 1)
    return seen
