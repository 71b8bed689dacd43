"""Shared fixtures: the default cell is compiled once and rendered through one OpenGL context, and
one ci episode of it is run once: its capture, reconstruction and results serve every test that
only reads them."""

from __future__ import annotations

from pathlib import Path

import pytest

import cell  # noqa: F401  (chooses the OpenGL backend before MuJoCo is imported)

REPO = Path(__file__).resolve().parent.parent
DEFAULT_SCENE = REPO / "scenes" / "tube_butt_joint"
SHARED_EPISODE = "ci_episode"


def pytest_collection_modifyitems(config, items):
    """For `pytest -n N --dist loadgroup`: the tests that read the shared ci episode run on one worker,
    so it is made once; so do the tests of a module with a module-scoped fixture; the rest go anywhere."""
    for item in items:
        definitions = getattr(item, "_fixtureinfo", None)
        scopes = {name: defs[-1].scope for name, defs in (definitions.name2fixturedefs.items() if definitions else ())}
        if SHARED_EPISODE in scopes:
            item.add_marker(pytest.mark.xdist_group(SHARED_EPISODE))
        elif any(scope in ("module", "class", "package") for scope in scopes.values()):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


@pytest.fixture(scope="session")
def default_cell():
    from cell.sim.scene import load_cell

    return load_cell(DEFAULT_SCENE)


@pytest.fixture(scope="session")
def renderer(default_cell):
    from cell.sim.render import CellRenderer

    with CellRenderer(default_cell) as r:
        yield r


@pytest.fixture(scope="session")
def ci_episode(tmp_path_factory):
    """(config, run folder, metrics) of the ci episode of the default cell; tests only read it."""
    from cell.episode.run import EpisodeConfig, run_episode

    run = tmp_path_factory.mktemp("episode") / "ci"
    config = EpisodeConfig.from_preset("ci", scene=DEFAULT_SCENE)
    return config, run, run_episode(config, run)


@pytest.fixture(scope="session")
def ci_capture(ci_episode) -> Path:
    """The ci preset's capture of the default cell (the episode's): the capture tests check the
    folder, the reconstruction tests start from it."""
    return ci_episode[1] / "capture"
