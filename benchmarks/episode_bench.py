"""Episode stage times against each stage's own library run bare on the same input.

Runs (or resumes) the ci and default episodes into WORKDIR, then measures on each episode's
own capture:
- capture vs raw ``mujoco.Renderer``: one RGB frame per captured view at the captured joint
  positions and the capture's resolution (no depth, segmentation, lens, noise, motion, JPEG);
  and, as the library's whole share, the depth and segmentation frames the capture writes
  as ground truth too (``mujoco.Renderer`` draws each of the three anew);
- reconstruct vs pycolmap's own pipeline run directly: ``extract_features``,
  ``match_exhaustive`` and ``incremental_mapping`` with their defaults on the same images (no
  pose priors, tags, metric frame or dense stereo); and, as the libraries' whole share, that
  plus OpenCV's SGBM matching of the stage's own stereo pairs, rectified as the stage
  rectifies them (the matcher's ``compute`` alone, as many at once as the stage runs);
- segment vs the bare SegFormer forwards of the stage's passes on every image (at its inference size;
  the passes after the first on the focus box the stage gives them).
- scan vs MuJoCo's steps along the executed scan's commanded joint trajectory and Embree's bare
  casts of its profiles (the laser's rays and the camera's back to their hits) at the scanner
  poses it scanned from; the rest of the stage is the passes' IK and sight checks, the collision
  checks along the motion, the bead finder of the refined seam and the coverage against the truth.
The ratio stage / raw is the overhead (or, for reconstruct against the first raw, what the
extra steps cost).

Run: ``MUJOCO_GL=egl python benchmarks/episode_bench.py [--workdir DIR] [--presets ci default]``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import mujoco
import numpy as np

from cell.episode.run import EpisodeConfig, run_episode
from cell.sim.scene import load_cell


def raw_render_s(run: Path, scene: Path) -> tuple[float, float]:
    """Seconds of mujoco.Renderer's RGB frames of the captured views, and of those with their
    depth and segmentation frames."""
    capture = json.loads((run / "capture" / "capture.json").read_text())
    width, height = capture["config"]["width_px"], capture["config"]["height_px"]
    cell = load_cell(scene)
    data = cell.make_data()
    q_views = [v["q_rad"] for v in capture["views"] if v["status"] == "captured"]
    rgb_s = ground_truth_s = 0.0
    with mujoco.Renderer(cell.model, height, width) as renderer:
        for q in q_views:
            started = time.perf_counter()
            cell.set_joints(data, np.asarray(q))
            mujoco.mj_forward(cell.model, data)
            renderer.update_scene(data, camera=cell.camera_name)
            renderer.render()
            rgb_done = time.perf_counter()
            for enable, disable in ((renderer.enable_depth_rendering, renderer.disable_depth_rendering),
                                    (renderer.enable_segmentation_rendering, renderer.disable_segmentation_rendering)):
                enable()
                renderer.render()
                disable()
            rgb_s += rgb_done - started
            ground_truth_s += time.perf_counter() - rgb_done
    return rgb_s, rgb_s + ground_truth_s


def raw_sgbm_s(run: Path) -> float:
    """Seconds of OpenCV's SGBM on the stage's stereo pairs, rectified as the stage does it, over
    the windows the stage matches (the whole pairs; or the strips round the welds and the whole
    pairs at the coarser scale), as many pairs at once as the stage matches (one a core)."""
    import open3d as o3d

    from weldmap.io.masks import weld_pixels
    from weldmap.io.views import read_views
    from weldmap.reconstruction import stereo_pairs
    from weldmap.sfm.dense import (DenseOptions, StereoPair, match_windows, pair_matches, pairs_to_match, rectify_pair,
                                   sgbm_matcher)

    options, rec, images_dir = DenseOptions(), run / "reconstruction", run / "capture" / "images"
    views = read_views(rec)
    sparse = np.asarray(o3d.io.read_point_cloud(str(rec / "points.ply")).points)
    region = json.loads((rec / "reconstruction.json").read_text())["dense"].get("region", "image")
    welds = weld_pixels(run / "masks", sorted(views), options.weld_band_probability) if region == "welds" else None

    def calls(pair: StereoPair) -> list:
        """(matcher, left, right) of each SGBM call the stage makes for the pair."""
        ref, other = views[pair.name], views[pair.partner]
        images = cv2.imread(str(images_dir / pair.name)), cv2.imread(str(images_dir / pair.partner))
        masks = None if welds is None else (welds[pair.name], welds[pair.partner])
        out = []
        for opts, band in pair_matches(ref, options, masks):
            try:
                p = rectify_pair(*images, ref, other, pair.depth_range_m, opts, band)
            except ValueError:
                return []  # the stage skips such a pair too
            out += [(sgbm_matcher(p, opts), np.ascontiguousarray(p.left[w.rows, w.cols]),
                     np.ascontiguousarray(p.right[w.rows, w.cols])) for w in match_windows(p, opts)]
        return out

    jobs = [calls(pair) for pair, _ in pairs_to_match(stereo_pairs(views, sparse, options))]
    started = time.perf_counter()
    with ThreadPoolExecutor(len(os.sched_getaffinity(0))) as pool:
        list(pool.map(lambda job: [matcher.compute(left, right) for matcher, left, right in job], jobs))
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

    from weldmap.seg.model import (flipped, focus_box, load_checkpoint, model_input, padded_to_grid, pass_input,
                                   probability_of, side_in_box, to_tensor, use_bf16)
    from weldmap.segmentation import SHIPPED_WEIGHTS, SegmentOptions

    options = SegmentOptions()
    # the library the stage runs, as it ran it: the ONNX twin's session where it does, else torch
    record = json.loads((run / "masks" / "segment.json").read_text())
    backend = record.get("backend", "torch")
    bf16 = record["bf16"] if record.get("bf16") is not None else use_bf16(options.bf16, torch.device("cpu"))
    twin = model = None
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
    inference = options.inference
    total = 0.0
    for path in sorted((run / "capture" / "images").iterdir()):
        rgb = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
        (side, mirrored, upside_down), *later = inference.passes
        # the forwards of the stage's passes: the first on the whole image, the others on its focus box
        resized = model_input(flipped(rgb, mirrored, upside_down), side)
        seen = padded_to_grid(resized)  # pass_input, with the resized image's size kept for the focus box
        x = to_tensor(seen)
        started = time.perf_counter()
        out = forward(x)
        total += time.perf_counter() - started
        box = (slice(None), slice(None))
        if inference.focus_probability is not None:  # where the stage runs them (not timed)
            logits = torch.from_numpy(out) if twin is not None else out.logits
            first = flipped(probability_of(logits, seen.shape[:2], resized.shape[:2], rgb.shape[:2]), mirrored,
                            upside_down)
            box = focus_box(first, inference.focus_probability, inference.focus_margin)
            if box is None:
                continue
        crop = rgb[box]
        for side, mirrored, upside_down in later:
            x = to_tensor(pass_input(crop, side_in_box(side, crop.shape, rgb.shape), mirrored, upside_down))
            started = time.perf_counter()
            forward(x)
            total += time.perf_counter() - started
    return total


def raw_scan_s(run: Path, scene: Path) -> float:
    """Seconds of MuJoCo's steps along the scan's commanded joint trajectory (position and velocity
    targets alone) and of Embree's bare casts of its profiles at their scanner poses (the Embree
    scene's build included)."""
    from profile_bench import bare_cast

    from cell.capture.joint_log import read_joint_states
    from cell.sensors.ray_scene import RayScene
    from cell.sensors.scanner import RAY_GROUPS, ScannerSpec

    out = run / "scan_execution"
    states = read_joint_states(out / "joint_trajectory.csv")
    with np.load(out / "scan_profiles.npz") as profiles:
        poses_wp_scanner = profiles["poses_marker_scanner"]
    cell = load_cell(scene, scanner=ScannerSpec())
    data = cell.make_data()
    cell.set_joints(data, states.q_rad[0])
    mujoco.mj_forward(cell.model, data)
    T_world_wp = cell.T_world_workpiece(data)
    started = time.perf_counter()
    for q, qd in zip(states.q_rad[1:], states.qd_rad_s[1:]):
        data.ctrl[cell.actuator_ids] = q
        if len(cell.velocity_actuator_ids):
            data.ctrl[cell.velocity_actuator_ids] = qd
        mujoco.mj_step(cell.model, data)
    steps_s = time.perf_counter() - started
    parked = cell.make_parked_data()
    started = time.perf_counter()
    ray_scene = RayScene(cell.model, parked, RAY_GROUPS)
    for T in poses_wp_scanner:
        bare_cast(ray_scene, cell.scanner, T_world_wp @ T)
    return steps_s + time.perf_counter() - started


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
        sfm = raw_sfm_s(run)
        raw = {"capture": raw_render_s(run, config.capture.scene), "reconstruct": (sfm, sfm + raw_sgbm_s(run)),
               "segment": (raw_segmentation_s(run),) * 2, "scan": (raw_scan_s(run, config.capture.scene),) * 2}
        rows.append((preset, metrics["n_views_captured"], wall, raw, time.perf_counter() - started))
    print(f"{'preset':8s} {'stage':12s} {'stage s':>9s} {'raw s':>9s} {'ratio':>7s} {'all s':>9s} {'ratio':>7s}  "
          "raw = the library alone; all = every library call of the stage's outputs")
    names = {"capture": "mujoco.Renderer RGB; all: + depth and segmentation frames",
             "reconstruct": "pycolmap extract+match+map; all: + OpenCV SGBM of the stage's pairs",
             "segment": "SegFormer forwards (the stage's backend)",
             "scan": "MuJoCo steps of the commanded trajectory + Embree's bare casts of its profiles"}
    for preset, n_views, wall, raw, _ in rows:
        for stage, seconds in wall.items():
            if stage in raw:
                alone, whole = raw[stage]
                print(f"{preset:8s} {stage:12s} {seconds:9.1f} {alone:9.1f} {seconds / alone:7.2f} {whole:9.1f} "
                      f"{seconds / whole:7.2f}  {names[stage]}")
            else:
                print(f"{preset:8s} {stage:12s} {seconds:9.1f}")
        print(f"{preset:8s} {n_views} views")


if __name__ == "__main__":
    main()
