"""The weld segmenter: transformers' SegFormer (B0, 2 classes) and its safetensors checkpoints."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from transformers import SegformerConfig, SegformerForSemanticSegmentation

from weldmap.errors import InputFileError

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
