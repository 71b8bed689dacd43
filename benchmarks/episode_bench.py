"""Episode stage times against each stage's own library run bare on the same input.

Runs (or resumes) the ci and default episodes into WORKDIR, then measures on each episode's
own capture:
- capture vs raw ``mujoco.Renderer``: one RGB frame per captured view at the captured joint
  positions and the capture's resolution (no depth, segmentation, lens, noise, motion, JPEG);
- reconstruct vs pycolmap's own pipeline run directly: ``extract_features``,
  ``match_exhaustive`` and ``incremental_mapping`` with their defaults on the same images (no
  pose priors, tags, metric frame or dense stereo);
- segment vs the bare SegFormer forward pass on every image at the stage's inference size.
The ratio stage / raw is the overhead (or, for reconstruct, what the extra steps cost).

Run: ``MUJOCO_GL=egl python benchmarks/episode_bench.py [--workdir DIR] [--presets ci default]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import cv2
import mujoco
import numpy as np

from cell.episode.run import EpisodeConfig, run_episode
from cell.sim.scene import load_cell


def raw_render_s(run: Path, scene: Path) -> float:
    capture = json.loads((run / "capture" / "capture.json").read_text())
    width, height = capture["config"]["width_px"], capture["config"]["height_px"]
    cell = load_cell(scene)
    data = cell.make_data()
    q_views = [v["q_rad"] for v in capture["views"] if v["status"] == "captured"]
    with mujoco.Renderer(cell.model, height, width) as renderer:
        started = time.perf_counter()
        for q in q_views:
            cell.set_joints(data, np.asarray(q))
            mujoco.mj_forward(cell.model, data)
            renderer.update_scene(data, camera=cell.camera_name)
            renderer.render()
        return time.perf_counter() - started


def raw_sfm_s(run: Path) -> float:
    import pycolmap

    with tempfile.TemporaryDirectory() as tmp:
        database, images = Path(tmp) / "database.db", run / "capture" / "images"
        started = time.perf_counter()
        pycolmap.extract_features(database, images, device=pycolmap.Device.cpu)
        pycolmap.match_exhaustive(database, device=pycolmap.Device.cpu)
        pycolmap.incremental_mapping(database, images, Path(tmp))
        return time.perf_counter() - started


def raw_segmentation_s(run: Path) -> float:
    import torch

    from weldmap.seg.model import load_checkpoint, pass_input, to_tensor, use_bf16
    from weldmap.segmentation import SHIPPED_WEIGHTS, SegmentOptions

    options = SegmentOptions()
    bf16 = use_bf16(options.bf16, torch.device("cpu"))
    # the library the stage runs: the ONNX twin's session where it does, else torch
    backend = json.loads((run / "masks" / "segment.json").read_text()).get("backend", "torch")
    if backend == "onnxruntime":
        from weldmap.seg.onnx_twin import twin_session

        twin = twin_session(SHIPPED_WEIGHTS)

        def forward(x):
            return twin.logits(x.numpy())
    else:
        model = load_checkpoint(SHIPPED_WEIGHTS).eval()

        def forward(x):
            with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                return model(pixel_values=x)
    total = 0.0
    for path in sorted((run / "capture" / "images").iterdir()):
        rgb = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
        for long_side, mirrored, upside_down in options.inference.passes:  # the forwards of the stage's passes
            x = to_tensor(pass_input(rgb, long_side, mirrored, upside_down))
            started = time.perf_counter()
            forward(x)
            total += time.perf_counter() - started
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workdir", type=Path, default=Path("recordings/bench"))
    parser.add_argument("--presets", nargs="+", default=["ci", "default"])
    args = parser.parse_args()
    rows = []
    for preset in args.presets:
        config = EpisodeConfig.from_preset(preset)
        run = args.workdir / preset
        started = time.perf_counter()
        metrics = run_episode(config, run)
        wall = metrics["stage_wall_s"]
        raw = {"capture": raw_render_s(run, config.capture.scene), "reconstruct": raw_sfm_s(run),
               "segment": raw_segmentation_s(run)}
        rows.append((preset, metrics["n_views_captured"], wall, raw, time.perf_counter() - started))
    print(f"{'preset':8s} {'stage':12s} {'stage s':>9s} {'raw s':>9s} {'ratio':>7s}  raw = the library alone")
    names = {"capture": "mujoco.Renderer RGB only", "reconstruct": "pycolmap extract+match+map",
             "segment": "SegFormer forwards (the stage's backend)"}
    for preset, n_views, wall, raw, _ in rows:
        for stage, seconds in wall.items():
            if stage in raw:
                print(f"{preset:8s} {stage:12s} {seconds:9.1f} {raw[stage]:9.1f} {seconds / raw[stage]:7.2f}  "
                      f"{names[stage]}")
            else:
                print(f"{preset:8s} {stage:12s} {seconds:9.1f}")
        print(f"{preset:8s} {n_views} views")


if __name__ == "__main__":
    main()
