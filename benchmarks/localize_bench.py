"""Seam localization on a run folder: both liftings side by side (accuracy against gt/ and time
per stage), the error budget, and the stage's cost against the raw library calls it rests on
(OpenCV's connected components and distance transform per mask; Open3D's statistical filter).

Run: ``python benchmarks/localize_bench.py CAPTURE RUN`` where RUN holds ``reconstruction/``
and ``masks/`` of CAPTURE (``weldmap reconstruct`` and ``weldmap segment``); writes nothing
outside ``RUN/localize_bench/`` and ``RUN/budget/``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from weldmap.budget import budget_markdown, error_budget
from weldmap.eval.seam_eval import evaluate_seam_files
from weldmap.localization import LIFTING_METHODS, LocalizeOptions, localize


def raw_mask_cost(mask_dir: Path) -> float:
    """Seconds for the OpenCV calls every centreline extraction starts with, over all masks."""
    total = 0.0
    for path in sorted(mask_dir.glob("*_prob.png")):
        mask = (cv2.imread(str(path), cv2.IMREAD_UNCHANGED) > 127).astype(np.uint8)
        start = time.perf_counter()
        cv2.connectedComponentsWithStats(mask, connectivity=8)
        cv2.distanceTransform(mask, cv2.DIST_L2, 5)
        total += time.perf_counter() - start
    return total


def main(capture: Path, run: Path) -> None:
    bench = run / "localize_bench"
    bench.mkdir(exist_ok=True)
    for needed in ("reconstruction", "masks"):
        if not (bench / needed).exists():
            os.symlink(os.path.relpath(run / needed, bench), bench / needed)
    result = localize(bench, LocalizeOptions(overwrite=True))
    timings = result.report["timings"]
    print(f"{'lifting':14s} {'points':>7s} {'RMSE mm':>8s} {'max mm':>7s} {'complete':>9s} {'precise':>8s} "
          f"{'lift s':>7s} {'fuse s':>7s}")
    for method in LIFTING_METHODS:
        m = evaluate_seam_files(capture, result.seam_maps[method])
        rmse = "-" if m["rmse_mm"] is None else f"{m['rmse_mm']:.2f}"
        worst = "-" if m["max_error_mm"] is None else f"{m['max_error_mm']:.2f}"
        precision = "-" if m["precision"] is None else f"{m['precision']:.3f}"
        lift_s = timings["lift_depth"] if method == "depth" else timings["lift_triangulation"]
        fuse_s = timings.get(f"fuse_{method}", timings["fuse_triangulation"])
        print(f"{method:14s} {m['n_points']:7d} {rmse:>8s} {worst:>7s} {m['completeness']:9.3f} {precision:>8s} "
              f"{lift_s:7.2f} {fuse_s:7.2f}")
    raw = raw_mask_cost(run / "masks")
    print(f"centrelines: {timings['centerline']:.2f} s for {result.report['n_views']} masks, "
          f"{timings['centerline'] / max(raw, 1e-9):.1f}x the raw OpenCV components + distance transform "
          f"({raw:.3f} s); stage total {timings['total']:.2f} s")
    print("\nerror budget (oracle inputs swapped in one at a time):\n")
    print(budget_markdown(error_budget(capture, run)))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(Path(sys.argv[1]), Path(sys.argv[2]))
