"""The found seam drawn on the photo that sees most of it: what an episode localized, at a glance.

Drawn with the pipeline's own pose and intrinsics of that photo (``reconstruction/``), so where
the line sits on the bead is the reconstruction's and the localization's error together; the
true seam (``capture/gt/seam.csv``, the workpiece frame the markers define) is drawn thin on top
of it where the capture has one.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from weldmap.io.seam_map import read_seam_json
from weldmap.io.views import RegisteredImage, read_views

FOUND_BGR = (60, 220, 60)
TRUE_BGR = (220, 60, 220)
OUTPUT_LONG_SIDE_PX = 960
"""The picture's longer side: a README or report shows it at about that size."""


def _polylines_px(points_world_m: np.ndarray, image: RegisteredImage) -> list[np.ndarray]:
    """The points' pixel polylines in the image, broken where a point falls behind the camera or outside."""
    uv, z = image.project_px(points_world_m)
    inside = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < image.camera.width_px) & (uv[:, 1] >= 0) & \
        (uv[:, 1] < image.camera.height_px)
    pieces, start = [], None
    for k, keep in enumerate([*inside, False]):
        if keep and start is None:
            start = k
        elif not keep and start is not None:
            if k - start >= 2:
                pieces.append(uv[start:k])
            start = None
    return pieces


def _draw(photo: np.ndarray, pieces: list[np.ndarray], bgr: tuple[int, int, int], thickness: int) -> None:
    cv2.polylines(photo, [np.round(p).astype(np.int32) for p in pieces], False, bgr, thickness, cv2.LINE_AA)


def best_view(views: dict[str, RegisteredImage], seam_points_m: np.ndarray) -> str | None:
    """The registered image in which the most seam points project inside the frame (the first name of equals)."""
    counts = {name: sum(len(p) for p in _polylines_px(seam_points_m, image)) for name, image in sorted(views.items())}
    name = max(counts, key=counts.get, default=None)
    return name if name is not None and counts[name] > 0 else None


def write_seam_view(run: Path, path: Path) -> bool:
    """Write the picture; False (nothing written) where the run has no seam or no registered view of it."""
    run = Path(run)
    seam_json, reconstruction = run / "seam.json", run / "reconstruction"
    if not seam_json.is_file() or not (reconstruction / "poses.json").is_file():
        return False
    seams = read_seam_json(seam_json).seams
    if not seams:
        return False
    views = read_views(reconstruction)
    name = best_view(views, np.concatenate([s.points_m for s in seams]))
    photo = cv2.imread(str(run / "capture" / "images" / name)) if name else None
    if photo is None:
        return False
    scale = OUTPUT_LONG_SIDE_PX / max(photo.shape[:2])
    thickness = max(1, round(2 / scale))
    for seam in seams:
        points = np.vstack([seam.points_m, seam.points_m[:1]]) if seam.closed else seam.points_m
        _draw(photo, _polylines_px(points, views[name]), FOUND_BGR, 2 * thickness)
    truth = run / "capture" / "gt" / "seam.csv"
    if truth.is_file():
        from weldmap.io.ground_truth import read_seam_csv

        true_seam = read_seam_csv(truth)
        visible = np.where(true_seam.hidden[:, None], np.nan, true_seam.points_m)  # a gap where it touches the table
        for seam_id in np.unique(true_seam.seam_id):
            _draw(photo, _polylines_px(visible[true_seam.seam_id == seam_id], views[name]), TRUE_BGR, thickness)
    size = (round(photo.shape[1] * scale), round(photo.shape[0] * scale))
    cv2.imwrite(str(path), cv2.resize(photo, size, interpolation=cv2.INTER_AREA))
    return True
