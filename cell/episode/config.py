"""An episode's configuration: the capture and every stage's options in one tree, as ``config.json``
holds it."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

from cell.capture.config import CAPTURE_PRESETS, CaptureConfig
from cell.episode.config_tree import ConfigTreeError, tree_from_json, tree_to_json
from cell.errors import CellError
from cell.scan.execute import ScanExecutionOptions
from weldmap.localization import LocalizeOptions
from weldmap.plan.options import ScanPlanOptions
from weldmap.reconstruction import ReconstructOptions
from weldmap.seg.options import SegmentOptions

STAGES = ("capture", "segment", "reconstruct", "localize", "scan_plan", "scan")
"""In the order they run: the masks come first, since the depth maps are matched round the welds."""
STRATEGIES = ("orbit", "hemisphere", "seam_aware")
SCAN_EXECUTIONS = ("robot", "placed")


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything an episode runs with: the capture and every stage's options. ``config.json``
    holds it whole, and ``cell episode --config RUN/config.json`` runs exactly it again."""

    capture: CaptureConfig
    preset: str
    seed: int = 0
    error_budget: bool = True
    """Evaluate the error budget (the localization re-run with oracle poses, depth and masks)."""
    scan_execution: str = "robot"
    """robot: the simulated robot executes the scan (``cell.scan.run``); placed: the scanner is put
    at every planned pose with the robot parked (``cell.scan.validation``), a check of the path
    alone that skips the robot's IK, transitions and servo simulation (a minute or two)."""
    scan_untrusted: bool = False
    """Plan and run the scan along seams the localization does not trust as well (``plan-scan
    --force``); without it they are left out, and a seam map with no trusted seam stops the episode
    at scan_plan, naming the seams and why."""
    reconstruct: ReconstructOptions = field(default_factory=lambda: ReconstructOptions(dense_region="welds"))
    """Dense stereo at full scale round the welds the segment stage found, at half scale elsewhere
    (``dense_region``): the same seams for half the dense stereo's time."""
    segment: SegmentOptions = field(default_factory=SegmentOptions)
    localize: LocalizeOptions = field(default_factory=LocalizeOptions)
    """Its capture folder is the episode's own: the value here is not used."""
    scan_plan: ScanPlanOptions = field(default_factory=ScanPlanOptions)
    scan: ScanExecutionOptions = field(default_factory=ScanExecutionOptions)
    """The robot's execution of the scan; its seed is the episode's."""

    @classmethod
    def from_preset(cls, preset: str, scene: Path | None = None, seed: int | None = None,
                    strategy: str | None = None, error_budget: bool = True,
                    scan_execution: str = "robot", scan_untrusted: bool = False) -> EpisodeConfig:
        if preset not in CAPTURE_PRESETS:
            raise CellError(f"unknown preset {preset!r}: choose one of {', '.join(CAPTURE_PRESETS)}")
        config = CAPTURE_PRESETS[preset]
        if scene is not None:
            config = replace(config, scene=scene)
        if seed is not None:
            config = replace(config, seed=seed)
        if strategy is not None:
            if strategy not in STRATEGIES:
                raise CellError(f"unknown strategy {strategy!r}: choose one of {', '.join(STRATEGIES)}")
            config = replace(config, strategy=replace(config.strategy, name=strategy))
        if scan_execution not in SCAN_EXECUTIONS:
            raise CellError(f"unknown scan execution {scan_execution!r}: choose one of {', '.join(SCAN_EXECUTIONS)}")
        return cls(capture=config, preset=preset, seed=config.seed, error_budget=error_budget,
                   scan_execution=scan_execution, scan_untrusted=scan_untrusted,
                   scan=ScanExecutionOptions(seed=config.seed))

    def to_json(self) -> dict:
        return tree_to_json(self)

    @classmethod
    def from_json(cls, doc: dict, where: str = "config") -> EpisodeConfig:
        """The config an episode's ``config.json`` holds (to_json's inverse); an option added since
        the file was written takes its default."""
        try:
            return tree_from_json(cls, doc)
        except ConfigTreeError as err:
            raise CellError(f"{where} is not an episode's config.json ({err}); write one with `cell episode` and "
                            "edit its values") from None


def stored_config(run: Path) -> EpisodeConfig | None:
    """The config of the episode in the run folder (None where there is none yet)."""
    path = Path(run) / "config.json"
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise CellError(f"{path} is not valid JSON ({err}): delete the folder to start over") from err
    return EpisodeConfig.from_json(doc, str(path))
