"""Errors the pipeline raises for bad input; each message says what is wrong and what to do."""


class WeldmapError(Exception):
    """Base of all errors raised for input the user can fix."""


class InputFileError(WeldmapError):
    """A file is missing or does not hold what its contract says."""
