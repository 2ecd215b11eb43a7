"""Placeholder for commands that are not built yet: they say so and exit with status 2."""

from __future__ import annotations

import click


def not_built(name: str, issue: int) -> click.Command:
    @click.command(
        name=name,
        context_settings={"ignore_unknown_options": True, "allow_extra_args": True},
        help=f"NOT BUILT YET (issue {issue}).",
    )
    def _cmd() -> None:
        raise click.UsageError(f"`vexatlab {name}` is not built yet (tracked in issue {issue}).")

    return _cmd
