"""Generate the paper's workpiece: two rectangular tubes joined by a circumferential butt weld.

Writes the scene folder's part files (``workpiece.xml``, ``seam.csv``, ``markers.json`` and
the meshes and textures under ``assets/``, the table top's included) from a seeded spec. Run
``python -m cell.authoring.tube_butt_joint scenes/tube_butt_joint`` to regenerate them;
``scene.xml`` is written by hand.

Workpiece frame: origin on the table surface below the weld, x along the tube axis, z up.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from cell.authoring import textures
from cell.authoring.bead import smooth_random
from cell.authoring.meshio import TexturedMesh, grid_faces
from cell.authoring.part_builder import PartBuilder, write_seam_csv
from cell.authoring.rounded_rectangle import RoundedRectangle
from cell.authoring.table import TableTopSpec, write_table_top


@dataclass(frozen=True)
class TubeButtJointSpec:
    """Dimensions in metres; variation amplitudes are peak values."""

    tube_width_m: float = 0.100  # outer, along y
    tube_height_m: float = 0.050  # outer, along z
    wall_m: float = 0.003
    # EN 10219 cold-formed hollow sections have outer corner radii of 1.6-2.4 wall thicknesses
    corner_radius_m: float = 0.006
    section_length_m: float = 0.200
    bead_width_m: float = 0.008
    bead_crown_m: float = 0.002
    bead_width_variation_m: float = 0.0008
    bead_crown_variation_m: float = 0.00025
    bead_wander_m: float = 0.0003  # sideways meander of the bead centre
    ripple_pitch_m: float = 0.0015  # spacing of the solidification ripples
    ripple_amplitude_m: float = 0.00012
    toe_sink_m: float = 0.0002  # the bead edge dips below the tube surface so no gap shows
    seam_spacing_m: float = 0.0005
    tube_texels_per_m: float = 4000.0
    bead_texels_per_m: float = 8000.0
    heat_tint_reach_m: float = 0.018
    sheet_offset_y_m: float = 0.180  # centre of each marker sheet from the tube axis
    seed: int = 20241


@dataclass(frozen=True)
class Bead:
    """The bead sampled on an (along, across) grid.

    s_m: (S,) arc length along the tube contour; across_m: (S, U) offsets along x;
    surface_m: (S, U, 3) top surface in the workpiece frame; crown_m: (S, 3) the crown line;
    normal: (S, 3) outward surface normal of the tube at each s; ripple_phase: (S, U) radians.
    """

    s_m: np.ndarray
    across_m: np.ndarray
    surface_m: np.ndarray
    bottom_m: np.ndarray
    crown_m: np.ndarray
    normal: np.ndarray
    ripple_phase: np.ndarray


def build_bead(spec: TubeButtJointSpec, contour: RoundedRectangle, center_z_m: float,
               rng: np.random.Generator) -> Bead:
    perimeter = contour.perimeter_m
    n_s = int(np.ceil(perimeter / spec.seam_spacing_m))
    s = np.arange(n_s) * perimeter / n_s
    yz, n_yz = contour.evaluate(s)
    base = np.stack([np.zeros(n_s), yz[:, 0], yz[:, 1] + center_z_m], axis=1)
    normal = np.stack([np.zeros(n_s), n_yz[:, 0], n_yz[:, 1]], axis=1)

    def variation(period_m: float) -> np.ndarray:
        return smooth_random(rng, s, period_m, perimeter, closed=True)

    half_width = 0.5 * spec.bead_width_m + spec.bead_width_variation_m * variation(0.03)
    crown = spec.bead_crown_m + spec.bead_crown_variation_m * variation(0.02)
    center_x = spec.bead_wander_m * variation(0.04)

    # xi runs across the bead; |xi| <= 1 is weld metal, the outer columns sink into the tube
    xi = np.concatenate([[-1.08], np.linspace(-1.0, 1.0, 25), [1.08]])
    across = center_x[:, None] + xi[None, :] * half_width[:, None]
    inside = np.clip(1.0 - xi**2, 0.0, None)[None, :]
    # crescent-shaped ripples: the phase lags towards the toes like a real bead's solidification front
    ripple_phase = 2 * np.pi * (s[:, None] + 0.6 * half_width[:, None] * xi[None, :] ** 2) / spec.ripple_pitch_m
    height = crown[:, None] * inside**0.6 + spec.ripple_amplitude_m * inside * np.cos(ripple_phase)
    height = np.where(np.abs(xi)[None, :] > 1.0, -spec.toe_sink_m, height)

    x_axis = np.array([1.0, 0.0, 0.0])
    surface = base[:, None, :] + across[..., None] * x_axis + height[..., None] * normal[:, None, :]
    bottom = base[:, None, :] + across[..., None] * x_axis - 2 * spec.toe_sink_m * normal[:, None, :]
    mid = len(xi) // 2
    return Bead(s_m=s, across_m=across, surface_m=surface, bottom_m=bottom, crown_m=surface[:, mid],
                normal=normal, ripple_phase=ripple_phase)


def bead_mesh(bead: Bead) -> TexturedMesh:
    """Closed ring: top surface, bottom surface and the two edges, textured along the bead."""
    n_s, n_u = bead.across_m.shape
    # repeat the first row at the end so the texture coordinate can run from 0 to 1
    top = np.concatenate([bead.surface_m, bead.surface_m[:1]])
    bottom = np.concatenate([bead.bottom_m, bead.bottom_m[:1]])
    rows = n_s + 1
    u_tex = np.repeat(np.linspace(0.0, 1.0, rows), n_u)
    v_tex = np.tile(np.linspace(0.0, 1.0, n_u), rows)
    uv = np.stack([u_tex, v_tex], axis=1)
    vertices = np.concatenate([top.reshape(-1, 3), bottom.reshape(-1, 3)])
    faces = [grid_faces(rows, n_u, flip=True), grid_faces(rows, n_u, offset=rows * n_u)]
    # edges: strips joining the first and last columns of the top and bottom grids
    for col, flip in ((0, False), (n_u - 1, True)):
        idx_top = np.arange(rows) * n_u + col
        idx_bot = idx_top + rows * n_u
        a, b = idx_top[:-1], idx_top[1:]
        c, d = idx_bot[:-1], idx_bot[1:]
        strip = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
        faces.append(strip[:, ::-1] if flip else strip)
    mesh = TexturedMesh(vertices, np.concatenate([uv, uv]), np.concatenate(faces))
    return mesh if mesh.volume_m3() > 0 else TexturedMesh(mesh.vertices_m, mesh.uv, mesh.faces[:, ::-1])


def tube_mesh(contour: RoundedRectangle, wall_m: float, x0_m: float, x1_m: float, center_z_m: float,
              spacing_m: float = 0.001) -> dict[str, TexturedMesh]:
    """The outer skin, inner skin and two end rings of one tube section, as separate meshes.

    Separate meshes get separate textures, so every visible face of the part is unique.
    """
    n = int(np.ceil(contour.perimeter_m / spacing_m))
    s = np.arange(n + 1) * contour.perimeter_m / n  # last sample repeats the first for the texture seam
    yz, n_yz = contour.evaluate(s)
    outer = np.stack([yz[:, 0], yz[:, 1] + center_z_m], 1)
    inner = outer - wall_m * n_yz
    u = s / contour.perimeter_m

    def skin(loop: np.ndarray, inward: bool) -> TexturedMesh:
        xs = np.array([x0_m, x1_m])
        verts = np.concatenate([np.column_stack([np.full(n + 1, x), loop]) for x in xs])
        uv = np.concatenate([np.column_stack([u, np.full(n + 1, v)]) for v in (0.0, 1.0)])
        return TexturedMesh(verts, uv, grid_faces(2, n + 1, flip=inward))

    def ring(x: float) -> TexturedMesh:
        verts = np.concatenate([np.column_stack([np.full(n + 1, x), outer]),
                                np.column_stack([np.full(n + 1, x), inner])])
        uv = np.concatenate([np.column_stack([u, np.ones(n + 1)]), np.column_stack([u, np.zeros(n + 1)])])
        return TexturedMesh(verts, uv, grid_faces(2, n + 1, flip=x > 0.5 * (x0_m + x1_m)))

    parts = {"outer": skin(outer, inward=False), "inner": skin(inner, inward=True),
             "end0": ring(x0_m), "end1": ring(x1_m)}
    return {name: _outward(mesh, name, x0_m, x1_m, center_z_m) for name, mesh in parts.items()}


def _outward(mesh: TexturedMesh, name: str, x0: float, x1: float, zc: float) -> TexturedMesh:
    """Orient faces away from the solid: the wall lies between the outer and the inner skin."""
    a, b, c = (mesh.vertices_m[mesh.faces[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    if name in ("outer", "inner"):
        centroid = (a + b + c) / 3
        radial = centroid - np.array([0.0, 0.0, zc])
        radial[:, 0] = 0.0
        away = radial if name == "outer" else -radial
    else:
        away = np.array([-1.0 if name == "end0" else 1.0, 0.0, 0.0])
    good = np.einsum("ij,ij->i", normals, np.broadcast_to(away, normals.shape)) > 0
    return TexturedMesh(mesh.vertices_m, mesh.uv, np.where(good[:, None], mesh.faces, mesh.faces[:, ::-1]))


def tube_textures(contour: RoundedRectangle, spec: TubeButtJointSpec, joint_at_x1: bool,
                  rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Mill-scale steel per surface; the outer skin gets temper colours and spatter beside the weld."""
    density = spec.tube_texels_per_m
    w = int(contour.perimeter_m * density)
    h = int(spec.section_length_m * density)
    outer = textures.mill_scale_steel((h, w), rng, density).astype(float) / 255
    # image row 0 is v = 1, the x1 end of the section
    x_from_x1 = (np.arange(h) + 0.5) / density
    dist_to_joint = x_from_x1 if joint_at_x1 else spec.section_length_m - x_from_x1
    toe = np.clip(dist_to_joint - 0.5 * spec.bead_width_m, 0.0, None)
    tint, weight = textures.heat_tint(np.repeat(toe[:, None], w, axis=1), spec.heat_tint_reach_m)
    weight = weight * (0.6 + 0.4 * textures.fractal_noise((h, w), rng, octaves=3, base_period_px=40))
    outer = outer * (1 - weight[..., None]) + tint * weight[..., None]
    n_spatter = int(w * 0.4)
    rows = np.clip((np.abs(rng.normal(0, 0.012, n_spatter)) + 0.5 * spec.bead_width_m) * density, 0, h - 1)
    rows = (rows if joint_at_x1 else h - 1 - rows).astype(int)
    cols = rng.integers(0, w, n_spatter)
    for r, c, radius in zip(rows, cols, rng.uniform(1.0, 3.5, n_spatter)):
        rr, cc = np.ogrid[-4:5, -4:5]
        disc = (rr**2 + cc**2) <= radius**2
        r0, c0 = np.clip(r - 4, 0, h - 9), np.clip(c - 4, 0, w - 9)
        patch = outer[r0:r0 + 9, c0:c0 + 9]
        patch[disc] = patch[disc] * 0.4 + 0.6 * np.array([0.22, 0.21, 0.2])
    inner_h, inner_w = h // 2, w // 2  # only seen through the open ends: half the density is enough
    return {
        "outer": (np.clip(outer, 0, 1) * 255 + 0.5).astype(np.uint8),
        "inner": textures.mill_scale_steel((inner_h, inner_w), rng, density / 2),
        "end0": textures.mill_scale_steel((int(spec.wall_m * density) + 8, w), rng, density),
        "end1": textures.mill_scale_steel((int(spec.wall_m * density) + 8, w), rng, density),
    }


