"""AprilTag marker layouts: which tags lie where, read from and written to ``markers.json``."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from weldmap.errors import InputFileError

# OpenCV's name for each family this project can detect
ARUCO_DICTIONARIES = {"tag36h11": "DICT_APRILTAG_36h11"}


@dataclass(frozen=True)
class Tag:
    """One printed tag.

    corners_m: (4, 3) outer corners of the black border in the layout's frame, metres, in
    detection order: top-left, top-right, bottom-right, bottom-left of the tag as printed.
    """

    id: int
    size_m: float
    corners_m: np.ndarray
    sheet: str = ""

    @property
    def center_m(self) -> np.ndarray:
        return self.corners_m.mean(axis=0)


@dataclass(frozen=True)
class MarkerLayout:
    """Every tag of one family with its corners in one frame (``frame`` names it)."""

    family: str
    frame: str
    tags: tuple[Tag, ...]

    def __post_init__(self) -> None:
        if self.family not in ARUCO_DICTIONARIES:
            raise InputFileError(f"tag family {self.family!r} is not supported; use one of {sorted(ARUCO_DICTIONARIES)}")
        ids = [t.id for t in self.tags]
        if len(set(ids)) != len(ids):
            raise InputFileError(f"marker layout repeats tag ids: {sorted(i for i in ids if ids.count(i) > 1)}")

    def by_id(self) -> dict[int, Tag]:
        return {t.id: t for t in self.tags}

    def to_json(self, path: Path) -> None:
        doc = {
            "family": self.family,
            "frame": self.frame,
            "units": "m",
            "corner_order": ["top_left", "top_right", "bottom_right", "bottom_left"],
            "tags": [{"id": t.id, "sheet": t.sheet, "size_m": t.size_m,
                      "corners_m": np.round(t.corners_m, 9).tolist()} for t in self.tags],
        }
        path.write_text(json.dumps(doc, indent=1) + "\n")

    @classmethod
    def from_json(cls, path: Path) -> MarkerLayout:
        path = Path(path)
        if not path.is_file():
            raise InputFileError(f"marker file {path} does not exist")
        try:
            doc = json.loads(path.read_text())
            tags = tuple(Tag(id=int(t["id"]), size_m=float(t["size_m"]), sheet=str(t.get("sheet", "")),
                             corners_m=np.asarray(t["corners_m"], dtype=float).reshape(4, 3))
                         for t in doc["tags"])
            return cls(family=str(doc["family"]), frame=str(doc.get("frame", "markers")), tags=tags)
        except (KeyError, ValueError, TypeError, json.JSONDecodeError) as err:
            raise InputFileError(f"{path} is not a marker layout ({err}); it needs 'family' and 'tags' with "
                                 "'id', 'size_m' and four 'corners_m' each") from err
