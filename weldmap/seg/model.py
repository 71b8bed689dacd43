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
from weldmap.seg.guided import guided_filter
from weldmap.seg.options import INFERENCE_LONG_SIDE_PX, Inference

NUM_CLASSES = 2  # background, weld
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


def bf16_outruns_twin() -> bool:
    """Whether torch in bfloat16 runs the segmenter faster on this CPU than its float32 ONNX twin
    in ONNX Runtime: with AMX (twice float32's speed in torch). With AVX512-BF16 alone (an AMD
    EPYC, 2 cores) the twin was faster: the ci capture's segment stage 16.3 and 16.6 s against 18.4
    and 19.8 s, IoU 0.9036 against 0.9037."""
    return bool(torch.cpu._is_amx_tile_supported())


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


GRID_PX = 32
"""The encoder's coarsest cell: its stages halve the grid after a stride-4 start, and the decoder
resizes every stage to the first one's size. On a side that is no multiple of this the halvings
round up, and that resize shifts the coarse stages' features by up to one of their cells at the
far side (the coarsest: 4 px at the bottom of a 960x540 input, 28 px at 1600x900); training
crops are multiples, so inference pads to them too."""


def padded_to_grid(img: np.ndarray) -> np.ndarray:
    """img extended at its bottom and right, mirrored, to the next multiple of GRID_PX a side."""
    h, w = img.shape[:2]
    bottom, right = -h % GRID_PX, -w % GRID_PX
    if not (bottom or right):
        return img
    return cv2.copyMakeBorder(img, 0, bottom, 0, right, cv2.BORDER_REFLECT_101)


def flipped(a: np.ndarray, left_right: bool, upside_down: bool) -> np.ndarray:
    """a (H, W, ...) mirrored left-right and/or turned upside down, contiguous; its own inverse."""
    if left_right:
        a = a[:, ::-1]
    if upside_down:
        a = a[::-1]
    return np.ascontiguousarray(a)


def pass_input(rgb: np.ndarray, long_side_px: int | None, mirrored: bool, upside_down: bool = False) -> np.ndarray:
    """The pixels one pass of the model sees: rgb, mirrored left-right and turned upside down if
    asked (flipped), resized (model_input) and padded to the grid (padded_to_grid)."""
    return padded_to_grid(model_input(flipped(rgb, mirrored, upside_down), long_side_px))


@torch.no_grad()
def predict_probability(model: SegformerForSemanticSegmentation, rgb: np.ndarray, device: torch.device,
                        long_side_px: int | None = INFERENCE_LONG_SIDE_PX, bf16: bool = False) -> np.ndarray:
    """Weld probability (H, W) float32 at the image's resolution; the model (or its ONNX twin, an
    OnnxSegmenter) sees the image with its longer side resized to long_side_px (None: as it is),
    padded to its grid (padded_to_grid), in bfloat16 autocast if asked (torch only)."""
    img = model_input(rgb, long_side_px)
    seen = padded_to_grid(img)
    if isinstance(model, SegformerForSemanticSegmentation):
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            logits = model(pixel_values=to_tensor(seen).to(device)).logits
    else:  # its ONNX twin (weldmap.seg_onnx.OnnxSegmenter)
        logits = torch.from_numpy(model.logits(to_tensor(seen).numpy()))
    return probability_of(logits, seen.shape[:2], img.shape[:2], rgb.shape[:2])


@torch.no_grad()
def probability_of(logits: torch.Tensor, padded_hw: tuple[int, int], input_hw: tuple[int, int],
                   image_hw: tuple[int, int]) -> np.ndarray:
    """The weld probability (H, W) of the model's logits (1, 2, h, w) on an input of input_hw padded to
    padded_hw, at the image's resolution: upsampled to the padded input's pixels (four exactly), cropped
    to the input, then resized to the image."""
    up = F.interpolate(logits.float(), size=padded_hw, mode="bilinear", align_corners=False)
    up = up[:, :, :input_hw[0], :input_hw[1]]
    if tuple(input_hw) != tuple(image_hw):
        up = F.interpolate(up, size=image_hw, mode="bilinear", align_corners=False)
    return torch.softmax(up, dim=1)[0, 1].cpu().numpy()


