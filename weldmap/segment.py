"""Segmentation stage: a weld mask and a weld probability map for every image of a capture.

``segment(capture, run)`` writes ``run/masks/NAME.png`` (0 / 255, full resolution) and
``run/masks/NAME_prob.png`` (weld probability as uint8, 0-255) and ``run/masks/segment.json``.
The ``oracle`` segmenter copies the simulation's ground-truth masks instead: it exists for
error-budget experiments (how good would the seam be with perfect masks) and says so in its
output; the pipeline's default is the learned model.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
import torch

from weldmap.capture import read_capture
from weldmap.errors import InputFileError
from weldmap.segdata import read_image
from weldmap.segmodel import Inference, load_checkpoint, predict_mean_probability, use_bf16

SHIPPED_WEIGHTS = Path(__file__).resolve().parent / "weights" / "segformer_b0_weld.safetensors"


@dataclass(frozen=True)
class SegmentOptions:
    segmenter: Literal["model", "oracle"] = "model"
    """model: the learned SegFormer; oracle: the simulation's true masks (error budgets only)."""
    weights: Path | None = None
    """Checkpoint to use; default: the shipped weights."""
    inference: Inference = Inference()
    """The passes of the model whose mean is the probability map, its edge refinement and the
    mask's threshold: a pass at 960 px in four flips (as is, mirrored, upside down, both), refined,
    by default; weldmap.segmodel.FOUR_PASS adds twice the scale, for narrow beads."""
    bf16: bool | None = None
    """bfloat16 autocast; None: where the hardware runs it fast (twice the speed with AMX)."""
    overwrite: bool = False


def segment(capture_dir: Path, run_dir: Path, options: SegmentOptions = SegmentOptions(),
            progress: Callable[[str, int, int], None] | None = None) -> Path:
    progress = progress or (lambda stage, done, total: None)
    capture = read_capture(capture_dir)
    out = Path(run_dir) / "masks"
    report_path = out / "segment.json"
    if report_path.is_file() and not options.overwrite:
        return out
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    bf16 = None  # the oracle runs no model
    if options.segmenter == "oracle":
        truth = Path(capture_dir) / "gt" / "masks"
        if not truth.is_dir():
            raise InputFileError(f"the oracle segmenter needs {truth}: only simulated captures have true masks")
        for i, image in enumerate(capture.images):
            source = truth / f"{image.stem}.png"
            if not source.is_file():
                raise InputFileError(f"{source} is missing for image {image.name}")
            shutil.copy(source, out / f"{image.stem}.png")
            shutil.copy(source, out / f"{image.stem}_prob.png")
            progress("segment", i + 1, len(capture.images))
    else:
        weights = options.weights or SHIPPED_WEIGHTS
        if not Path(weights).is_file():
            raise InputFileError(f"no segmentation weights at {weights}: train them with `weldmap train` and pass "
                                 "--weights, or use the oracle segmenter on simulated captures")
        model = load_checkpoint(weights)
        device = torch.device("cuda" if torch.cuda.is_available() else "cpu")
        model.to(device)
        bf16 = use_bf16(options.bf16, device)
        for i, image in enumerate(capture.images):
            probability = predict_mean_probability(model, read_image(image), device, options.inference, bf16)
            weld = probability > options.inference.threshold
            cv2.imwrite(str(out / f"{image.stem}.png"), weld.astype(np.uint8) * 255)
            cv2.imwrite(str(out / f"{image.stem}_prob.png"), np.round(probability * 255).astype(np.uint8))
            progress("segment", i + 1, len(capture.images))
    report = {"segmenter": options.segmenter, "n_images": len(capture.images),
              "weights": str(options.weights or SHIPPED_WEIGHTS) if options.segmenter == "model" else None,
              "oracle": options.segmenter == "oracle", "seconds": time.perf_counter() - started,
              "bf16": bf16,
              "options": json.loads(json.dumps(asdict(options), default=str))}
    report_path.write_text(json.dumps(report, indent=1) + "\n")
    return out
