"""Shared fixtures: the default cell is compiled once and rendered through one OpenGL context."""

from __future__ import annotations

from pathlib import Path

import pytest

import cell  # noqa: F401  (chooses the OpenGL backend before MuJoCo is imported)

REPO = Path(__file__).resolve().parent.parent
DEFAULT_SCENE = REPO / "scenes" / "tube_butt_joint"


@pytest.fixture(scope="session")
def default_cell():
    from cell.scene import load_cell

    return load_cell(DEFAULT_SCENE)


@pytest.fixture(scope="session")
def renderer(default_cell):
    from cell.render import CellRenderer

    with CellRenderer(default_cell) as r:
        yield r


@pytest.fixture(scope="session")
def ci_capture(tmp_path_factory) -> Path:
    """The ci preset's capture of the default cell, made once by `cell capture` and only read:
    the capture tests check the folder, the reconstruction tests start from it."""
    from cell.cli import main

    out = tmp_path_factory.mktemp("capture") / "ci"
    assert main(["capture", "--preset", "ci", "--scene", str(DEFAULT_SCENE), "--out", str(out)]) == 0
    return out
