"""Random scenes from the part families, made by the same path as a user's part."""

from __future__ import annotations

import json
import tempfile
from dataclasses import replace
from pathlib import Path

from cell.authoring.families import random_part
from cell.authoring.part_import import write_user_seam
from cell.authoring.scene_new import SceneRequest, SceneSummary, generate_scene


def generate_random_scene(family: str, seed: int, out: Path, template: SceneRequest | None = None) -> SceneSummary:
    """The family's member for ``seed`` written as the part and seam files a user would bring,
    then made into the scene ``out``; ``template`` sets the request's other options."""
    part = random_part(family, seed)
    with tempfile.TemporaryDirectory() as tmp:
        part_path, seam_path = Path(tmp) / f"{family}_{seed}.stl", Path(tmp) / f"{family}_{seed}_seam.csv"
        part.mesh.export(part_path)
        write_user_seam(part.seams_m, seam_path)
        base = template or SceneRequest(part=part_path, seam=seam_path, out=Path(out))
        request = replace(base, part=part_path, seam=seam_path, out=Path(out), units="m", finish=part.finish,
                          seed=seed, bead_spec=part.bead,
                          description=f"A member of the part family `{family}`, seed {seed}, drawn with "
                                      f"{json.dumps(part.parameters)}.",
                          remake=f"cell scene random --family {family} --seed {seed} --out NEW "
                                 f"--texels-per-mm {base.part_texels_per_m / 1000:g}"
                                 + (f" --shop-marks {base.shop_marks}" if base.shop_marks else "")
                                 + (f" --unasked-welds {base.unasked_welds}" if base.unasked_welds else ""))
        return generate_scene(request)
