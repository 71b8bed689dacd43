"""A sweep's grid: which episode settings to vary, read from TOML or JSON, checked before anything runs.

    preset = "ci"            # the preset every episode starts from
    timeout_s = 1800         # per episode
    error_budget = false     # the oracle re-runs of the localization, per episode
    scan_execution = "robot"  # or "placed": the scanner at every planned pose, robot parked

    [axes]                   # every combination of these is one episode
    strategy = ["orbit", "hemisphere"]
    n_views = [8, 14]
    mode = ["stop"]
    noise_scale = [1.0, 2.0]
    hand_eye_translation_mm = [0.0, 1.0]
    hand_eye_rotation_deg = [0.1]
    scene = ["scenes/tube_butt_joint"]
    seed = [0, 1, 2]

An axis left out keeps the preset's value.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from cell.episode.config import EpisodeConfig
from cell.errors import CellError

AXES = ("scene", "strategy", "n_views", "mode", "noise_scale", "hand_eye_translation_mm", "hand_eye_rotation_deg",
        "seed")
TOP_LEVEL = ("preset", "timeout_s", "error_budget", "scan_execution", "axes")


@dataclass(frozen=True)
class SweepGrid:
    preset: str
    axes: tuple[tuple[str, tuple], ...]
    """(name, values) in the order given."""
    timeout_s: float = 1800.0
    error_budget: bool = False
    scan_execution: str = "robot"

    @classmethod
    def from_dict(cls, doc: dict, where: str = "grid") -> SweepGrid:
        unknown = sorted(set(doc) - set(TOP_LEVEL))
        if unknown:
            raise CellError(f"{where}: unknown key(s) {', '.join(unknown)}; the grid knows {', '.join(TOP_LEVEL)}")
        axes = doc.get("axes", {})
        if not isinstance(axes, dict) or not axes:
            raise CellError(f"{where}: [axes] must name at least one of {', '.join(AXES)} with a list of values")
        bad = sorted(set(axes) - set(AXES))
        if bad:
            raise CellError(f"{where}: unknown axis {', '.join(bad)}; axes are {', '.join(AXES)}")
        for name, values in axes.items():
            if not isinstance(values, list) or not values:
                raise CellError(f"{where}: axis {name} is {values!r}; give a non-empty list of values")
        for scene in axes.get("scene", []):
            if not (Path(str(scene)) / "scene.xml").is_file():
                raise CellError(f"{where}: scene {scene!r} is not a scene folder (no scene.xml there); give the path "
                                "of a folder under scenes/, or make one with `cell scene new`")
        grid = cls(preset=str(doc.get("preset", "ci")), axes=tuple((k, tuple(v)) for k, v in axes.items()),
                   timeout_s=float(doc.get("timeout_s", 1800.0)), error_budget=bool(doc.get("error_budget", False)),
                   scan_execution=str(doc.get("scan_execution", "robot")))
        if grid.timeout_s <= 0:
            raise CellError(f"{where}: timeout_s {grid.timeout_s} must be positive")
        for cell in grid.cells():  # every combination must make a valid episode before any runs
            grid.episode_config(cell)
        return grid

    @classmethod
    def from_file(cls, path: Path) -> SweepGrid:
        path = Path(path)
        if not path.is_file():
            raise CellError(f"grid file {path} does not exist")
        try:
            doc = tomllib.loads(path.read_text()) if path.suffix == ".toml" else json.loads(path.read_text())
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
            raise CellError(f"{path} is not valid {'TOML' if path.suffix == '.toml' else 'JSON'}: {err}") from err
        return cls.from_dict(doc, str(path))

    def cells(self) -> list[dict]:
        names = [name for name, _ in self.axes]
        return [dict(zip(names, values)) for values in itertools.product(*(v for _, v in self.axes))]

    def episode_config(self, cell: dict) -> EpisodeConfig:
        try:
            config = EpisodeConfig.from_preset(self.preset, scene=Path(cell["scene"]) if "scene" in cell else None,
                                               seed=int(cell["seed"]) if "seed" in cell else None,
                                               strategy=cell.get("strategy"), error_budget=self.error_budget,
                                               scan_execution=self.scan_execution)
            capture, strategy = config.capture, config.capture.strategy
            if "n_views" in cell:
                strategy = replace(strategy, n_views=int(cell["n_views"]))
            if "mode" in cell:
                if cell["mode"] not in ("stop", "fly"):
                    raise CellError(f"mode {cell['mode']!r} is not stop or fly")
                capture = replace(capture, mode=cell["mode"])
            if "noise_scale" in cell:
                capture = replace(capture, noise_scale=float(cell["noise_scale"]))
            if "hand_eye_translation_mm" in cell:
                capture = replace(capture, hand_eye_translation_m=float(cell["hand_eye_translation_mm"]) / 1000)
            if "hand_eye_rotation_deg" in cell:
                capture = replace(capture, hand_eye_rotation_deg=float(cell["hand_eye_rotation_deg"]))
        except (TypeError, ValueError) as err:
            raise CellError(f"grid cell {cell}: {err}") from err
        except CellError as err:
            raise CellError(f"grid cell {cell}: {err}") from err
        if strategy.n_views < 1 or capture.noise_scale < 0:
            raise CellError(f"grid cell {cell}: n_views must be >= 1 and noise_scale >= 0")
        return replace(config, capture=replace(capture, strategy=strategy))


def episode_id(cell: dict) -> str:
    """A folder name that reads as the cell's settings and stays unique through a short hash."""
    digest = hashlib.sha1(json.dumps(cell, sort_keys=True, default=str).encode()).hexdigest()[:8]
    readable = "_".join(f"{k}-{Path(str(v)).name if k == 'scene' else v}" for k, v in cell.items())
    return f"{readable}_{digest}".replace("/", "-")
