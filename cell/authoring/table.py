"""The welding table's top: a textured slab, written as mesh and texture into a scene folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from cell.authoring import textures
from cell.authoring.meshio import slab_mesh, write_obj


@dataclass(frozen=True)
class TableTopSpec:
    """A table top centred on its frame's origin, top face at z = 0; metres."""

    length_m: float = 1.2  # along x
    width_m: float = 0.8  # along y
    thickness_m: float = 0.03
    # 1 texel per mm: the table only needs to give the matcher unique texture around the part
    texels_per_m: float = 1000.0
    seed: int = 7


def write_table_top(spec: TableTopSpec, assets_dir: Path, name: str = "table_top") -> None:
    """Write ``<name>.obj`` and ``<name>.png``; the scene's MJCF refers to both."""
    assets_dir.mkdir(parents=True, exist_ok=True)
    mesh = slab_mesh((-spec.length_m / 2, spec.length_m / 2), (-spec.width_m / 2, spec.width_m / 2),
                     (-spec.thickness_m, 0.0))
    write_obj(mesh, assets_dir / f"{name}.obj")
    shape = (int(spec.width_m * spec.texels_per_m), int(spec.length_m * spec.texels_per_m))
    image = textures.table_top(shape, np.random.default_rng(spec.seed), spec.texels_per_m)
    Image.fromarray(image).save(assets_dir / f"{name}.png", optimize=True)