def edge_refined(rgb: np.ndarray, probability: np.ndarray, long_side_px: int | None, radius_px: int,
                 eps: float) -> np.ndarray:
    """probability (H, W) with its edges drawn onto the image's colour edges: a guided filter
    (weldmap.seg.guided, He et al.) with rgb as the guide, at the resolution of a pass at
    long_side_px, clipped to [0, 1]. The model's edges are spread over a cell of its output grid
    (OUTPUT_STRIDE_PX input px) by the upsampling, so a window of about one cell is what the
    filter needs; on the 120 validation images it raised one pass at 960 px from IoU 0.889 to
    0.917 (radius 4 px, eps 1e-3; radius 3: 0.915, 5: 0.918), for 0.04 s a 960x540 image."""
    h, w = rgb.shape[:2]
    guide = model_input(rgb, long_side_px)
    size = guide.shape[:2]
    seen = probability if size == (h, w) else resize_image(probability, size[1], size[0])
    refined = guided_filter(guide.astype(np.float32) / 255.0, np.asarray(seen, np.float32), radius_px, eps)
    if size != (h, w):
        refined = resize_image(refined, w, h)
    return np.clip(refined, 0.0, 1.0)


def focus_box(probability: np.ndarray, above: float, margin: float) -> tuple[slice, slice] | None:
    """(rows, columns) of the box round the pixels of probability (H, W) above `above`, grown by
    margin times the longer side each way and clipped to the image; None where none is above."""
    weld = probability > above
    rows, cols = np.flatnonzero(weld.any(axis=1)), np.flatnonzero(weld.any(axis=0))
    if not len(rows):
        return None
    h, w = probability.shape
    grow = int(np.ceil(margin * max(h, w)))
    return (slice(max(int(rows[0]) - grow, 0), min(int(rows[-1]) + 1 + grow, h)),
            slice(max(int(cols[0]) - grow, 0), min(int(cols[-1]) + 1 + grow, w)))


def side_in_box(long_side_px: int | None, crop_shape: tuple[int, ...], image_shape: tuple[int, ...]) -> int | None:
    """The longer side (px) to resize a crop of an image to, for a pass that resizes the whole
    image's longer side to long_side_px: the crop keeps the whole image's scale (None: as it is)."""
    if long_side_px is None:
        return None
    return int(round(long_side_px * max(crop_shape[:2]) / max(image_shape[:2])))


def _pass_in_box(model: SegformerForSemanticSegmentation, rgb: np.ndarray, device: torch.device,
                 long_side_px: int | None, mirrored: bool, upside_down: bool, bf16: bool,
                 box: tuple[slice, slice] | None, stand_in: np.ndarray) -> np.ndarray:
    """One pass's probability (H, W), the model run on rgb[box] at the scale the pass gives the
    whole image; stand_in outside the box (all of it when box is None)."""
    if box is None:
        return stand_in.copy()
    crop = rgb[box]
    side = side_in_box(long_side_px, crop.shape, rgb.shape)
    probability = flipped(predict_probability(model, flipped(crop, mirrored, upside_down), device, side, bf16),
                          mirrored, upside_down)
    if probability.shape == stand_in.shape:  # the box is the whole image
        return probability
    out = stand_in.copy()
    out[box] = probability
    return out


def predict_mean_probability(model: SegformerForSemanticSegmentation, rgb: np.ndarray, device: torch.device,
                             inference: Inference, bf16: bool = False) -> np.ndarray:
    """Weld probability (H, W) float32 at the image's resolution: the mean over inference's
    passes (those after the first within its focus box, see Inference.focus_probability),
    refined at the coarsest pass's resolution where the plan says so."""
    (side, mirrored, upside_down), *later = inference.passes
    first = flipped(predict_probability(model, flipped(rgb, mirrored, upside_down), device, side, bf16),
                    mirrored, upside_down)
    h, w = rgb.shape[:2]
    box = (slice(0, h), slice(0, w)) if inference.focus_probability is None else \
        focus_box(first, inference.focus_probability, inference.focus_margin)
    total = first.copy()
    for side, mirrored, upside_down in later:
        total += _pass_in_box(model, rgb, device, side, mirrored, upside_down, bf16, box, first)
    mean = total / inference.n_passes
    if inference.guided_radius_px is None:
        return mean
    coarsest = min(inference.long_sides_px, key=lambda side: side or max(rgb.shape[:2]))
    return edge_refined(rgb, mean, coarsest, inference.guided_radius_px, inference.guided_eps)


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
    expected = model.state_dict()
    wrong = [f"{name} {tuple(tensor.shape)} instead of {tuple(expected[name].shape)}" for name, tensor in state.items()
             if name in expected and tensor.shape != expected[name].shape]
    if wrong:
        raise InputFileError(f"{path} does not fit SegFormer-B0: tensors of another shape: {', '.join(wrong[:3])}"
                             + (f" and {len(wrong) - 3} more" if len(wrong) > 3 else ""))
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise InputFileError(f"{path} does not fit SegFormer-B0: missing {missing[:3]}, unexpected {unexpected[:3]}")
    return model.eval()
