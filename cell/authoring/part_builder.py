"""Building a workpiece's MJCF with MjSpec: textured mesh geoms, marker sheets, the final file.

Every part generator writes the same kind of ``workpiece.xml``: one body ``workpiece`` whose
geoms are textured meshes under ``assets/`` (each with its own texture, so nothing repeats),
two marker sheets, and the file compiled once before it is written; and a ``seam.csv``.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from cell.authoring.meshio import TexturedMesh, write_obj
from cell.sim.markers import MarkerSheet, sheet_mesh
from weldmap.io.markers import MarkerLayout


def write_seam_csv(rows: np.ndarray, path: Path) -> None:
    """The scene's ``seam.csv`` from rows (seam_id, x, y, z, touches_table), metres, workpiece frame."""
    lines = ["seam_id,x,y,z,touches_table"]
    lines += [f"{int(r[0])},{r[1]:.7f},{r[2]:.7f},{r[3]:.7f},{int(r[4])}" for r in rows]
    path.write_text("\n".join(lines) + "\n")


class PartBuilder:
    """A workpiece spec under construction; meshes and textures go to ``out_dir/assets``."""

    def __init__(self, model_name: str, out_dir: Path, png_compress_level: int | None = None):
        """png_compress_level: zlib level 0-9 for the textures; None takes the smallest files
        (Pillow's optimize), which costs seconds per large image."""
        self.out_dir = Path(out_dir)
        self.png_options = {"optimize": True} if png_compress_level is None else {"compress_level": png_compress_level}
        self.assets = self.out_dir / "assets"
        self.assets.mkdir(parents=True, exist_ok=True)
        self.spec = mujoco.MjSpec()
        self.spec.modelname = model_name
        self.spec.compiler.degree = False
        self.spec.meshdir = "assets"
        self.spec.texturedir = "assets"
        self.body = self.spec.worldbody.add_body(name="workpiece")

    def add_textured_geom(self, name: str, mesh: TexturedMesh, image: np.ndarray, specular: float,
                          shininess: float, collide: bool, closed: bool = True) -> mujoco.MjsGeom:
        """A mesh geom with its own texture; an open mesh (a skin, a quad) gets shell inertia."""
        write_obj(mesh, self.assets / f"{name}.obj")
        Image.fromarray(image).save(self.assets / f"{name}.png", **self.png_options)
        mesh_spec = self.spec.add_mesh(name=name, file=f"{name}.obj")
        if not closed:
            mesh_spec.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        self.spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, file=f"{name}.png")
        mat = self.spec.add_material(name=name, specular=specular, shininess=shininess)
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
        geom = self.body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, material=name)
        geom.contype = geom.conaffinity = 1 if collide else 0
        return geom

    def add_marker_sheets(self, centres_y_m: tuple[float, float], seed: int) -> None:
        """Two A4 sheets of 15 tags (ids 0-14 and 15-29) at x = 0, y = centres_y_m, and ``markers.json``."""
        self.add_marker_sheets_at(((0.0, centres_y_m[0]), (0.0, centres_y_m[1])), seed)

    def add_marker_sheets_at(self, centres_xy_m: tuple[tuple[float, float], ...], seed: int,
                             texels_per_m: float = MarkerSheet.texels_per_m) -> None:
        """A4 sheets of 15 tags each (ids counting from 0, 15 per sheet) centred at centres_xy_m,
        and ``markers.json``."""
        tags: list = []
        for k, centre in enumerate(centres_xy_m):
            first_id = 15 * k
            sheet = MarkerSheet(name=f"marker_sheet_{chr(ord('a') + k)}", first_id=first_id,
                                center_m=(float(centre[0]), float(centre[1])), seed=seed + first_id,
                                texels_per_m=texels_per_m)
            self.add_textured_geom(sheet.name, sheet_mesh(sheet), sheet.image(), specular=0.1, shininess=0.1,
                                   collide=True)
            tags.extend(sheet.tags())
        MarkerLayout(family="tag36h11", frame="workpiece", tags=tuple(tags)).to_json(self.out_dir / "markers.json")

    def write(self) -> None:
        """Compile (a broken part fails here, not in a later user's scene) and write ``workpiece.xml``."""
        self.spec.modelfiledir = str(self.out_dir.resolve())
        self.spec.compile()
        (self.out_dir / "workpiece.xml").write_text(self.spec.to_xml())
