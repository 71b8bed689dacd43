"""Errors the twin raises for input the user can fix; the CLI prints them without a traceback."""

from __future__ import annotations

from collections.abc import Iterable


class CellError(Exception):
    """Base of all user-facing errors of the twin."""


class SceneError(CellError):
    """A scene or robot folder is incomplete, or its MJCF does not compile."""


class NameNotFoundError(CellError, KeyError):
    """A name asked for does not exist in the model; the message lists the ones that do."""

    def __init__(self, kind: str, name: str, valid: Iterable[str], where: str = "the model"):
        valid = sorted(v for v in valid if v)
        shown = ", ".join(valid[:40]) + (f", ... ({len(valid)} in all)" if len(valid) > 40 else "")
        super().__init__(f"no {kind} named {name!r} in {where}; valid {kind} names: {shown or '(none)'}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class RenderBackendError(CellError):
    """No headless OpenGL backend could create a context."""
