"""Reconstruction stage timings, and pose-prior (spatial) matching against exhaustive matching.

On one capture folder, runs the stage from scratch three times: matching each image with its
nearest neighbours by the robot-reported poses, matching exhaustively (both with the
incremental mapper), and pose-prior matching with COLMAP's global mapper. Reports each
step's time, the matching speed-up, and the accuracy figures against gt/.

Run: ``python benchmarks/reconstruct_bench.py CAPTURE [--workdir DIR]``; make a capture
first with ``cell capture --preset ci --out CAPTURE`` (or ``--preset default``).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from weldmap.evaluate import evaluate_reconstruction
from weldmap.reconstruction import ReconstructOptions, reconstruct


def run_once(capture: Path, run: Path, use_priors: bool, mapper: str = "incremental") -> dict:
    started = time.perf_counter()
    folder = reconstruct(capture, run, ReconstructOptions(use_pose_priors=use_priors, mapper=mapper, overwrite=True))
    total = time.perf_counter() - started
    report = json.loads((folder / "reconstruction.json").read_text())
    metrics = evaluate_reconstruction(capture, run) if (capture / "gt").is_dir() else {}
    return {"total_s": total, **report["timings"], "matching": report["matching"],
            "n_registered": report["n_registered"], "n_images": report["n_images"], **metrics}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("capture", type=Path)
    parser.add_argument("--workdir", type=Path, default=None)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = args.workdir or Path(tmp)
        spatial = run_once(args.capture, work / "spatial", use_priors=True)
        exhaustive = run_once(args.capture, work / "exhaustive", use_priors=False)
        global_sfm = run_once(args.capture, work / "global", use_priors=True, mapper="global")
    keys = ["features_s", "matching_s", "mapping_s", "marker_frame_s", "dense_s", "total_s", "n_registered",
            "camera_center_error_mm", "camera_center_error_max_mm", "marker_fit_residual_mm",
            "mean_reprojection_error_px", "dimension_error_mm"]
    for run in (spatial, exhaustive, global_sfm):
        for axis, error in zip(("length", "width", "height"), run.get("dimension_error_per_axis_mm", [])):
            run[f"{axis}_error_mm"] = error
    keys += ["length_error_mm", "width_error_mm", "height_error_mm"]
    print(f"capture {args.capture}: {spatial['n_images']} images")
    print(f"{'':32s} {'pose priors':>12s} {'exhaustive':>12s} {'global SfM':>12s}")
    for key in keys:
        if key in spatial:
            values = [run.get(key) for run in (spatial, exhaustive, global_sfm)]
            print(f"{key:32s} " + " ".join(f"{float('nan') if v is None else v:12.3f}" for v in values))
    print(f"matching speed-up of pose priors over exhaustive: {exhaustive['matching_s'] / spatial['matching_s']:.2f}x")
    if "dimension_method" in spatial:
        print("dimensions (pose priors) measured by: " + "; ".join(spatial["dimension_method"]))


if __name__ == "__main__":
    main()
