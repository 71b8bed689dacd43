"""The drawing's weld lines (``seam_prior.json``): where the user expects welds before any photo.

Polylines in the workpiece frame, which is the marker frame (``markers.json`` gives the tags in
it), and how far the welds may lie from them. The capture plans its views along them; localize
checks every seam it found against them, where a capture folder holds one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from weldmap.errors import InputFileError
from weldmap.eval.seam_eval import densify

SEAM_PRIOR_FILE = "seam_prior.json"
SAMPLE_SPACING_M = 0.0005  # the lines are densified to this before distances are taken
SEAM_PRIOR_FORMAT = ('a CAD-level guess of the weld lines: {"frame": "workpiece", "polylines": [[[x, y, z], ...]], '
                     '"uncertainty_m": 0.01}')


@dataclass(frozen=True)
class SeamPrior:
    """Polylines (each (N, 3), metres, workpiece frame) and how far off the guess may be (m)."""

    polylines_m: tuple[np.ndarray, ...]
    uncertainty_m: float

    def steep_share(self, min_slope_deg: float = 45.0) -> float:
        """The share of the seams' length that runs steeper than min_slope_deg to the table: down
        a wall, as a lying pipe's or tube's girth seam does on either side."""
        steps = [np.diff(line, axis=0) for line in self.polylines_m if len(line) > 1]
        if not steps:
            return 0.0
        step = np.concatenate(steps)
        length = np.linalg.norm(step, axis=1)
        steep = np.abs(step[:, 2]) > np.sin(np.radians(min_slope_deg)) * length
        return float(length[steep].sum() / max(length.sum(), 1e-12))

    @cached_property
    def _samples(self) -> cKDTree:
        """The lines' points every SAMPLE_SPACING_M or closer, one line after the other, in a tree: made
        once, as every seam of every lifting is measured against them."""
        return cKDTree(np.concatenate([densify(line, False, SAMPLE_SPACING_M) for line in self.polylines_m]))

    def nearest(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) each point's distance to the nearest of the lines, and (N,) where on them: the index of
        the nearest of their samples, every SAMPLE_SPACING_M along each line in turn."""
        return self._samples.query(np.reshape(points_m, (-1, 3)))

    def distance_m(self, points_m: np.ndarray) -> np.ndarray:
        """(N,) each point's distance to the nearest of the lines."""
        return self.nearest(points_m)[0]

    def to_json(self, path: Path) -> None:
        doc = {"frame": "workpiece", "units": "m", "uncertainty_m": self.uncertainty_m,
               "polylines": [np.round(line, 7).tolist() for line in self.polylines_m]}
        Path(path).write_text(json.dumps(doc) + "\n")

    @classmethod
    def from_json(cls, path: Path) -> SeamPrior:
        path = Path(path)
        if not path.is_file():
            raise InputFileError(f"seam prior {path} does not exist; write one ({SEAM_PRIOR_FORMAT})")
        try:
            doc = json.loads(path.read_text())
            lines = tuple(np.asarray(p, float).reshape(-1, 3) for p in doc["polylines"])
            uncertainty = float(doc.get("uncertainty_m", 0.01))
        except (KeyError, ValueError, TypeError, json.JSONDecodeError) as err:
            raise InputFileError(f"{path} is not a seam prior ({err}): it needs \"polylines\" (lists of [x, y, z] "
                                 "in metres, workpiece frame) and optionally \"uncertainty_m\"") from err
        if doc.get("frame", "workpiece") not in ("workpiece", "marker"):
            raise InputFileError(f"{path} gives its lines in the frame {doc['frame']!r}: give them in the workpiece "
                                 "frame, the one markers.json places the tags in")
        if not lines or not all(len(line) and np.isfinite(line).all() for line in lines):
            raise InputFileError(f"{path} holds an empty or non-finite polyline: give each weld line as at least "
                                 "one [x, y, z] point in metres")
        if not uncertainty > 0:
            raise InputFileError(f"{path}: uncertainty_m is {uncertainty}; give how far the welds may lie from the "
                                 "lines, in metres (for example 0.01)")
        return cls(lines, uncertainty)
