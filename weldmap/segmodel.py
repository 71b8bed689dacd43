"""The weld segmenter: transformers' SegFormer (B0, 2 classes) and its safetensors checkpoints."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from transformers import SegformerConfig, SegformerForSemanticSegmentation

from weldmap.errors import InputFileError

NUM_CLASSES = 2  # background, weld
INFERENCE_LONG_SIDE_PX = 960
"""Images are segmented with their longer side resized to this, the synthetic dataset's width.
SegFormer predicts on a quarter-resolution grid; a perfect predictor on that grid would still
score IoU 0.95 on the held-out beads at 960 px (0.98 at 1440), while a model sees more of the
part around a bead at 960 px, which is what tells a fillet from the plate edge beside it (a model
trained at 0.9-2x scored 0.71 at 960 px and 0.67 at 1440 on the validation split; stage 6 of the
shipped weights, 0.875 at 960 there, scored 0.81, then 0.78, at 1440 after one and two epochs of
fine-tuning at 1.1-1.9x on 432x768 crops, and as it was 0.78 at 1440 against 0.82 at 960 on 100
test images)."""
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
