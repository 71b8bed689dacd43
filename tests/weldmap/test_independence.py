"""weldmap is simulator-agnostic: it imports neither the twin nor MuJoCo."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

WELDMAP = Path(__file__).resolve().parents[2] / "weldmap"


@pytest.mark.parametrize("module", sorted(WELDMAP.rglob("*.py")), ids=lambda p: p.name)
def test_module_imports_neither_cell_nor_mujoco(module: Path):
    tree = ast.parse(module.read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module.split(".")[0])
    assert not imported & {"cell", "mujoco"}, imported
