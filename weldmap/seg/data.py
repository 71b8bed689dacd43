"""Segmentation datasets on disk: ``images/`` and ``masks/`` of the same names.

Layout of a dataset folder (made by ``cell dataset`` or by hand for real photos)::

    DIR/train/images/NAME.jpg|png   DIR/train/masks/NAME.png
    DIR/val/...                     DIR/test/...  (any split may be absent)

A mask is a single-channel 8-bit PNG of the image's size: 0 = background, 255 = weld
(1 is accepted for weld too). Nothing else is allowed, so a mistake cannot train silently.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from weldmap.errors import InputFileError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")
WELD_VALUES = (1, 255)
MIN_SIDE_PX = 32  # below this the encoder's four stride-2 stages leave nothing to classify


@dataclass(frozen=True)
class Sample:
    image: Path
    mask: Path


def list_split(split_dir: Path) -> list[Sample]:
    """Matched (image, mask) pairs of one split, by name; unmatched names are an error."""
    images_dir, masks_dir = Path(split_dir) / "images", Path(split_dir) / "masks"
    if not images_dir.is_dir() or not masks_dir.is_dir():
        raise InputFileError(f"{split_dir} needs images/ and masks/ folders (see weldmap/seg/data.py)")
    images = {p.stem: p for p in images_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES}
    masks = {p.stem: p for p in masks_dir.iterdir() if p.suffix.lower() == ".png"}
    lonely_images, lonely_masks = sorted(set(images) - set(masks)), sorted(set(masks) - set(images))
    if lonely_images or lonely_masks:
        raise InputFileError(f"{split_dir}: images without masks {lonely_images[:5]}, masks without images "
                             f"{lonely_masks[:5]}; every image needs a mask of the same name")
    if not images:
        raise InputFileError(f"{images_dir} holds no images")
    return [Sample(images[k], masks[k]) for k in sorted(images)]


def truncation_of(path: Path) -> str | None:
    """Why a JPEG or PNG file is cut short (decoders fill the missing rows with grey and go on), or None."""
    suffix = Path(path).suffix.lower()
    with open(path, "rb") as f:
        f.seek(0, 2)
        f.seek(max(f.tell() - 64, 0))
        tail = f.read()
    if suffix in (".jpg", ".jpeg") and b"\xff\xd9" not in tail:
        return "its JPEG data ends without an end-of-image marker (a truncated file)"
    if suffix == ".png" and b"IEND" not in tail:
        return "its PNG data ends before the IEND chunk (a truncated file)"
    return None


def read_image(path: Path) -> np.ndarray:
    """RGB uint8 (H, W, 3); grey images are expanded, 16-bit ones scaled to 8 bits, truncated, tiny or
    unreadable ones refused."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputFileError(f"{path} cannot be read (truncated or not an image); remove or replace it")
    cut = truncation_of(path)
    if cut:
        raise InputFileError(f"{path}: {cut}; copy it again from the camera or remove it")
    if img.dtype == np.uint16:
        img = np.round(img / 257.0).astype(np.uint8)
    elif img.dtype != np.uint8:
        raise InputFileError(f"{path} holds {img.dtype} pixels; give 8- or 16-bit images (JPEG or PNG)")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    if min(img.shape[:2]) < MIN_SIDE_PX:
        raise InputFileError(f"{path} is {img.shape[1]}x{img.shape[0]} px; images need at least {MIN_SIDE_PX} px a side")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def read_mask(path: Path, shape: tuple[int, int]) -> np.ndarray:
    """Boolean weld mask (H, W); values other than 0, 1 and 255 are refused."""
    mask = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if mask is None or mask.ndim != 2:
        raise InputFileError(f"{path} must be a single-channel 8-bit PNG")
    if mask.shape != shape:
        raise InputFileError(f"{path} is {mask.shape[1]}x{mask.shape[0]} px but its image is {shape[1]}x{shape[0]}")
    values = set(np.unique(mask).tolist())
    if not values <= {0, *WELD_VALUES}:
        raise InputFileError(f"{path} holds values {sorted(values - {0, *WELD_VALUES})[:5]}; masks may hold 0 "
                             "(background) and 255 or 1 (weld) only")
    return mask > 0
