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
