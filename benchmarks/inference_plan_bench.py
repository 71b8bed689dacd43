"""What each pass of the segmenter's inference plan buys, and what it costs, on a dataset split.

Every image is run once per pass (at 960 px as is, mirrored, upside down, both; optionally twice
the scale), and the plans are the means of subsets of those passes, refined or not: their pooled
weld IoU and F1 over the split against the true masks, and their seconds per image on this
machine (the passes' forwards plus the refinement, as the segment stage spends them). A pass
earns its place in the default plan when it buys 0.005 IoU or more (issue #31's rule).

Run: ``python benchmarks/inference_plan_bench.py DATASET/test [--limit N] [--with-double-scale] [--weights W]``;
make the split from parts no training saw, e.g. ``cell dataset --out DATA --scenes
--family-parts 10 --n-train 0 --n-val 0 --n-test 60 --n-test-unseen 0 --seed 4242``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from weldmap.eval.mask_scores import MaskScores
from weldmap.seg.data import list_split, read_image, read_mask
from weldmap.seg.model import edge_refined, flipped, load_checkpoint, predict_probability
from weldmap.seg.options import INFERENCE_LONG_SIDE_PX, OUTPUT_STRIDE_PX, Inference
from weldmap.segmentation import SHIPPED_WEIGHTS

PLANS = {
    "1 pass": ((INFERENCE_LONG_SIDE_PX, False, False),),
    "2 passes (+ mirrored)": ((INFERENCE_LONG_SIDE_PX, False, False), (INFERENCE_LONG_SIDE_PX, True, False)),
    "2 passes (+ upside down)": ((INFERENCE_LONG_SIDE_PX, False, False), (INFERENCE_LONG_SIDE_PX, False, True)),
    "4 flips": Inference(vflip=True).passes,
}
DOUBLE = {"1 pass at 2x": ((2 * INFERENCE_LONG_SIDE_PX, False, False),),
          "1x + 2x": ((INFERENCE_LONG_SIDE_PX, False, False), (2 * INFERENCE_LONG_SIDE_PX, False, False))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("split", type=Path)
    parser.add_argument("--limit", type=int, default=None)
    parser.add_argument("--with-double-scale", action="store_true")
    parser.add_argument("--weights", type=Path, default=SHIPPED_WEIGHTS, help="safetensors (default: the shipped)")
    args = parser.parse_args()
    model = load_checkpoint(args.weights).eval()
    device = torch.device("cpu")
    plans = dict(PLANS, **(DOUBLE if args.with_double_scale else {}))
    passes = sorted({p for plan in plans.values() for p in plan}, key=lambda p: (p[0], p[1], p[2]))
    scores = {(name, refined): MaskScores() for name in plans for refined in (False, True)}
    pass_s = {p: 0.0 for p in passes}
    refine_s = 0.0
    samples = list_split(args.split)[:args.limit]
    for sample in samples:
        rgb = read_image(sample.image)
        truth = read_mask(sample.mask, rgb.shape[:2])
        probability = {}
        for side, mirrored, upside_down in passes:
            started = time.perf_counter()
            p = predict_probability(model, flipped(rgb, mirrored, upside_down), device, side)
            probability[(side, mirrored, upside_down)] = flipped(p, mirrored, upside_down)
            pass_s[(side, mirrored, upside_down)] += time.perf_counter() - started
        for name, plan in plans.items():
            mean = np.mean([probability[p] for p in plan], axis=0)
            scores[(name, False)].add(mean > 0.5, truth)
            started = time.perf_counter()
            refined = edge_refined(rgb, mean, min(p[0] for p in plan), OUTPUT_STRIDE_PX, Inference().guided_eps)
            refine_s += time.perf_counter() - started
            scores[(name, True)].add(refined > 0.5, truth)
    n = len(samples)
    refine_each = refine_s / (n * len(plans))
    print(f"{n} images of {args.split}; weights {args.weights}; threshold 0.5; torch threads {torch.get_num_threads()}")
    print(f"{'plan':28s} {'refined':>8s} {'IoU':>7s} {'F1':>7s} {'s/image':>8s}")
    for (name, refined), s in scores.items():
        seconds = sum(pass_s[p] for p in plans[name]) / n + (refine_each if refined else 0.0)
        print(f"{name:28s} {str(refined):>8s} {s.iou:7.4f} {s.f1:7.4f} {seconds:8.3f}")


if __name__ == "__main__":
    main()
