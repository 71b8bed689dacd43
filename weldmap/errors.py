"""Errors the pipeline raises for bad input; each message says what is wrong and what to do."""


class WeldmapError(Exception):
    """Base of all errors raised for input the user can fix."""


class InputFileError(WeldmapError):
    """A file is missing or does not hold what its contract says."""


def interrupted_message(prog: str) -> str:
    """The one line a command prints on Ctrl-C (it then exits 130, 128 + SIGINT, as shells expect)."""
    return f"{prog}: interrupted; finished stages are kept: run the same command again to go on"


def os_error_message(err: OSError) -> str:
    """An operating-system error on a file as a user reads it: the file, the reason, what to do."""
    where = f"{err.filename}: " if err.filename else ""
    return (f"{where}{err.strerror or err}; check that the path is a folder you can write to (or a file you "
            "can read), and that the disk has room")
