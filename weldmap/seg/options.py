"""What the segmentation stage runs with: the inference plan (passes, flips, edge refinement,
threshold) and the stage's options, apart from the model so that a configuration can name
them without loading torch."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from weldmap.seg.data import MIN_SIDE_PX

INFERENCE_LONG_SIDE_PX = 960
"""One pass of the model sees an image with its longer side resized to this, the training data's
width: at that scale the model sees enough of the part around a bead to tell a fillet from the
plate edge beside it (docs/experiments.md has the figures at other scales)."""
OUTPUT_STRIDE_PX = 4
"""SegFormer's logits come on a grid of this many input pixels; bilinear upsampling spreads a
bead's edge over about one such cell."""


@dataclass(frozen=True)
class Inference:
    """How the model is run on an image: the weld probability is the mean of one pass per longer
    side in long_sides_px (None: the image as it is), each also on the image mirrored left-right
    when hflip is set, and each of those also on the image turned upside down when vflip is set,
    its edges then refined on the image (edge_refined) unless guided_radius_px is None; weld
    where it exceeds threshold. The default is the trained scale, as is and mirrored: each
    flipped pass errs in places of its own, which the mean partly cancels. On 183 images of 32
    parts no training saw (benchmarks/inference_plan_bench.py, refined) the mirror bought 0.008
    IoU over one pass and the two upside-down passes 0.002 more, for twice the time; a pass that
    buys less than 0.005 is left out (docs/experiments.md). The mirrored pass sees only the box
    round what the first pass found (focus_probability): a fifth to a half of a capture's view, so
    it costs a quarter of the first on 2 AVX2 cores, at the same IoU on 26 parts no training saw."""

    long_sides_px: tuple[int | None, ...] = (INFERENCE_LONG_SIDE_PX,)
    hflip: bool = True
    vflip: bool = False
    threshold: float = 0.5
    guided_radius_px: int | None = OUTPUT_STRIDE_PX
    """Window radius of the guided filter, in pixels of the coarsest pass's input (None: no filter)."""
    guided_eps: float = 1e-3
    """The guided filter's regularization, in squared colour units (RGB in [0, 1]): the smaller,
    the more closely the probability's edges follow faint colour edges."""
    focus_probability: float | None = 0.05
    """Where set, the passes after the first see only the box round the first pass's probability
    above this, grown by focus_margin (None: every pass sees the whole image). Outside the box
    the first pass stands in for them: there it found no weld, and the mean of two passes could
    pass the threshold only where the other were surer than 2 threshold - this (0.95)."""
    focus_margin: float = 0.2
    """The box's growth each way, as a share of the image's longer side: the part round the bead
    the model sees to tell a fillet from the plate edge beside it (SegFormer's attention spans
    the whole input, so what the box leaves out changes the pass inside it: a margin of 0.1
    scored 0.003 IoU less than the whole image on the ci capture, 0.2 the same)."""

    def __post_init__(self) -> None:
        if not self.long_sides_px:
            raise ValueError("Inference.long_sides_px is empty: give at least one longer side (px), or None")
        small = [s for s in self.long_sides_px if s is not None and s < MIN_SIDE_PX]
        if small:
            raise ValueError(f"Inference.long_sides_px {small}: a pass needs at least {MIN_SIDE_PX} px a side")
        if not 0.0 < self.threshold < 1.0:
            raise ValueError(f"Inference.threshold {self.threshold} must lie strictly between 0 and 1")
        if self.guided_radius_px is not None and self.guided_radius_px < 1:
            raise ValueError(f"Inference.guided_radius_px {self.guided_radius_px} must be at least 1 "
                             "(or None: no filter)")
        if not self.guided_eps > 0.0:
            raise ValueError(f"Inference.guided_eps {self.guided_eps} must be positive")
        if self.focus_probability is not None and not 0.0 < self.focus_probability < self.threshold:
            raise ValueError(f"Inference.focus_probability {self.focus_probability} must lie between 0 and the "
                             f"threshold {self.threshold} (or None: every pass sees the whole image)")
        if self.focus_margin < 0.0:
            raise ValueError(f"Inference.focus_margin {self.focus_margin} cannot be negative")

    @property
    def passes(self) -> tuple[tuple[int | None, bool, bool], ...]:
        """(longer side px or None, mirrored, upside down) of every pass, in the order they run."""
        mirrors = (False, True) if self.hflip else (False,)
        turns = (False, True) if self.vflip else (False,)
        return tuple((side, mirrored, upside_down) for side in self.long_sides_px
                     for upside_down in turns for mirrored in mirrors)

    @property
    def n_passes(self) -> int:
        return len(self.passes)


TWO_SCALES = Inference(long_sides_px=(INFERENCE_LONG_SIDE_PX, 2 * INFERENCE_LONG_SIDE_PX), hflip=True, vflip=False,
                      threshold=0.45)
"""The trained scale and twice it, each also mirrored, refined at 960 px: the pass at 1920 px puts
a narrow bead's edges on a grid twice as fine (SegFormer predicts at a quarter of its input's
resolution), the one at 960 px sees the part around the bead. The mean is less peaked than one
pass, hence the lower threshold. With the shipped weights it scores below the default plan
(docs/experiments.md)."""


@dataclass(frozen=True)
class SegmentOptions:
    segmenter: Literal["model", "oracle"] = "model"
    """model: the learned SegFormer; oracle: the simulation's true masks (error budgets only)."""
    weights: Path | None = None
    """Checkpoint to use; default: the shipped weights."""
    inference: Inference = Inference()
    """The passes of the model whose mean is the probability map, its edge refinement and the
    mask's threshold: a pass at 960 px as is and mirrored, refined, by default; TWO_SCALES adds
    twice the scale, for narrow beads."""
    backend: Literal["auto", "torch", "onnxruntime"] = "auto"
    """What runs the model: onnxruntime (its ONNX twin beside the weights, `weldmap export-onnx`;
    faster than torch on CPUs at the same probabilities), torch, or auto: the
    twin where it exists for these weights and neither bfloat16 nor a GPU is in use, else torch."""
    bf16: bool | None = None
    """bfloat16 autocast; None: with the auto backend on a CPU only with AMX (twice float32's speed;
    elsewhere the float32 ONNX twin runs faster, weldmap.seg.model.bf16_outruns_twin), with torch
    where the hardware runs it (AMX, AVX512-BF16, a GPU)."""
    overwrite: bool = False
