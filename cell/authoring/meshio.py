"""Textured triangle meshes as Wavefront OBJ, the way MuJoCo reads them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class TexturedMesh:
    """Triangles with one texture coordinate per vertex.

    vertices_m: (N, 3) positions in metres, in the frame of the geom that uses the mesh.
    uv: (N, 2) texture coordinates, OBJ convention (v = 1 is the top row of the image).
    faces: (M, 3) vertex indices, counter-clockwise seen from outside.
    """

    vertices_m: np.ndarray
    uv: np.ndarray
    faces: np.ndarray

    def volume_m3(self) -> float:
        """Signed volume; positive for a closed mesh whose faces point outwards."""
        a, b, c = (self.vertices_m[self.faces[:, i]] for i in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def grid_faces(rows: int, cols: int, offset: int = 0, flip: bool = False) -> np.ndarray:
    """Two triangles per cell of a (rows, cols) vertex grid stored row-major, (2 (rows-1)(cols-1), 3)."""
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    v00 = (r * cols + c).ravel() + offset
    v01, v10, v11 = v00 + 1, v00 + cols, v00 + cols + 1
    tris = np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])
    return tris[:, ::-1] if flip else tris


def write_obj(mesh: TexturedMesh, path: Path) -> None:
    """Write v / vt / f records only.

    Exporters that also write a material library make MuJoCo's OBJ reader look for that
    file; the material is set in MJCF instead.
    """
    lines = [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in mesh.vertices_m]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in mesh.uv]
    lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in mesh.faces + 1]
    path.write_text("\n".join(lines) + "\n")


def slab_mesh(x_range_m: tuple[float, float], y_range_m: tuple[float, float], z_range_m: tuple[float, float],
              edge_uv: tuple[float, float] = (0.002, 0.998)) -> TexturedMesh:
    """A closed box whose top face carries the whole image and whose other faces one texel of it.

    The image's columns run along +x and its rows along -y (OBJ: v = 1 at the top row), so
    seen from above with +y up the print is upright.
    """
    (x0, x1), (y0, y1), (z0, z1) = x_range_m, y_range_m, z_range_m
    top = np.array([[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    bottom = top.copy()
    bottom[:, 2] = z0
    # the side and bottom faces get their own vertices so they can sample the edge texel only
    sides = np.concatenate([top, bottom])
    vertices = np.concatenate([top, sides])
    uv = np.concatenate([[[0, 0], [1, 0], [1, 1], [0, 1]], np.tile(edge_uv, (8, 1))]).astype(float)
    faces = np.array([[0, 1, 2], [0, 2, 3],
                      [8, 10, 9], [8, 11, 10],
                      [4, 8, 9], [4, 9, 5], [5, 9, 10], [5, 10, 6], [6, 10, 11], [6, 11, 7], [7, 11, 8], [7, 8, 4]])
    # faces[0:2] use the textured top; the rest use the duplicated top (4..7) and bottom (8..11) corners
    return TexturedMesh(vertices, uv, faces)
