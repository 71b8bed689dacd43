"""AprilTag detection with sub-pixel corners, in the layout's corner order."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from weldmap.errors import InputFileError
from weldmap.io.markers import ARUCO_DICTIONARIES


@dataclass(frozen=True)
class TagDetections:
    """Tag corners found in one image: id -> (4, 2) pixels, top-left, top-right, bottom-right,
    bottom-left of the printed tag (OpenCV's order, which markers.json follows)."""

    image: str
    corners_px: dict[int, np.ndarray]


def detector_for(family: str) -> cv2.aruco.ArucoDetector:
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, ARUCO_DICTIONARIES[family]))
    params = cv2.aruco.DetectorParameters()
    # sub-pixel refinement on the image gradient; AprilTag's own refinement is biased by about
    # half a pixel against OpenCV's pixel-centre convention (measured on renders)
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 4
    params.cornerRefinementMinAccuracy = 0.01
    return cv2.aruco.ArucoDetector(dictionary, params)


def detect_tags(image_path: Path, detector: cv2.aruco.ArucoDetector) -> TagDetections:
    gray = cv2.imread(str(image_path), cv2.IMREAD_GRAYSCALE)
    if gray is None:
        raise InputFileError(f"{image_path} cannot be read as an image (truncated or not an image); remove or "
                             "replace it")
    corners, ids, _ = detector.detectMarkers(gray)
    found = {} if ids is None else {int(i): c.reshape(4, 2).astype(float) for c, i in zip(corners, ids.ravel())}
    return TagDetections(Path(image_path).name, found)
