"""The project's own scenes, as the commands name them by default (relative to the repository,
where the commands run)."""

from __future__ import annotations

from pathlib import Path

DEFAULT_SCENE = Path("scenes/tube_butt_joint")
"""The cell every command uses unless given another."""
KNOWN_SCENES = (DEFAULT_SCENE, Path("scenes/t_joint_fillet"), Path("scenes/lap_joint"))
"""The three hand-authored scenes (the shipped segmenter was trained on renders of them)."""
