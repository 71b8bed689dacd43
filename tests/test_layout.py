"""The packages' layout: modules live in subpackages (each package's top holds only its command
line, its errors and its public face), and no module imports another that imports it back,
directly or through others, at any depth (imports inside functions count too: a cycle there
only waits for the call that closes it)."""

from __future__ import annotations

import ast
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cell", "weldmap")
TOP_LEVEL = {
    "cell": {"__init__", "cli", "errors", "transforms"},
    # the stages, one module each; their functions are the package's public names
    "weldmap": {"__init__", "cli", "errors", "reconstruction", "segmentation", "localization", "scanplan", "budget",
                "evaluate"},
}


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project's modules it imports (a name imported from a package counts as its
    module where one of that name exists)."""
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
            else:
                continue
            graph[name] |= {t for t in targets if t in modules and t != name}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    try:
        TopologicalSorter(graph).prepare()
    except CycleError as err:
        return err.args[1]
    return None


def test_no_module_imports_itself_back():
    cycle = _cycle(import_graph(_modules()))
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_check_finds_a_cycle_through_a_third_module():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert set(_cycle(graph)) == {"a", "b", "c"}
    assert _cycle({"a": {"b"}, "b": set(), "d": {"a", "b"}}) is None


def test_every_module_outside_the_top_lies_in_a_subpackage():
    stray = [f"{package}/{path.name}" for package in PACKAGES for path in sorted((ROOT / package).glob("*.py"))
             if path.stem not in TOP_LEVEL[package]]
    assert not stray, f"modules at a package's top that belong in a subpackage: {stray}"
