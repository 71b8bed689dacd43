"""An episode for tests of the sweep's bookkeeping: it renders one view of its scene (what a Ray
worker's child process must be able to do: a headless OpenGL context, the scene's files) and
writes ``config.json`` and ``metrics.json`` with figures that follow from the cell's settings, so
a sweep's table and report have a known answer without running the pipeline."""

from __future__ import annotations

import json
import os
from pathlib import Path

from cell.episode.config import EpisodeConfig


def probe_rmse_mm(n_views: int, noise_scale: float) -> float:
    """More views and less noise give a smaller error: 0.3 mm at 12 views and noise 1."""
    return 0.3 * noise_scale * 12 / n_views


def probe_acquisition_s(n_views: int) -> float:
    return 3.0 * n_views


def run_probe_episode(config: EpisodeConfig, run: Path) -> dict:
    import numpy as np

    from cell.sim.render import CellRenderer
    from cell.sim.scene import load_cell
    from cell.transforms import look_at

    run.mkdir(parents=True, exist_ok=True)
    (run / "config.json").write_text(json.dumps(config.to_json()) + "\n")
    cell = load_cell(config.capture.scene)
    data = cell.make_parked_data()
    part_world = cell.T_world_workpiece(data)[:3, 3]
    with CellRenderer(cell) as renderer:  # the part from 0.5 m, 45 degrees up
        frame = renderer.render(data, T_world_cam=look_at(part_world + [0.35, 0.0, 0.35], part_world))
    n_views, noise = config.capture.strategy.n_views, config.capture.noise_scale
    metrics = {"n_views_captured": n_views, "acquisition_time_s": probe_acquisition_s(n_views),
               "hand_eye_error_mm": 0.1 * config.seed,
               "seam": {"rmse_mm": probe_rmse_mm(n_views, noise)}, "scan": {"coverage": 0.99},
               "probe": {"rgb_std": float(np.std(frame.rgb)), "weld_pixels": int(frame.weld_mask.sum()),
                         "mujoco_gl": os.environ.get("MUJOCO_GL", "")}}
    (run / "metrics.json").write_text(json.dumps(metrics) + "\n")
    return metrics

