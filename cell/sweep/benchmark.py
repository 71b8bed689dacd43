"""The generalization benchmark: an episode on each of N random parts of the part families, as Ray tasks.

The parts come round-robin over the families (in an order the seed shuffles), so N at least the
number of families covers every one. Their seeds lie in ``EVALUATION_SEEDS_FROM`` and up, which
no training data may draw (the segmenter's card names the seeds it was trained on), so every
part is one the pipeline has never seen. Each task makes its part's scene as
``cell scene random`` does (checks included) and then runs the episode; a part whose scene
cannot be made fails at the stage ``scene``. Like a sweep, a re-run skips finished episodes and
retries the others.

Writes into the benchmark folder: ``benchmark.json`` (what was asked), ``scenes/NAME``,
``episodes/NAME``, ``results.csv`` / ``results.parquet`` (one row per part) and, through
``write_benchmark_report``, ``benchmark.md`` with the per-family table and plots.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from cell.authoring.families import EVALUATION_SEEDS_FROM, FAMILIES, check_family_names
from cell.episode.config import EpisodeConfig
from cell.errors import CellError
from cell.sweep.results import write_results
from cell.sweep.run import EpisodeTask, SweepOptions, is_finished, run_tasks, write_status

MAX_PARTS = 1000  # parts of one benchmark seed; seeds S and S + 1 draw disjoint parts
SCENE_STAGE = "scene"
REQUEST_FILE = "benchmark.json"


@dataclass(frozen=True)
class BenchmarkPart:
    family: str
    seed: int

    @property
    def name(self) -> str:
        return f"{self.family}_{self.seed}"


@dataclass(frozen=True)
class BenchmarkRequest:
    n_parts: int
    seed: int = 0
    families: tuple[str, ...] = tuple(FAMILIES)
    preset: str = "ci"
    timeout_s: float = 1800.0
    """per episode, scene making included"""
    error_budget: bool = False
    scan_execution: str = "robot"
    part_texels_per_mm: float = 4.0
    """texture density of the parts' scenes (``cell scene random --texels-per-mm``)"""
    scene_checks: bool = True
    """check every part's scene as it is made (``cell scene random`` does; a failed check is the part's
    failure at the stage "scene")"""
    shop_marks: int = 0
    """look-alikes of a weld painted on every part (``cell.authoring.shop_marks``): a benchmark of parts
    that provoke wrong seams, which the seam map's confidence must flag"""
    unasked_welds: int = 0
    """on every part, up to this many of its welds (always leaving one) stay out of its drawing and its
    truth (``SceneRequest.unasked_welds``): real welds not asked for, whose seams must be flagged"""

    def __post_init__(self) -> None:
        if not 1 <= self.n_parts <= MAX_PARTS:
            raise CellError(f"--parts must lie between 1 and {MAX_PARTS}, got {self.n_parts}")
        if self.seed < 0:
            raise CellError(f"--seed must be 0 or more, got {self.seed}")
        if not self.families:
            raise CellError(f"no part family given; families: {', '.join(FAMILIES)}")
        check_family_names(self.families)
        if self.shop_marks < 0 or self.unasked_welds < 0:
            raise CellError(f"--shop-marks ({self.shop_marks}) and --unasked-welds ({self.unasked_welds}) must be "
                            "0 or more")
        if self.timeout_s <= 0 or self.part_texels_per_mm <= 0:
            raise CellError(f"timeout_s ({self.timeout_s}) and part_texels_per_mm ({self.part_texels_per_mm}) "
                            "must be positive")

    def parts(self) -> list[BenchmarkPart]:
        """Part i is of the i-th family of a seeded shuffle, cycling; its seed is the i-th of this
        benchmark seed's block of the evaluation seeds."""
        order = list(np.random.default_rng(self.seed).permutation(sorted(self.families)))
        first = EVALUATION_SEEDS_FROM + self.seed * MAX_PARTS
        return [BenchmarkPart(str(order[i % len(order)]), first + i) for i in range(self.n_parts)]

    def episode_config(self, part: BenchmarkPart, out: Path) -> EpisodeConfig:
        return EpisodeConfig.from_preset(self.preset, scene=Path(out) / "scenes" / part.name, seed=self.seed,
                                         error_budget=self.error_budget, scan_execution=self.scan_execution)


@dataclass(frozen=True)
class PartEpisode:
    """What a benchmark task runs: the part's scene made (unless it is there), then the episode."""

    part: BenchmarkPart
    part_texels_per_mm: float
    scene_checks: bool = True
    shop_marks: int = 0
    unasked_welds: int = 0
    episode: Callable[[EpisodeConfig, Path], dict] | None = None
    """the episode proper (default ``cell.episode.run.run_episode``), as ``SweepOptions.episode``"""

    def __call__(self, config: EpisodeConfig, run: Path) -> dict:
        from cell.authoring.scene_new import SceneRequest
        from cell.authoring.scene_random import generate_random_scene

        scene = Path(config.capture.scene)
        if not (scene / "scene.xml").is_file():
            try:
                template = SceneRequest(part=Path(), seam=Path(), out=scene, checks=self.scene_checks,
                                        part_texels_per_m=self.part_texels_per_mm * 1000.0,
                                        shop_marks=self.shop_marks, unasked_welds=self.unasked_welds)
                generate_random_scene(self.part.family, self.part.seed, scene, template)
            except Exception as err:
                run.mkdir(parents=True, exist_ok=True)
                (run / "metrics.json").write_text(json.dumps({"failed_stage": SCENE_STAGE,
                                                              "error": f"{type(err).__name__}: {err}"}) + "\n")
                raise
        if self.episode is None:
            from cell.episode.run import run_episode

            return run_episode(config, run)
        return self.episode(config, run)


def run_benchmark(request: BenchmarkRequest, out: Path, options: SweepOptions = SweepOptions(),
                  progress: Callable[[dict], None] | None = None) -> list[dict]:
    """Run every unfinished part's episode; returns the results table's rows."""
    out = Path(out)
    stored_path = out / REQUEST_FILE
    wanted = json.loads(json.dumps(asdict(request)))
    # a setting added since the folder was written counts as it was then: at its default
    defaults = json.loads(json.dumps(asdict(BenchmarkRequest(n_parts=request.n_parts))))
    if stored_path.is_file() and {**defaults, **json.loads(stored_path.read_text())} != wanted:
        raise CellError(f"{out} holds another benchmark ({stored_path} differs): choose a new --out, or delete "
                        "the folder to start over")
    (out / "scenes").mkdir(parents=True, exist_ok=True)
    stored_path.write_text(json.dumps(wanted, indent=1) + "\n")
    parts = {part.name: part for part in request.parts()}
    tasks = {name: EpisodeTask(request.episode_config(part, out), out / "episodes" / name,
                               PartEpisode(part, request.part_texels_per_mm, request.scene_checks, request.shop_marks,
                                           request.unasked_welds, options.episode))
             for name, part in parts.items()}
    todo = {name: task for name, task in tasks.items() if not is_finished(task.run, task.config)}
    counts = {"total": len(parts), "skipped": len(parts) - len(todo), "done": 0, "failed": 0, "running": 0,
              "queued": len(todo)}
    run_tasks(todo, request.timeout_s, options,
              lambda name, status: write_status(todo[name].run, {**status, "cell": asdict(parts[name])}),
              counts, progress)
    return write_results(out, {name: asdict(part) for name, part in parts.items()})
