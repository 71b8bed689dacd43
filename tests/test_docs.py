"""The documentation holds: every relative link in the README and docs/ leads to a file, and
every command line in docs/cli.md parses with the command it names (its options exist, their
values have the right types and choices), every command has one, and every module it runs
with ``python -m`` exists."""

from __future__ import annotations

import importlib
import importlib.util
import re
import shlex
from pathlib import Path

import pytest
import tyro

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _examples() -> list[list[str]]:
    lines = (ROOT / "docs" / "cli.md").read_text().splitlines()
    return [shlex.split(line[2:]) for line in lines if line.startswith("$ ")]


def _command(argv: list[str]):
    """(function, its arguments) of a ``cell ...`` or ``weldmap ...`` command line."""
    cli = importlib.import_module(f"{argv[0]}.cli")
    if argv[:2] == ["cell", "scene"]:
        return cli.SCENE_COMMANDS[argv[2]], argv[3:]
    return cli.COMMANDS[argv[1]], argv[2:]


def parsed(function, args: list[str]) -> dict:
    """What the command line gives function, without calling it; `cell episode`'s configuration-tree
    flags are parsed against the tree, as the command does."""
    from cell.cli import episode, parse_keywords

    if function is not episode:
        return parse_keywords(function, args)
    from cell.episode.config import EpisodeConfig

    named, tree = parse_keywords(episode, args, unknown=True)
    return {**named, "tree": tyro.cli(EpisodeConfig, default=EpisodeConfig.from_preset(named["preset"]), args=tree)}


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_relative_links_lead_to_files(doc):
    targets = [t.split("#")[0] for t in LINK.findall(doc.read_text()) if "://" not in t and not t.startswith("#")]
    missing = [t for t in targets if t and not (doc.parent / t).exists()]
    assert not missing, f"{doc.name} links to missing files: {missing}"


def test_every_command_has_an_example_that_parses():
    seen = set()
    for argv in _examples():
        if argv[0] == "python":
            assert argv[1] == "-m" and importlib.util.find_spec(argv[2]) is not None, argv
            continue
        function, args = _command(argv)
        seen.add((argv[0], function.__name__))
        try:
            parsed(function, args)
        except SystemExit:
            pytest.fail(f"docs/cli.md: `{shlex.join(argv)}` does not parse (its message is above)")
    for program in ("cell", "weldmap"):
        cli = importlib.import_module(f"{program}.cli")
        commands = {**cli.COMMANDS, **getattr(cli, "SCENE_COMMANDS", {})}
        commands.pop("scene", None)  # `cell scene` only dispatches to SCENE_COMMANDS
        missing = sorted(name for name, f in commands.items() if (program, f.__name__) not in seen)
        assert not missing, f"docs/cli.md has no example of `{program}` {missing}"


def test_an_example_with_an_unknown_option_is_caught():
    function, args = _command(["cell", "capture", "--preset", "ci", "--out", "RUN", "--views", "3"])
    with pytest.raises(SystemExit):
        parsed(function, args)


def test_the_readme_python_example_names_what_exists():
    import ast

    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "the README has no Python example"
    for block in blocks:
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.ImportFrom):
                module = importlib.import_module(node.module)
                missing = [a.name for a in node.names if not hasattr(module, a.name)]
                assert not missing, f"README: {node.module} has no {missing}"
