"""`cell scene random` costs per family against the raw libraries on the same part.

Reports, for one member of every family (seed 0, the command's default densities, checks
included): the seconds of each stage of the scene path (reading, bead, textures, collision
proxies, checks, total), and beside them the raw library calls on the same mesh: CoACD's
decomposition with the path's settings and xatlas's atlas. The ratio ``collision / coacd`` is
the path's overhead on the decomposition (hull writing and MJCF), ``textures / xatlas`` the
painting's cost per atlas.

Run: ``MUJOCO_GL=egl python benchmarks/scene_bench.py [FAMILY ...]``.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import open3d  # noqa: F401  (before coacd: open3d fails to import once coacd's library is loaded)
import xatlas

from cell.authoring.families import FAMILIES, random_part
from cell.authoring.scene_new import COLLISION_HULLS, COLLISION_SEARCH, COLLISION_THRESHOLD
from cell.authoring.scene_random import generate_random_scene


def raw_coacd_s(mesh) -> float:
    import coacd

    coacd.set_log_level("error")
    start = time.perf_counter()
    coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), threshold=COLLISION_THRESHOLD,
                    max_convex_hull=COLLISION_HULLS, preprocess_mode="auto", seed=0,
                    mcts_iterations=COLLISION_SEARCH[0], mcts_nodes=COLLISION_SEARCH[1])
    return time.perf_counter() - start


def raw_xatlas_s(mesh) -> float:
    start = time.perf_counter()
    xatlas.parametrize(np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.uint32))
    return time.perf_counter() - start


def main() -> None:
    families = sys.argv[1:] or list(FAMILIES)
    print("| family | faces | read | bead | textures | collision | checks | total s | coacd s | xatlas s | "
          "collision / coacd |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for family in families:
            mesh = random_part(family, 0).mesh
            summary = generate_random_scene(family, 0, Path(tmp) / family)
            s = summary.seconds
            coacd_s, xatlas_s = raw_coacd_s(mesh), raw_xatlas_s(mesh)
            print(f"| {family} | {len(mesh.faces)} | {s['read']:.1f} | {s['bead']:.1f} | {s['textures']:.1f} | "
                  f"{s['collision']:.1f} | {s['checks']:.1f} | {s['total']:.1f} | {coacd_s:.1f} | {xatlas_s:.2f} | "
                  f"{s['collision'] / max(coacd_s, 1e-9):.2f} |", flush=True)


if __name__ == "__main__":
    main()
