"""Generate fillet-welded plate parts: a T-joint (a web plate on a base plate, welded both sides)
and a lap joint (a plate overlapping another, welded along its edge).

Writes a scene folder's part files (``workpiece.xml``, ``seam.csv``, ``seam_prior.json``,
``markers.json``, meshes and textures under ``assets/``, the table top's included), as
``cell.authoring.tube_butt_joint`` does for the tube. Run
``python -m cell.authoring.plate_joint scenes/t_joint_fillet --kind t_joint`` (or
``scenes/lap_joint --kind lap_joint``); ``scene.xml`` is written by hand.

Workpiece frame: origin on the table surface at the middle of the base plate, x along the
welds, z up. Every fillet runs along x in the corner between a horizontal face (below) and a
vertical face (the web's side, or the upper plate's edge).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np
from scipy import ndimage

from cell.authoring import textures
from cell.authoring.bead import FACE_SHARE
from cell.authoring.meshio import TexturedMesh, grid_faces
from cell.authoring.part_builder import PartBuilder, write_seam_csv
from cell.authoring.table import TableTopSpec, write_table_top
from cell.sim.markers import MarkerSheet


@dataclass(frozen=True)
class PlateJointSpec:
    """Dimensions in metres; variation amplitudes are peak values."""

    kind: Literal["t_joint", "lap_joint"] = "t_joint"
    length_m: float = 0.30  # along x, every plate
    base_width_m: float = 0.16
    base_thickness_m: float = 0.008
    web_height_m: float = 0.07  # t_joint: the standing plate
    web_thickness_m: float = 0.008
    upper_width_m: float = 0.12  # lap_joint: the overlapping plate
    upper_thickness_m: float = 0.006
    overlap_m: float = 0.05
    leg_m: float = 0.006  # fillet leg length (ISO 2553 'z')
    convexity_m: float = 0.0008  # how far the bead face bulges out of the 45 deg plane
    leg_variation_m: float = 0.0006
    wander_m: float = 0.0003
    ripple_pitch_m: float = 0.0015
    ripple_amplitude_m: float = 0.0001
    toe_sink_m: float = 0.0002
    end_margin_m: float = 0.012  # the beads stop short of the plate ends
    taper_m: float = 0.006  # start and end craters: the bead shrinks over this length
    seam_spacing_m: float = 0.0005
    plate_texels_per_m: float = 4000.0
    bead_texels_per_m: float = 8000.0
    heat_tint_reach_m: float = 0.016
    sheet_gap_m: float = 0.02  # between the part's side and a marker sheet
    seed: int = 31


@dataclass(frozen=True)
class Fillet:
    """A corner to weld: the corner line at (y, z) running along x; the horizontal face extends
    towards sign_y * y from it and the vertical face rises along +z."""

    corner_y_m: float
    corner_z_m: float
    sign_y: float
    wall_height_m: float
    """how far the vertical face rises above the corner (a lap joint's upper plate: its thickness)"""


@dataclass(frozen=True)
class Plate:
    name: str
    x_m: tuple[float, float]
    y_m: tuple[float, float]
    z_m: tuple[float, float]


def _smooth_random(rng: np.random.Generator, x: np.ndarray, period_m: float) -> np.ndarray:
    """A smooth random function of x in [-1, 1] made of a few Fourier terms."""
    span = max(float(x.max() - x.min()), 1e-9)
    n_terms = max(int(span / period_m), 1)
    k = np.arange(1, n_terms + 1)
    amp = rng.normal(size=(2, n_terms)) / k
    phase = 2 * np.pi * (x[:, None] - x.min()) * k / span
    f = (amp[0] * np.cos(phase) + amp[1] * np.sin(phase)).sum(axis=1)
    return f / max(np.abs(f).max(), 1e-12)


def layout(spec: PlateJointSpec) -> tuple[list[Plate], list[Fillet]]:
    """The plates and the corners welded, for the spec's kind."""
    half = 0.5 * spec.length_m
    t0 = spec.base_thickness_m
    if spec.kind == "t_joint":
        b, w = 0.5 * spec.base_width_m, 0.5 * spec.web_thickness_m
        plates = [Plate("plate_base", (-half, half), (-b, b), (0.0, t0)),
                  Plate("plate_web", (-half, half), (-w, w), (t0, t0 + spec.web_height_m))]
        return plates, [Fillet(w, t0, 1.0, spec.web_height_m), Fillet(-w, t0, -1.0, spec.web_height_m)]
    # lap joint: the upper plate lies on the base plate's +y edge and is welded along its -y edge
    b = 0.5 * spec.base_width_m
    y_edge = b - spec.overlap_m
    plates = [Plate("plate_base", (-half, half), (-b, b), (0.0, t0)),
              Plate("plate_upper", (-half, half), (y_edge, y_edge + spec.upper_width_m),
                    (t0, t0 + spec.upper_thickness_m))]
    return plates, [Fillet(y_edge, t0, -1.0, spec.upper_thickness_m)]


@dataclass(frozen=True)
class FilletBead:
    """The bead sampled on an (along, across) grid: surface_m and bottom_m (S, U, 3), crown_m
    (S, 3) the middle of the bead face (the seam), ripple_phase (S, U) radians."""

    surface_m: np.ndarray
    bottom_m: np.ndarray
    crown_m: np.ndarray
    ripple_phase: np.ndarray


def build_fillet(spec: PlateJointSpec, fillet: Fillet, rng: np.random.Generator) -> FilletBead:
    x0, x1 = -0.5 * spec.length_m + spec.end_margin_m, 0.5 * spec.length_m - spec.end_margin_m
    x = np.linspace(x0, x1, int(np.ceil((x1 - x0) / spec.seam_spacing_m)) + 1)
    taper = np.clip(np.minimum(x - x0, x1 - x) / spec.taper_m, 0.0, 1.0) ** 0.5
    size = np.maximum(taper, 0.15)[:, None]
    leg = (spec.leg_m + spec.leg_variation_m * _smooth_random(rng, x, 0.05))[:, None] * size
    wander = spec.wander_m * _smooth_random(rng, x, 0.04)[:, None]
    # the leg on the wall ends short of its top (a lap joint's 6 mm edge under a 6 mm leg): beyond
    # it the bead would stand in the air over the upper plate's corner
    wall_reach = FACE_SHARE * fillet.wall_height_m
    wall_leg = np.minimum(leg - wander, wall_reach)
    xi = np.concatenate([[-1.08], np.linspace(-1.0, 1.0, 25), [1.08]])[None, :]
    sy, yc, zc = fillet.sign_y, fillet.corner_y_m, fillet.corner_z_m
    # xi = -1 is the toe on the horizontal face, +1 the toe on the vertical face
    f = 0.5 * (np.clip(xi, -1, 1) + 1.0)
    y_face = yc + sy * (leg + wander) * (1 - f)
    z_face = zc + wall_leg * f
    inside = np.clip(1.0 - xi**2, 0.0, None)
    ripple_phase = 2 * np.pi * (x[:, None] + 0.5 * leg * xi**2) / spec.ripple_pitch_m
    bulge = spec.convexity_m * size * inside**0.6 + spec.ripple_amplitude_m * inside * np.cos(ripple_phase)
    n_y, n_z = sy / np.sqrt(2.0), 1.0 / np.sqrt(2.0)  # out of the 45 degree face
    y_top, z_top = y_face + bulge * n_y, z_face + bulge * n_z
    # the outer columns sink into the faces so no gap shows at the toes
    on_base, on_wall = xi < -1.0, xi > 1.0
    y_top = np.where(on_base, yc + sy * 1.08 * (leg + wander), np.where(on_wall, yc - sy * spec.toe_sink_m, y_top))
    z_top = np.where(on_base, zc - spec.toe_sink_m, np.where(on_wall, zc + 1.08 * wall_leg, z_top))
    # bottom: from under the base toe into the corner and up behind the wall toe, inside the plates
    g = np.clip((xi + 1.08) / 2.16, 0, 1)
    corner_y, corner_z = yc - sy * 2 * spec.toe_sink_m, zc - 2 * spec.toe_sink_m
    y_bot = np.where(g < 0.5, (yc + sy * 1.08 * leg) * (1 - 2 * g) + corner_y * 2 * g, corner_y)
    behind = zc + 1.08 * np.minimum(leg, wall_reach)  # inside the wall, below its top
    z_bot = np.where(g < 0.5, corner_z, corner_z * (2 - 2 * g) + behind * (2 * g - 1))
    X = np.broadcast_to(x[:, None], y_top.shape)
    surface = np.stack([X, y_top, z_top], axis=-1)
    bottom = np.stack([X, np.broadcast_to(y_bot, y_top.shape), np.broadcast_to(z_bot, y_top.shape)], axis=-1)
    mid = xi.shape[1] // 2
    return FilletBead(surface, bottom, surface[:, mid], ripple_phase)


def fillet_mesh(bead: FilletBead) -> TexturedMesh:
    """Top and bottom grids joined along both toes and capped at both ends."""
    n_s, n_u = bead.ripple_phase.shape
    uv = np.stack([np.repeat(np.linspace(0.0, 1.0, n_s), n_u), np.tile(np.linspace(0.0, 1.0, n_u), n_s)], axis=1)
    vertices = np.concatenate([bead.surface_m.reshape(-1, 3), bead.bottom_m.reshape(-1, 3)])
    top, bot = np.arange(n_s * n_u).reshape(n_s, n_u), n_s * n_u + np.arange(n_s * n_u).reshape(n_s, n_u)
    faces = [grid_faces(n_s, n_u, flip=True), grid_faces(n_s, n_u, offset=n_s * n_u)]
    for col, flip in ((0, False), (n_u - 1, True)):
        a, b, c, d = top[:-1, col], top[1:, col], bot[:-1, col], bot[1:, col]
        strip = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
        faces.append(strip[:, ::-1] if flip else strip)
    for row, flip in ((0, True), (n_s - 1, False)):
        a, b, c, d = top[row, :-1], top[row, 1:], bot[row, :-1], bot[row, 1:]
        cap = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
        faces.append(cap[:, ::-1] if flip else cap)
    mesh = TexturedMesh(vertices, np.concatenate([uv, uv]), np.concatenate(faces))
    return mesh if mesh.volume_m3() > 0 else TexturedMesh(mesh.vertices_m, mesh.uv, mesh.faces[:, ::-1])


def plate_faces(plate: Plate) -> dict[str, tuple[TexturedMesh, np.ndarray, np.ndarray, np.ndarray]]:
    """The six faces of a plate as separate quads (each its own texture): name -> (mesh, origin,
    u edge, v edge), the image's columns along u and its rows along -v."""
    (x0, x1), (y0, y1), (z0, z1) = plate.x_m, plate.y_m, plate.z_m
    dx, dy, dz = np.array([x1 - x0, 0, 0]), np.array([0, y1 - y0, 0]), np.array([0, 0, z1 - z0])
    p = np.array([x0, y0, z0])
    quads = {"top": (p + dz, dx, dy), "bottom": (p, dy, dx), "ymin": (p, dx, dz), "ymax": (p + dy, dz, dx),
             "xmin": (p, dz, dy), "xmax": (p + dx, dy, dz)}
    out = {}
    for name, (o, u, v) in quads.items():
        verts = np.array([o, o + u, o + u + v, o + v])
        uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
        out[name] = (TexturedMesh(verts, uvs, np.array([[0, 1, 2], [0, 2, 3]])), o, u, v)
    return out


def _distance_to_polylines(points: np.ndarray, lines: list[np.ndarray]) -> np.ndarray:
    from scipy.spatial import cKDTree

    return np.min([cKDTree(line).query(points)[0] for line in lines], axis=0)


def face_texture(origin: np.ndarray, u: np.ndarray, v: np.ndarray, toes: list[np.ndarray],
                 spec: PlateJointSpec, rng: np.random.Generator, density: float) -> np.ndarray:
    """Mill-scale steel with temper colours and spatter by each texel's distance to the bead toes."""
    w = max(int(np.linalg.norm(u) * density), 8)
    h = max(int(np.linalg.norm(v) * density), 8)
    rgb = textures.mill_scale_steel((h, w), rng, density).astype(float) / 255
    cols = (np.arange(w) + 0.5) / w
    rows = 1.0 - (np.arange(h) + 0.5) / h  # image row 0 is v = 1
    pts = origin + cols[None, :, None] * u + rows[:, None, None] * v
    # coarse distance grid, upsampled: the tint varies over millimetres, not texels
    step = 8
    coarse = _distance_to_polylines(pts[::step, ::step].reshape(-1, 3), toes).reshape(pts[::step, ::step].shape[:2])
    dist = ndimage.zoom(coarse, (h / coarse.shape[0], w / coarse.shape[1]), order=1)[:h, :w]
    tint, weight = textures.heat_tint(dist, spec.heat_tint_reach_m)
    weight = weight * (0.6 + 0.4 * textures.fractal_noise((h, w), rng, octaves=3, base_period_px=40))
    rgb = rgb * (1 - weight[..., None]) + tint * weight[..., None]
    near = np.argwhere(dist < 0.02)
    for r, c in near[rng.choice(len(near), size=min(len(near) // 400, 3000), replace=False)] if len(near) else []:
        radius = rng.uniform(1.0, 3.5)
        rr, cc = np.ogrid[-4:5, -4:5]
        disc = (rr**2 + cc**2) <= radius**2
        r0, c0 = int(np.clip(r - 4, 0, max(h - 9, 0))), int(np.clip(c - 4, 0, max(w - 9, 0)))
        patch = rgb[r0:r0 + 9, c0:c0 + 9]
        patch[disc[:patch.shape[0], :patch.shape[1]]] = patch[disc[:patch.shape[0], :patch.shape[1]]] * 0.4 + \
            0.6 * np.array([0.22, 0.21, 0.2])
    return (np.clip(rgb, 0, 1) * 255 + 0.5).astype(np.uint8)


def write_seam_prior(spec: PlateJointSpec, fillets: list[Fillet], path: Path, spacing_m: float = 0.002) -> None:
    """What the drawing says: each fillet's face centre at the nominal leg, along the joint."""
    x0, x1 = -0.5 * spec.length_m + spec.end_margin_m, 0.5 * spec.length_m - spec.end_margin_m
    x = np.linspace(x0, x1, int(np.ceil((x1 - x0) / spacing_m)) + 1)
    lines = [np.column_stack([x, np.full_like(x, f.corner_y_m + 0.5 * f.sign_y * spec.leg_m),
                              np.full_like(x, f.corner_z_m + 0.5 * spec.leg_m)]) for f in fillets]
    doc = {"frame": "workpiece", "units": "m", "source": f"nominal drawing: {spec.kind} fillet welds, "
           f"{spec.leg_m * 1000:.0f} mm legs", "uncertainty_m": 0.01,
           "polylines": [np.round(line, 6).tolist() for line in lines]}
    path.write_text(json.dumps(doc) + "\n")


def generate(spec: PlateJointSpec, out_dir: Path) -> None:
    """Write the part files of the scene folder ``out_dir``."""
    rng = np.random.default_rng(spec.seed)
    plates, fillets = layout(spec)
    beads = [build_fillet(spec, f, rng) for f in fillets]
    toes = [np.concatenate([b.surface_m[:, 0], b.surface_m[:, -1]]) for b in beads]

    part = PartBuilder(spec.kind, out_dir)

    for plate in plates:
        for face, (mesh, origin, u, v) in plate_faces(plate).items():
            # faces resting on the table are never seen: a quarter of the texels is plenty
            density = spec.plate_texels_per_m / (4 if face == "bottom" else 1)
            image = face_texture(origin, u, v, toes, spec, rng, density)
            part.add_textured_geom(f"{plate.name}_{face}", mesh, image, specular=0.7, shininess=0.45, collide=False,
                                   closed=False)
        # collisions against one box per plate (the textured quads are visual only)
        centre = [0.5 * (a + b) for a, b in (plate.x_m, plate.y_m, plate.z_m)]
        half = [0.5 * (b - a) for a, b in (plate.x_m, plate.y_m, plate.z_m)]
        box = part.body.add_geom(name=f"{plate.name}_collision", type=mujoco.mjtGeom.mjGEOM_BOX, pos=centre,
                                 size=half)
        box.group = 3
        box.rgba = [0.5, 0.5, 0.5, 0.0]

    rows = []
    for k, bead in enumerate(beads):
        phase = bead.ripple_phase.T  # rows across, columns along
        cols = int(len(bead.crown_m) * spec.seam_spacing_m * spec.bead_texels_per_m)
        rows_tex = int(spec.leg_m * 1.6 * spec.bead_texels_per_m)
        phase_img = ndimage.zoom(phase, (rows_tex / phase.shape[0], cols / phase.shape[1]), order=1)
        part.add_textured_geom(f"weld_bead_{k}", fillet_mesh(bead),
                               np.flipud(textures.weld_bead(phase_img.shape, rng, phase_img)), specular=1.0,
                               shininess=0.8, collide=False)
        rows.append(np.column_stack([np.full(len(bead.crown_m), k), bead.crown_m, np.zeros(len(bead.crown_m))]))

    y_lo, y_hi = min(p.y_m[0] for p in plates), max(p.y_m[1] for p in plates)
    half_sheet = 0.5 * MarkerSheet("probe", 0).size_m[1]
    part.add_marker_sheets((y_lo - half_sheet - spec.sheet_gap_m, y_hi + half_sheet + spec.sheet_gap_m), spec.seed)

    write_seam_csv(np.concatenate(rows), out_dir / "seam.csv")
    write_seam_prior(spec, fillets, out_dir / "seam_prior.json")
    part.write()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="scene folder to write the part files into")
    parser.add_argument("--kind", choices=("t_joint", "lap_joint"), default="t_joint")
    parser.add_argument("--seed", type=int, default=PlateJointSpec.seed)
    args = parser.parse_args()
    generate(PlateJointSpec(kind=args.kind, seed=args.seed), args.out)
    write_table_top(TableTopSpec(), args.out / "assets")


if __name__ == "__main__":
    main()
