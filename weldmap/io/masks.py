"""The segment stage's weld masks as the stages after it read them: ``run/masks/NAME_prob.png``
(the weld probability), else ``run/masks/NAME.png`` (a 0/255 mask)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from weldmap.errors import InputFileError

SEGMENT_REPORT = "segment.json"
"""The segment stage's report in the masks folder, written last: its key says which masks those are."""

def read_weld_probabilities(mask_dir: Path, names: list[str]) -> tuple[dict[str, np.ndarray], list[str]]:
    """Weld probability (H, W) in [0, 1] per image name (the probability map where there is
    one), and the names that have neither file."""
    mask_dir = Path(mask_dir)
    if not mask_dir.is_dir():
        raise InputFileError(f"{mask_dir} does not exist: run `weldmap segment` first")
    probabilities, missing = {}, []
    for name in names:
        stem = Path(name).stem
        path = mask_dir / f"{stem}_prob.png"
        path = path if path.is_file() else mask_dir / f"{stem}.png"
        if not path.is_file():
            missing.append(name)
            continue
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None or image.ndim != 2:
            raise InputFileError(f"{path} is not a single-channel mask PNG")
        probabilities[name] = image.astype(np.float32) / (65535.0 if image.dtype == np.uint16 else 255.0)
    return probabilities, missing


def weld_pixels(mask_dir: Path, names: list[str], min_probability: float) -> dict[str, np.ndarray]:
    """Per image name, its pixels whose weld probability exceeds min_probability (bool); every
    name needs its mask."""
    probabilities, missing = read_weld_probabilities(mask_dir, names)
    if missing:
        raise InputFileError(f"{mask_dir} has no mask of {len(missing)} image(s) ({missing[:3]}): run `weldmap "
                             "segment` on the capture again")
    return {name: p > min_probability for name, p in probabilities.items()}
