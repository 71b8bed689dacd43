"""Ground truth as simulated captures store it: the seams (``seam.csv``, as scenes store them) and
the part's surface (``gt/part_surface.ply``); read only by evaluation and tests."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from weldmap.errors import InputFileError

SEAM_COLUMNS = ("seam_id", "x", "y", "z")
PART_SURFACE_FILE = "part_surface.ply"
"""In a capture's gt/: the part's visible surface (its meshes and weld beads, no marker sheets) in
the workpiece frame, metres."""


@dataclass(frozen=True)
class SeamTruth:
    """Ordered centreline points of every seam, metres, in the workpiece frame.

    seam_id: (N,) int. points_m: (N, 3). hidden: (N,) bool, True where the seam touches the
    table and no camera can see it (the optional ``touches_table`` column).
    """

    seam_id: np.ndarray
    points_m: np.ndarray
    hidden: np.ndarray

    def seam(self, seam_id: int) -> np.ndarray:
        return self.points_m[self.seam_id == seam_id]


def read_seam_csv(path: Path) -> SeamTruth:
    path = Path(path)
    if not path.is_file():
        raise InputFileError(f"seam file {path} does not exist")
    header = path.read_text().splitlines()[0].split(",")
    if tuple(header[:4]) != SEAM_COLUMNS:
        raise InputFileError(f"{path} must start with the columns {','.join(SEAM_COLUMNS)}, found {','.join(header)}")
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as err:
        raise InputFileError(f"{path} has a row that is not numbers: {err}") from err
    hidden = table[:, header.index("touches_table")].astype(bool) if "touches_table" in header else \
        np.zeros(len(table), bool)
    return SeamTruth(seam_id=table[:, 0].astype(int), points_m=table[:, 1:4], hidden=hidden)
