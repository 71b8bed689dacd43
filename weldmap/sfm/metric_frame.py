"""The metric marker frame: triangulate AprilTag corners with the reconstructed cameras and fit
the similarity that carries the reconstruction onto the printed layout."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from weldmap.errors import WeldmapError
from weldmap.io.markers import MarkerLayout
from weldmap.io.views import RegisteredImage, undistort_px
from weldmap.sfm import colmap
from weldmap.sfm.tags import TagDetections
from weldmap.sfm.triangulate import dlt

MAX_CORNER_REPROJECTION_PX = 2.0  # an observation further off than this is a misdetection
MIN_VIEWS_PER_CORNER = 2


@dataclass(frozen=True)
class TriangulatedCorner:
    """point: (3,) in the reconstruction's frame; views: images whose observation was kept;
    reprojection_px: their RMS reprojection error."""

    point: np.ndarray
    views: tuple[str, ...]
    reprojection_px: float


def _reprojection_px(image: RegisteredImage, point: np.ndarray, pixel: np.ndarray) -> float:
    T_cam_world = np.linalg.inv(image.T_world_cam)
    p_cam = T_cam_world[:3, :3] @ point + T_cam_world[:3, 3]
    if p_cam[2] <= 0:
        return np.inf
    projected, _ = cv2.projectPoints(p_cam[None], np.zeros(3), np.zeros(3), image.camera.K,
                                     np.asarray(image.camera.distortion))
    return float(np.linalg.norm(projected.ravel() - pixel))


def triangulate_tag_corners(detections: list[TagDetections], images: dict[str, RegisteredImage]
                            ) -> dict[tuple[int, int], TriangulatedCorner]:
    """Every tag corner seen in at least two registered images, with misdetected observations dropped."""
    observed: dict[tuple[int, int], list[tuple[str, np.ndarray]]] = {}
    for det in detections:
        if det.image not in images:
            continue
        for tag_id, corners in det.corners_px.items():
            for k in range(4):
                observed.setdefault((tag_id, k), []).append((det.image, corners[k]))
    out = {}
    for key, obs in observed.items():
        kept = list(obs)
        while len(kept) >= MIN_VIEWS_PER_CORNER:
            point = dlt(np.stack([np.linalg.inv(images[name].T_world_cam) for name, _ in kept]),
                        np.stack([undistort_px(images[name].camera, px[None])[0] for name, px in kept]))
            errors = np.array([_reprojection_px(images[name], point, px) for name, px in kept])
            worst = int(np.argmax(errors))
            if errors[worst] <= MAX_CORNER_REPROJECTION_PX:
                out[key] = TriangulatedCorner(point, tuple(n for n, _ in kept), float(np.sqrt(np.mean(errors**2))))
                break
            kept.pop(worst)
    return out


@dataclass(frozen=True)
class MarkerFrameFit:
    """T_marker_model: similarity (4x4, scale in the rotation block) from the reconstruction's
    frame to the marker frame. residual_mm: RMS corner distance after the fit, over the tags
    used; tag_residual_mm: per tag; rejected: tags left out as inconsistent with the layout."""

    T_marker_model: np.ndarray
    scale: float
    residual_mm: float
    tag_residual_mm: dict[int, float]
    used: tuple[int, ...]
    rejected: tuple[int, ...] = ()
    unknown_ids: tuple[int, ...] = field(default=())


def fit_marker_frame(corners: dict[tuple[int, int], TriangulatedCorner], layout: MarkerLayout,
                     ransac_threshold_m: float = 0.003, reject_above_m: float = 0.002) -> MarkerFrameFit:
    """Similarity from triangulated corners to the layout, robust to tags that do not fit.

    LO-RANSAC finds the consensus; tags whose mean corner residual exceeds reject_above_m are
    then dropped (a misdetected or moved tag) and the fit is refined on the rest.
    """
    by_id = layout.by_id()
    unknown = tuple(sorted({tag for tag, _ in corners} - set(by_id)))
    keys = sorted(k for k in corners if k[0] in by_id)
    tags = sorted({k[0] for k in keys})
    if len(tags) < 2:
        raise WeldmapError(f"only {len(tags)} tag(s) of the layout were triangulated (seen in two or more registered "
                           f"images); the metric frame needs at least 2: put the marker sheets in more views"
                           + (f"; detected ids {list(unknown)} are not in the marker file" if unknown else ""))
    src = np.array([corners[k].point for k in keys])
    tgt = np.array([by_id[k[0]].corners_m[k[1]] for k in keys])
    T = colmap.estimate_similarity(src, tgt, ransac_threshold_m)
    used = list(tags)
    for _ in range(3):
        residual = np.linalg.norm(src @ T[:3, :3].T + T[:3, 3] - tgt, axis=1)
        per_tag = {t: float(np.mean([r for k, r in zip(keys, residual) if k[0] == t])) for t in tags}
        used = [t for t in tags if per_tag[t] <= reject_above_m]
        if len(used) < 2:
            worst = sorted(per_tag.items(), key=lambda kv: -kv[1])[:5]
            raise WeldmapError("the marker file disagrees with the detections: after the fit the tags are off by "
                               + ", ".join(f"tag {t}: {r * 1000:.1f} mm" for t, r in worst)
                               + "; check tag size, pitch and ids in the marker file, and the lens: with "
                               "cameras.json from another camera (or wrong), the reconstruction's shape bends "
                               "(remove it, or pass --refine-intrinsics)")
        mask = np.array([k[0] in used for k in keys])
        T = colmap.fit_similarity(src[mask], tgt[mask])
    residual = np.linalg.norm(src @ T[:3, :3].T + T[:3, 3] - tgt, axis=1)
    per_tag = {t: float(np.mean([r for k, r in zip(keys, residual) if k[0] == t])) * 1000 for t in tags}
    mask = np.array([k[0] in used for k in keys])
    scale = float(np.cbrt(np.linalg.det(T[:3, :3])))
    return MarkerFrameFit(T, scale, float(np.sqrt(np.mean(residual[mask] ** 2))) * 1000, per_tag, tuple(used),
                          tuple(t for t in tags if t not in used), unknown)