def seam_table(bead: Bead) -> np.ndarray:
    """Rows (seam_id, x, y, z, touches_table): the crown line as one closed seam, id 0."""
    touches = bead.normal[:, 2] < -0.5  # on the bottom face and the lower halves of its corner arcs
    n = len(bead.s_m)
    return np.column_stack([np.zeros(n), bead.crown_m, touches.astype(float)])


def write_seam_prior(contour: RoundedRectangle, center_z_m: float, path: Path, spacing_m: float = 0.002) -> None:
    """What a user knows from the drawing: the joint runs around the tube's nominal outer
    contour where the two sections meet. No bead shape, wander or crown: those are unknown."""
    n = int(np.ceil(contour.perimeter_m / spacing_m))
    yz, _ = contour.evaluate(np.arange(n + 1) * contour.perimeter_m / n)
    loop = np.column_stack([np.zeros(n + 1), yz[:, 0], yz[:, 1] + center_z_m])
    doc = {"frame": "workpiece", "units": "m", "source": "nominal drawing: butt joint at mid-length",
           "uncertainty_m": 0.01, "polylines": [np.round(loop, 6).tolist()]}
    path.write_text(json.dumps(doc) + "\n")


def generate(spec: TubeButtJointSpec, out_dir: Path) -> None:
    """Write the part files of the scene folder ``out_dir``."""
    rng = np.random.default_rng(spec.seed)
    contour = RoundedRectangle(0.5 * spec.tube_width_m, 0.5 * spec.tube_height_m, spec.corner_radius_m)

    # the tube rests on its bottom bead: a first pass about the axis tells how far the bead reaches down
    probe = build_bead(spec, contour, 0.0, np.random.default_rng(spec.seed))
    center_z = -float(probe.surface_m[..., 2].min())
    bead = build_bead(spec, contour, center_z, np.random.default_rng(spec.seed))

    part = PartBuilder("tube_butt_joint", out_dir)

    half = spec.section_length_m
    for label, x0, x1 in (("a", -half, 0.0), ("b", 0.0, half)):
        meshes = tube_mesh(contour, spec.wall_m, x0, x1, center_z)
        images = tube_textures(contour, spec, joint_at_x1=(label == "a"), rng=rng)
        for face, mesh in meshes.items():
            # mill scale is a dull oxide but still throws broad highlights; bare patches are in the texture
            part.add_textured_geom(f"tube_{label}_{face}", mesh, images[face], specular=0.7, shininess=0.45,
                                   collide=face == "outer", closed=False)

    n_s, n_u = bead.across_m.shape
    phase_tex = np.concatenate([bead.ripple_phase, bead.ripple_phase[:1]]).T  # rows across, columns along
    cols = int(len(bead.s_m) * spec.seam_spacing_m * spec.bead_texels_per_m)
    rows_tex = int(spec.bead_width_m * 1.3 * spec.bead_texels_per_m)
    phase_img = ndimage.zoom(phase_tex, (rows_tex / phase_tex.shape[0], cols / phase_tex.shape[1]), order=1)
    bead_img = textures.weld_bead(phase_img.shape, rng, phase_img)
    # weld metal is bright and specular: the reflections that make real weld segmentation hard
    part.add_textured_geom("weld_bead", bead_mesh(bead), np.flipud(bead_img), specular=1.0, shininess=0.8,
                           collide=False)

    part.add_marker_sheets((-spec.sheet_offset_y_m, spec.sheet_offset_y_m), spec.seed)

    write_seam_csv(seam_table(bead), out_dir / "seam.csv")
    write_seam_prior(contour, center_z, out_dir / "seam_prior.json")
    part.write()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="scene folder to write the part files into")
    parser.add_argument("--seed", type=int, default=TubeButtJointSpec.seed)
    args = parser.parse_args()
    generate(TubeButtJointSpec(seed=args.seed), args.out)
    write_table_top(TableTopSpec(), args.out / "assets")


if __name__ == "__main__":
    main()
