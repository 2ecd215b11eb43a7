"""Exit statuses and the one-line error of every vexatlab command (the README's table)."""

from __future__ import annotations

import errno
import os

import click

#: Exit statuses of every vexatlab command (the README's table).
EXIT_OK = 0
EXIT_INTERNAL = 1  # a bug: the traceback is printed; please report it
EXIT_INPUT = 2  # bad input, or an OS error (permissions, disk full, not a directory, ...)
EXIT_TRIALS_FAILED = 3  # the run completed, but some (or all) trials failed
EXIT_INTERRUPTED = 130  # Ctrl-C / SIGINT (128 + 2, as shells report it)


class InputError(click.ClickException):
    """One-line error for something the user or the OS caused (exit 2)."""

    exit_code = EXIT_INPUT

    def show(self, file=None) -> None:  # noqa: ANN001 - click's signature
        click.echo(f"Error: {self.format_message()}", err=True)


def debug_enabled(ctx: click.Context | None = None) -> bool:
    """``--debug`` given, or ``VEXATLAB_DEBUG`` set to anything but ``""``/``0``."""
    if os.environ.get("VEXATLAB_DEBUG", "") not in ("", "0"):
        return True
    return bool(ctx is not None and ctx.params.get("debug"))


def describe_error(exc: BaseException) -> str:
    """One line for an error the user or the OS can cause: the path or field, and why."""
    if isinstance(exc, OSError):
        reason = exc.strerror or (errno.errorcode.get(exc.errno or 0) if exc.errno else None)
        reason = reason or str(exc) or type(exc).__name__
        paths = [p for p in (exc.filename, exc.filename2) if p is not None]
        where = " -> ".join(repr(os.fsdecode(p)) for p in paths)
        if exc.errno == errno.ENOSPC:
            reason += " (the disk is full: free space or choose another --out)"
        elif exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
            reason += " (choose a folder you can write to)"
        elif exc.errno == errno.ENOTDIR:
            reason += " (a part of the path is a file, not a folder)"
        return f"{where}: {reason}" if where else reason
    if isinstance(exc, MemoryError):
        return "out of memory (MemoryError): reduce the size of the run (--forces-n, --jobs, ...)"
    if isinstance(exc, RecursionError):
        return "input nested too deeply to read (RecursionError)"
    text = str(exc).replace("\n", " ").strip()
    return text or type(exc).__name__


#: Errors turned into one line and exit 2 (unless --debug): the OS's, and our input errors
#: (every vexatlab error class is a ValueError; other exceptions are bugs and keep the traceback).
USER_ERRORS: tuple[type[BaseException], ...] = (OSError, MemoryError, RecursionError, ValueError)
