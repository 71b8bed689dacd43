"""Segmentation stage: a weld mask and a weld probability map for every image of a capture.

``segment(capture, run)`` writes ``run/masks/NAME.png`` (0 / 255, full resolution) and
``run/masks/NAME_prob.png`` (weld probability as uint8, 0-255) and ``run/masks/segment.json``.
The ``oracle`` segmenter copies the simulation's ground-truth masks instead: it exists for
error-budget experiments (how good would the seam be with perfect masks) and says so in its
output; the pipeline's default is the learned model.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import torch

from weldmap.errors import InputFileError
from weldmap.io.capture import read_capture
from weldmap.io.masks import SEGMENT_REPORT
from weldmap.io.stage_record import is_done, options_doc, stage_key, write_record
from weldmap.seg.data import read_image
from weldmap.seg.model import bf16_outruns_twin, load_checkpoint, predict_mean_probability, use_bf16
from weldmap.seg.onnx_twin import OnnxSegmenter, twin_of, twin_session
from weldmap.seg.options import SegmentOptions

SHIPPED_WEIGHTS = Path(__file__).resolve().parent / "weights" / "segformer_b0_weld.safetensors"


PROGRESS_RECORD = ".segment_progress.json"
"""The images already segmented by a run that has not finished, with its key: a rerun with the
same key goes on from the next image."""


def _write_png(path: Path, image: np.ndarray) -> None:
    partial = path.with_name(f".{path.name}.partial.png")
    if not cv2.imwrite(str(partial), image):
        raise OSError(f"could not write {partial}")
    partial.replace(path)


def _segmenter(weights: Path, options: SegmentOptions, device: torch.device):
    """(the model or its ONNX twin, "torch" or "onnxruntime", whether torch runs it in bfloat16) as
    options.backend and options.bf16 ask. Auto takes the twin on a CPU unless bfloat16 is asked for
    or, unasked, outruns it (bf16_outruns_twin)."""
    if options.backend == "onnxruntime":
        if not twin_of(weights).is_file():
            raise InputFileError(f"no ONNX twin of {weights} at {twin_of(weights)}: make it with `weldmap export-onnx "
                                 f"{weights}`, or segment with backend torch")
        return OnnxSegmenter(twin_of(weights), weights), "onnxruntime", False
    wants_bf16 = bf16_outruns_twin() if options.bf16 is None else options.bf16
    if options.backend == "auto" and device.type == "cpu" and not wants_bf16:
        twin = twin_session(weights)
        if twin is not None:
            return twin, "onnxruntime", False
    return load_checkpoint(weights).to(device), "torch", use_bf16(options.bf16, device)


def segment(capture_dir: Path, run_dir: Path, options: SegmentOptions = SegmentOptions(),
            progress: Callable[[str, int, int], None] | None = None) -> Path:
    progress = progress or (lambda stage, done, total: None)
    capture = read_capture(capture_dir)
    out = Path(run_dir) / "masks"
    report_path = out / SEGMENT_REPORT
    weights = options.weights or SHIPPED_WEIGHTS
    truth = Path(capture_dir) / "gt" / "masks"
    if options.segmenter == "oracle":
        if not truth.is_dir():
            raise InputFileError(f"the oracle segmenter needs {truth}: only simulated captures have true masks")
        sources = {image: truth / f"{image.stem}.png" for image in capture.images}
        for image, source in sources.items():
            if not source.is_file():
                raise InputFileError(f"{source} is missing for image {image.name}")
        inputs = [*capture.images, *sources.values()]
    else:
        if not Path(weights).is_file():
            raise InputFileError(f"no segmentation weights at {weights}: train them with `weldmap train` and pass "
                                 "--weights, or use the oracle segmenter on simulated captures")
        # the twin runs in place of the weights where it exists, so it is an input too
        inputs = [*capture.images, Path(weights), *[p for p in [twin_of(Path(weights))] if p.is_file()]]
    key = stage_key(options, inputs)
    if is_done(report_path, key) and not options.overwrite:
        return out
    # an unfinished run with the same key goes on; anything else of ours in the folder is stale
    progress_path = out / PROGRESS_RECORD
    done: list[str] = []
    if not options.overwrite and is_done(progress_path, key):
        done = json.loads(progress_path.read_text())["done"]
    elif out.is_dir():
        for path in [*out.glob("*.png"), report_path, progress_path]:
            path.unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    bf16 = None  # the oracle runs no model
    model = device = None
    backend = None
    if options.segmenter == "model":
        device = torch.device("cuda" if torch.cuda.is_available() else "cpu")
        model, backend, bf16 = _segmenter(Path(weights), options, device)
    for i, image in enumerate(capture.images):
        if image.stem not in done:
            if options.segmenter == "oracle":
                weld = cv2.imread(str(sources[image]), cv2.IMREAD_UNCHANGED)
                probability_u8 = weld
            else:
                probability = predict_mean_probability(model, read_image(image), device, options.inference, bf16)
                weld = (probability > options.inference.threshold).astype(np.uint8) * 255
                probability_u8 = np.round(probability * 255).astype(np.uint8)
            _write_png(out / f"{image.stem}.png", weld)
            _write_png(out / f"{image.stem}_prob.png", probability_u8)
            done.append(image.stem)
            write_record(progress_path, {"done": done}, key)
        progress("segment", i + 1, len(capture.images))
    report = {"segmenter": options.segmenter, "n_images": len(capture.images),
              "weights": str(weights) if options.segmenter == "model" else None,
              "oracle": options.segmenter == "oracle", "seconds": time.perf_counter() - started,
              "backend": backend, "bf16": bf16, "options": options_doc(options)}
    write_record(report_path, report, key)
    progress_path.unlink(missing_ok=True)
    return out
