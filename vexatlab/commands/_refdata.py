"""The ``--reference-data DIR`` option shared by the commands, and its one-line error."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from vexatlab.refdata import ReferenceDataError

F = TypeVar("F", bound=Callable[..., Any])

HELP = (
    "Folder laid out like the bundled reference data (kirsch1994/, herzog-leonard2002/, ...) "
    "used instead of it [default: the data shipped with vexatlab]."
)


def reference_data_option(f: F) -> F:
    """Decorate a click command with ``--reference-data DIR`` (parameter ``reference_data``).

    The folder is validated by :func:`vexatlab.refdata.reference_data_root` when it is used,
    so every command gives the same error for a missing folder.
    """
    return click.option(
        "--reference-data",
        "reference_data",
        type=click.Path(path_type=Path),
        default=None,
        help=HELP,
    )(f)


def reference_data_error(exc: ReferenceDataError, override: Path | None) -> click.UsageError:
    """The click error (exit status 2, one ``Error:`` line naming the file) for ``exc``.

    Parameters
    ----------
    exc : ReferenceDataError
        The reader's error.
    override : Path or None
        The ``--reference-data`` value: when given, the error is reported against the option.
    """
    message = str(exc).splitlines()[0] if str(exc) else repr(exc)
    if override is not None:
        return click.BadParameter(message, param_hint="--reference-data")
    return click.UsageError(f"bundled reference data: {message}")
