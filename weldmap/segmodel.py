"""The weld segmenter: transformers' SegFormer (B0, 2 classes) and its safetensors checkpoints."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from transformers import SegformerConfig, SegformerForSemanticSegmentation

from weldmap.errors import InputFileError
from weldmap.segdata import MIN_SIDE_PX

NUM_CLASSES = 2  # background, weld
INFERENCE_LONG_SIDE_PX = 960
"""One pass of the model sees an image with its longer side resized to this, the synthetic
dataset's width. SegFormer predicts on a quarter-resolution grid; a perfect predictor on that
grid would still score IoU 0.95 on the held-out beads at 960 px (0.98 at 1440), while a model
sees more of the part around a bead at 960 px, which is what tells a fillet from the plate edge
beside it (a model trained at 0.9-2x scored 0.71 at 960 px and 0.67 at 1440 on the validation
split; stage 6 of the shipped weights, 0.875 at 960 there, scored 0.81, then 0.78, at 1440 after
one and two epochs of fine-tuning at 1.1-1.9x on 432x768 crops). FOUR_PASS below takes both."""
# ImageNet statistics: what SegFormer's pretrained encoders expect, kept for random init too
MEAN = np.array([0.485, 0.456, 0.406], np.float32)
STD = np.array([0.229, 0.224, 0.225], np.float32)


def build_model(pretrained_encoder: str | None = None) -> SegformerForSemanticSegmentation:
    """SegFormer-B0 with a 2-class head: random weights, or an encoder loaded by name (from the
    local cache or the hub) for users who have one, e.g. 'nvidia/mit-b0'."""
    if pretrained_encoder:
        return SegformerForSemanticSegmentation.from_pretrained(pretrained_encoder, num_labels=NUM_CLASSES,
                                                                ignore_mismatched_sizes=True)
    config = SegformerConfig(num_labels=NUM_CLASSES)  # the defaults are the B0 layout
    return SegformerForSemanticSegmentation(config)


def to_tensor(rgb: np.ndarray) -> torch.Tensor:
    """(H, W, 3) uint8 RGB -> (1, 3, H, W) normalized float."""
    x = (rgb.astype(np.float32) / 255.0 - MEAN) / STD
    return torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1)))[None]


def bf16_supported(device: torch.device) -> bool:
    """Whether bfloat16 autocast runs fast here (AMX or AVX512-BF16 on a CPU; Ampere or later on CUDA).
    oneDNN also accepts bfloat16 on plain AVX-512, where it is emulated and slower than float32
    (SegFormer-B0 at 960x540: 1.8 s against 1.4 s on such a Xeon), so the instructions are asked for."""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    return bool(torch.cpu._is_amx_tile_supported() or torch.cpu._is_avx512_bf16_supported())


def use_bf16(requested: bool | None, device: torch.device) -> bool:
    """The bf16 setting of a training or a segmentation: as requested, or (None) where it is fast."""
    return bf16_supported(device) if requested is None else requested


def resize_image(rgb: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """How images reach the model, in training and inference alike: by area when reduced,
    bilinear when enlarged."""
    enlarging = width_px * height_px > rgb.shape[0] * rgb.shape[1]
    return cv2.resize(rgb, (width_px, height_px), interpolation=cv2.INTER_LINEAR if enlarging else cv2.INTER_AREA)


def resize_mask(mask: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """A boolean mask resized as its image is (resize_image): a new pixel is weld where the bead
    covers at least half of it, so the label's edge stays on the image's edge (a nearest-neighbour
    pick would move it by up to half a pixel)."""
    return resize_image(mask.astype(np.float32), width_px, height_px) >= 0.5


def model_input(rgb: np.ndarray, long_side_px: int | None) -> np.ndarray:
    """rgb with its longer side resized to long_side_px (None: as it is)."""
    h, w = rgb.shape[:2]
    if not long_side_px or max(h, w) == long_side_px:
        return rgb
    f = long_side_px / max(h, w)
    return resize_image(rgb, int(round(w * f)), int(round(h * f)))


@torch.no_grad()
def predict_probability(model: SegformerForSemanticSegmentation, rgb: np.ndarray, device: torch.device,
                        long_side_px: int | None = INFERENCE_LONG_SIDE_PX, bf16: bool = False) -> np.ndarray:
    """Weld probability (H, W) float32 at the image's resolution; the model sees the image with its
    longer side resized to long_side_px (None: as it is), in bfloat16 autocast if asked."""
    h, w = rgb.shape[:2]
    img = model_input(rgb, long_side_px)
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
        logits = model(pixel_values=to_tensor(img).to(device)).logits
    up = F.interpolate(logits.float(), size=(h, w), mode="bilinear", align_corners=False)
    return torch.softmax(up, dim=1)[0, 1].cpu().numpy()


@dataclass(frozen=True)
class Inference:
    """How the model is run on an image: the weld probability is the mean of one pass per longer
    side in long_sides_px (None: the image as it is), each also on the image mirrored left-right
    when hflip is set; weld where that mean exceeds threshold. The default is one pass at the
    trained scale; FOUR_PASS is the more accurate, slower plan."""

    long_sides_px: tuple[int | None, ...] = (INFERENCE_LONG_SIDE_PX,)
    hflip: bool = False
    threshold: float = 0.5

    def __post_init__(self) -> None:
        if not self.long_sides_px:
            raise ValueError("Inference.long_sides_px is empty: give at least one longer side (px), or None")
        small = [s for s in self.long_sides_px if s is not None and s < MIN_SIDE_PX]
        if small:
            raise ValueError(f"Inference.long_sides_px {small}: a pass needs at least {MIN_SIDE_PX} px a side")
        if not 0.0 < self.threshold < 1.0:
            raise ValueError(f"Inference.threshold {self.threshold} must lie strictly between 0 and 1")

    @property
    def passes(self) -> tuple[tuple[int | None, bool], ...]:
        """(longer side px or None, mirrored) of every pass, in the order they run."""
        flips = (False, True) if self.hflip else (False,)
        return tuple((side, mirrored) for side in self.long_sides_px for mirrored in flips)

    @property
    def n_passes(self) -> int:
        return len(self.passes)


FOUR_PASS = Inference(long_sides_px=(INFERENCE_LONG_SIDE_PX, 2 * INFERENCE_LONG_SIDE_PX), hflip=True, threshold=0.4)
"""The trained scale and twice it, each also mirrored. SegFormer predicts on a quarter-resolution
grid, so at 960 px a 12 px bead spans three cells and its edges are interpolated; the pass at
1920 px places them on a grid twice as fine, while the pass at 960 px sees the part around the
bead that tells a fillet from the plate edge beside it. The mean is less peaked than one pass,
so its threshold (chosen on the 120 validation images) is lower. Pooled IoU / F1 with the
stage-8 weights on the 200 held-out test images: one pass at 960 px 0.868 / 0.929, at 1920 px
0.833 / 0.909; the mean of both 0.884 / 0.938 at 0.4; with both also mirrored 0.888 / 0.941 at
0.4 (0.878 at 0.5), for about sixteen times the time of one pass at 960 px (6.8 s against 0.43 s
for a 960x540 image in bfloat16 on 2 cores with AMX, benchmarks/segment_bench.py). On test_unseen,
whose farther cameras see narrower beads, one pass at 1920 px scores 0.737 against 0.569 at
960 px and FOUR_PASS 0.675: the scale at which the bead is seen matters most there. On the
default episode's capture (48 views at 1920x1080) FOUR_PASS scored IoU 0.925 against 0.903, but
the hybrid seam was 0.38 mm against 0.36 (the localizer's thresholds suit single-pass maps)."""


def predict_mean_probability(model: SegformerForSemanticSegmentation, rgb: np.ndarray, device: torch.device,
                             inference: Inference, bf16: bool = False) -> np.ndarray:
    """Weld probability (H, W) float32 at the image's resolution, the mean over inference's passes."""
    total = np.zeros(rgb.shape[:2], np.float32)
    for long_side, mirrored in inference.passes:
        if mirrored:
            total += predict_probability(model, np.ascontiguousarray(rgb[:, ::-1]), device, long_side, bf16)[:, ::-1]
        else:
            total += predict_probability(model, rgb, device, long_side, bf16)
    return total / inference.n_passes


def save_checkpoint(model: SegformerForSemanticSegmentation, path: Path, card: dict) -> None:
    """Weights as safetensors (no pickle) and a JSON card beside them (``<name>.json``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous() for k, v in model.state_dict().items()}
    save_file(state, str(path), metadata={"num_labels": str(NUM_CLASSES)})
    path.with_suffix(".json").write_text(json.dumps(card, indent=1) + "\n")


def load_checkpoint(path: Path) -> SegformerForSemanticSegmentation:
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"checkpoint {path} does not exist")
    try:
        state = load_file(str(path))
    except (SafetensorError, OSError, ValueError) as err:
        raise InputFileError(f"{path} is not a readable safetensors checkpoint ({err})") from err
    model = build_model()
    head = state.get("decode_head.classifier.weight")
    if head is None or head.shape[0] != NUM_CLASSES:
        classes = None if head is None else head.shape[0]
        raise InputFileError(f"{path} is a checkpoint for {classes} classes; the weld segmenter has {NUM_CLASSES}")
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise InputFileError(f"{path} does not fit SegFormer-B0: missing {missing[:3]}, unexpected {unexpected[:3]}")
    return model.eval()
