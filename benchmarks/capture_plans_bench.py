"""The segment stage's inference plans on whole captures: pooled weld IoU and F1 of each plan
against the capture's true masks, and the stage's seconds, per capture and over all.

Where ``benchmarks/inference_plan_bench.py`` scores plans made of whole passes on a dataset
split, this runs the stage itself (``weldmap.segmentation.segment``) on the views an episode
takes, so plans whose passes see part of the image (``Inference.focus_probability``) are scored
as the episode runs them. The runs go to ``OUT/NAME/PLAN/masks``.

Run: ``python benchmarks/capture_plans_bench.py OUT RUN [RUN ...] [--plans whole focused one]``,
each RUN an episode folder with ``capture/`` and ``capture/gt/masks`` (e.g. the episodes of a
``cell benchmark`` block: parts no training saw).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from weldmap.evaluate import evaluate_segmentation
from weldmap.seg.options import Inference, SegmentOptions
from weldmap.segmentation import segment

PLANS = {"focused": Inference(), "whole": replace(Inference(), focus_probability=None),
         "one": replace(Inference(), hflip=False)}
"""The stage's default (the mirrored pass in the focus box), the mirrored pass on the whole
image, and the first pass alone."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--plans", nargs="+", default=list(PLANS), choices=list(PLANS))
    args = parser.parse_args()
    table = {plan: [] for plan in args.plans}
    for run in args.runs:
        capture = run / "capture"
        for plan in args.plans:
            started = time.perf_counter()
            folder = args.out / run.name / plan
            segment(capture, folder, SegmentOptions(inference=PLANS[plan], overwrite=True))
            seconds = time.perf_counter() - started
            s = evaluate_segmentation(capture, folder)
            table[plan].append((s["iou"], s["f1"], seconds))
            print(f"{run.name:32s} {plan:8s} IoU {s['iou']:.4f} F1 {s['f1']:.4f} {seconds:7.1f} s", flush=True)
    for plan, rows in table.items():
        iou = np.array([r[0] for r in rows])
        print(f"{plan:8s} over {len(rows)} captures: IoU median {np.median(iou):.4f} mean {iou.mean():.4f} "
              f"least {iou.min():.4f}; {sum(r[2] for r in rows):.0f} s")


if __name__ == "__main__":
    main()
