"""Errors the pipeline raises for bad input; each message says what is wrong and what to do."""

from __future__ import annotations

import sys
from collections.abc import Callable


class WeldmapError(Exception):
    """Base of all errors raised for input the user can fix."""


class InputFileError(WeldmapError):
    """A file is missing or does not hold what its contract says."""


class UntrustedSeamError(WeldmapError):
    """The seam map holds a seam its own evidence does not support; planning on it needs --force."""


def run_command(prog: str, command: Callable[[], object],
                user_errors: tuple[type[Exception], ...] = (WeldmapError, ValueError)) -> int:
    """A command line's exit code: 0, or 2 with one line on stderr for an error the user can fix (their
    input, an option's own check, a path the system refuses), or 130 on Ctrl-C (128 + SIGINT, as
    shells expect); never a traceback for these."""
    try:
        command()
    except user_errors as err:
        print(f"{prog}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; finished stages are kept: run the same command again to go on", file=sys.stderr)
        return 130
    except OSError as err:  # a path that is a file, not writable, or a full disk
        where = f"{err.filename}: " if err.filename else ""
        print(f"{prog}: error: {where}{err.strerror or err}; check that the path is a folder you can write to (or a "
              "file you can read), and that the disk has room", file=sys.stderr)
        return 2
    return 0
