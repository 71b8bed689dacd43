"""Small welded parts with known joints, as a user would export them: meshes and seam CSVs in mm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from cell.authoring.part_import import write_user_seam

BASE_MM = (200.0, 120.0, 8.0)  # T-joint base plate: length (x), width (y), thickness (z)
WEB_MM = (200.0, 8.0, 50.0)  # the standing web plate on its middle
PIPE_MM = (45.0, 40.0, 90.0)  # pipe on a plate: outer radius, inner radius, height
PLATE_MM = (200.0, 160.0, 10.0)


def _box(size_mm, centre_mm) -> trimesh.Trimesh:
    box = trimesh.creation.box(size_mm)
    box.apply_translation(centre_mm)
    return box


def t_joint_mm() -> tuple[trimesh.Trimesh, np.ndarray]:
    """A web standing on a base plate (one solid) and the joint line along the web's +y foot."""
    base = _box(BASE_MM, (0, 0, BASE_MM[2] / 2))
    web = _box(WEB_MM, (0, 0, BASE_MM[2] + WEB_MM[2] / 2))
    part = trimesh.boolean.union([base, web], engine="manifold")
    x = np.linspace(-85.0, 85.0, 18)
    seam = np.column_stack([x, np.full_like(x, WEB_MM[1] / 2), np.full_like(x, BASE_MM[2])])
    return part, seam


def pipe_on_plate_mm(sections: int = 96) -> tuple[trimesh.Trimesh, np.ndarray]:
    """A pipe standing on a plate and the joint circle at the pipe's foot (a closed seam)."""
    r_out, r_in, height = PIPE_MM
    plate = _box(PLATE_MM, (0, 0, PLATE_MM[2] / 2))
    pipe = trimesh.creation.annulus(r_min=r_in, r_max=r_out, height=height, sections=sections)
    pipe.apply_translation((0, 0, PLATE_MM[2] + height / 2))
    part = trimesh.boolean.union([plate, pipe], engine="manifold")
    # the facetted pipe's flat sides lie at r cos(pi / sections): the joint line follows them
    angle = np.linspace(0, 2 * np.pi, 240, endpoint=False)
    r = r_out * np.cos(np.pi / sections) / np.cos((angle % (2 * np.pi / sections)) - np.pi / sections)
    seam = np.column_stack([r * np.cos(angle), r * np.sin(angle), np.full_like(angle, PLATE_MM[2])])
    return part, seam


def write_part(folder: Path, name: str, part: trimesh.Trimesh, seam_mm: np.ndarray,
               suffix: str = ".stl") -> tuple[Path, Path]:
    """The part mesh and its seam CSV, as a user brings them."""
    folder.mkdir(parents=True, exist_ok=True)
    part_path, seam_path = folder / f"{name}{suffix}", folder / f"{name}_seam.csv"
    part.export(part_path)
    write_user_seam((seam_mm,), seam_path)
    return part_path, seam_path
