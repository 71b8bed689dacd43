"""Texture atlases for meshes without UVs, painted from the 3D position of every texel.

xatlas cuts the mesh into charts and packs them at a stated texel density. Every texel is
mapped back to the point of the surface it shows, and the finish is painted there from solid
(3D) noise: so the pattern runs on across chart seams, no two places of the part look alike
(repeating textures make photogrammetry register views at wrong places), and heat tint and
spatter follow the true distance to the bead.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import xatlas
from scipy import ndimage
from scipy.spatial import cKDTree

from cell.authoring.meshio import TexturedMesh
from cell.authoring.textures import heat_tint

MAX_ATLAS_PX = 4096  # the side of the largest texture written; denser requests are thinned to fit
SPATTER_RGB = np.array([0.22, 0.21, 0.20])  # solidified droplets: dark oxide


@dataclass(frozen=True)
class Finish:
    """How a surface looks: colours (linear RGB in [0, 1]) blended by solid noise, and gloss.

    blotch_m and grain_m are the periods of the coarse and fine noise; streak_m > 0 stretches
    the fine noise along x of the part into grinding or brushing marks; patch_share is the
    share of the surface showing patch_rgb (bare metal through mill scale, rust, spangles).
    """

    name: str
    dark_rgb: tuple[float, float, float]
    light_rgb: tuple[float, float, float]
    patch_rgb: tuple[float, float, float]
    patch_share: float
    blotch_m: float
    grain_m: float
    grain_weight: float
    streak_m: float
    specular: float
    shininess: float


FINISHES = {f.name: f for f in (
    Finish("mill_scale", (0.16, 0.17, 0.19), (0.48, 0.50, 0.53), (0.56, 0.57, 0.58), 0.12, 0.06, 0.004, 0.35,
           0.0, 0.7, 0.45),
    Finish("ground", (0.42, 0.42, 0.43), (0.66, 0.66, 0.67), (0.30, 0.30, 0.32), 0.10, 0.08, 0.0015, 0.6,
           0.03, 0.8, 0.6),
    Finish("brushed", (0.52, 0.52, 0.53), (0.72, 0.72, 0.73), (0.45, 0.45, 0.46), 0.05, 0.15, 0.0008, 0.7,
           0.08, 0.9, 0.7),
    Finish("primer", (0.38, 0.16, 0.12), (0.55, 0.25, 0.18), (0.30, 0.13, 0.10), 0.08, 0.10, 0.003, 0.25,
           0.0, 0.25, 0.2),
    Finish("galvanized", (0.55, 0.57, 0.58), (0.78, 0.80, 0.81), (0.45, 0.47, 0.49), 0.35, 0.02, 0.006, 0.6,
           0.0, 0.6, 0.5),
    Finish("stainless", (0.60, 0.61, 0.62), (0.70, 0.71, 0.72), (0.64, 0.65, 0.66), 0.02, 0.20, 0.002, 0.3,
           0.0, 1.0, 0.85),
    Finish("rusty", (0.22, 0.12, 0.07), (0.55, 0.30, 0.14), (0.30, 0.28, 0.27), 0.30, 0.05, 0.003, 0.45,
           0.0, 0.2, 0.15),
)}

# a given bead mesh has no ripple field to follow: bright weld metal with golden oxide
WELD_METAL = Finish("weld_metal", (0.30, 0.29, 0.28), (0.70, 0.69, 0.66), (0.55, 0.45, 0.30), 0.25, 0.004, 0.0008,
                    0.5, 0.0, 1.0, 0.8)


def _lattice_hash(i: np.ndarray, j: np.ndarray, k: np.ndarray, seed: int) -> np.ndarray:
    """A value in [0, 1) for every integer lattice point (i, j, k): no period, no table."""
    h = (i.astype(np.uint64) * np.uint64(0x9E3779B1) ^ j.astype(np.uint64) * np.uint64(0x85EBCA77)
         ^ k.astype(np.uint64) * np.uint64(0xC2B2AE3D) ^ np.uint64(seed) * np.uint64(0x27D4EB2F))
    h ^= h >> np.uint64(15)
    h *= np.uint64(0x2C1B3C6D)
    h ^= h >> np.uint64(12)
    return (h & np.uint64(0xFFFFFF)).astype(np.float32) * np.float32(1.0 / 0x1000000)


def solid_noise(points_m: np.ndarray, period_m: float, seed: int, octaves: int = 4,
                stretch: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """Fractal value noise of 3D points (N, 3) in [0, 1]; ``stretch`` lengthens features per axis."""
    total = np.zeros(len(points_m), np.float32)
    weight, amplitude, period = 0.0, 1.0, period_m
    scaled = points_m / np.asarray(stretch)
    for octave in range(octaves):
        # offset so lattice coordinates stay positive for any part placement
        x = scaled / period + 1.0e4
        i0 = np.floor(x).astype(np.int64)
        f = (x - i0).astype(np.float32)
        f = f * f * (3 - 2 * f)  # smoothstep between lattice points
        (i, j, k), (fx, fy, fz) = i0.T, f.T
        s = seed + 7919 * octave

        def corner(di: int, dj: int, dk: int) -> np.ndarray:
            return _lattice_hash(i + di, j + dj, k + dk, s)

        def lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
            return a + t * (b - a)

        x00, x10 = lerp(corner(0, 0, 0), corner(1, 0, 0), fx), lerp(corner(0, 1, 0), corner(1, 1, 0), fx)
        x01, x11 = lerp(corner(0, 0, 1), corner(1, 0, 1), fx), lerp(corner(0, 1, 1), corner(1, 1, 1), fx)
        total += amplitude * lerp(lerp(x00, x10, fy), lerp(x01, x11, fy), fz)
        weight += amplitude
        amplitude *= 0.5
        period *= 0.5
    return total / weight


@dataclass(frozen=True)
class Atlas:
    """A mesh cut into charts: mesh (vertices split at chart seams, UVs in OBJ convention) and
    the texel grid: positions_m (H, W, 3) and covered (H, W) for every texel the charts show."""

    mesh: TexturedMesh
    positions_m: np.ndarray
    normals: np.ndarray
    covered: np.ndarray
    texels_per_m: float


def build_atlas(vertices_m: np.ndarray, faces: np.ndarray, texels_per_m: float, padding_px: int = 8) -> Atlas:
    """Charts packed at ``texels_per_m`` (thinned to fit MAX_ATLAS_PX), and each texel's surface point.

    The gutter between charts (padding_px) keeps the renderer's coarser mipmap levels from mixing
    neighbouring charts into a visible line along every chart seam."""
    area = float(np.linalg.norm(np.cross(vertices_m[faces[:, 1]] - vertices_m[faces[:, 0]],
                                         vertices_m[faces[:, 2]] - vertices_m[faces[:, 0]]), axis=1).sum() / 2)
    # charts pack to about half the atlas: keep the side within the limit
    density = min(texels_per_m, MAX_ATLAS_PX / np.sqrt(2.2 * area))
    atlas = xatlas.Atlas()
    atlas.add_mesh(vertices_m.astype(np.float32), faces.astype(np.uint32))
    pack = xatlas.PackOptions()
    pack.texels_per_unit = float(density)
    pack.padding = padding_px
    pack.bilinear = True
    atlas.generate(xatlas.ChartOptions(), pack)
    vmapping, indices, uv = atlas[0]
    w, h = atlas.width, atlas.height
    verts = vertices_m[vmapping]
    # rasterize every chart triangle with its index: the texels it covers
    ids = np.zeros((h, w), np.int32)
    pix = np.round(uv * [w, h] * 16).astype(np.int32)  # 4 fractional bits for sub-texel accuracy
    for k, tri in enumerate(indices):
        cv2.fillConvexPoly(ids, pix[tri], k + 1, lineType=cv2.LINE_8, shift=4)
    rows, cols = np.nonzero(ids)
    tri = indices[ids[rows, cols] - 1]
    p = np.stack([(cols + 0.5) / w, (rows + 0.5) / h], axis=1)
    a, b, c = uv[tri[:, 0]], uv[tri[:, 1]], uv[tri[:, 2]]
    v0, v1, v2 = b - a, c - a, p - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    den = np.where(np.abs(den) < 1e-20, 1e-20, den)
    l1 = np.clip((v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den, 0, 1)
    l2 = np.clip((v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den, 0, 1 - l1)
    pos = (1 - l1 - l2)[:, None] * verts[tri[:, 0]] + l1[:, None] * verts[tri[:, 1]] + l2[:, None] * verts[tri[:, 2]]
    face_normal = np.cross(verts[tri[:, 1]] - verts[tri[:, 0]], verts[tri[:, 2]] - verts[tri[:, 0]])
    face_normal /= np.maximum(np.linalg.norm(face_normal, axis=1, keepdims=True), 1e-15)
    positions = np.zeros((h, w, 3))
    normals = np.zeros((h, w, 3))
    positions[rows, cols], normals[rows, cols] = pos, face_normal
    covered = ids > 0
    # the image's rows run down while v runs up (OBJ): flip the texture coordinate, not the image
    mesh = TexturedMesh(verts, np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]), indices.astype(np.int64))
    return Atlas(mesh=mesh, positions_m=positions, normals=normals, covered=covered, texels_per_m=density)


@dataclass(frozen=True)
class WeldSurroundings:
    """What the weld leaves on the faces beside it: toe points (N, 3) of all beads, metres."""

    toes_m: np.ndarray
    heat_tint_reach_m: float = 0.016
    spatter_reach_m: float = 0.02
    spatter_per_m: float = 1500.0  # droplets per metre of bead


def paint(atlas: Atlas, finish: Finish, seed: int, weld: WeldSurroundings | None = None) -> np.ndarray:
    """The atlas image, uint8 (H, W, 3): the finish, heat tint and spatter beside the weld."""
    return atlas_image(atlas, paint_texels(atlas, finish, seed, weld))


def paint_texels(atlas: Atlas, finish: Finish, seed: int, weld: WeldSurroundings | None = None) -> np.ndarray:
    """Linear RGB (N, 3) of the atlas's covered texels (row-major): the finish, heat tint and spatter."""
    rng = np.random.default_rng(seed)
    pts = atlas.positions_m[atlas.covered]
    blotch = solid_noise(pts, finish.blotch_m, seed, octaves=3)
    stretch = (finish.streak_m / finish.grain_m, 1.0, 1.0) if finish.streak_m > 0 else (1.0, 1.0, 1.0)
    grain = solid_noise(pts, finish.grain_m, seed + 1, octaves=2, stretch=stretch)
    value = (1 - finish.grain_weight) * blotch + finish.grain_weight * grain
    dark, light = np.asarray(finish.dark_rgb), np.asarray(finish.light_rgb)
    rgb = dark + value[:, None] * (light - dark)
    if finish.patch_share > 0:
        patches = solid_noise(pts, 0.3 * finish.blotch_m, seed + 2, octaves=2)
        edge = np.quantile(patches, 1 - finish.patch_share)
        blend = np.clip((patches - edge) / 0.05, 0, 1)[:, None]  # soft-edged patches
        rgb = rgb * (1 - blend) + np.asarray(finish.patch_rgb) * (0.85 + 0.3 * grain[:, None]) * blend
    if weld is not None and len(weld.toes_m):
        dist, _ = cKDTree(weld.toes_m).query(pts, distance_upper_bound=2 * weld.heat_tint_reach_m)
        dist = np.where(np.isfinite(dist), dist, 2 * weld.heat_tint_reach_m)
        tint, w = heat_tint(dist, weld.heat_tint_reach_m)
        w = w * (0.6 + 0.4 * solid_noise(pts, 0.004, seed + 3, octaves=1))
        rgb = rgb * (1 - w[:, None]) + tint * w[:, None]
        rgb = _spatter(rgb, pts, dist, weld, rng)
    return rgb


def atlas_image(atlas: Atlas, rgb: np.ndarray) -> np.ndarray:
    """The atlas image, uint8 (H, W, 3), of the covered texels' colours rgb (N, 3), the charts' colours
    bled into the gutters so that filtering at chart edges shows no seams."""
    image = np.zeros(atlas.covered.shape + (3,))
    image[atlas.covered] = rgb
    # gutters take the nearest chart texel's colour
    _, (ri, ci) = ndimage.distance_transform_edt(~atlas.covered, return_indices=True)
    image = image[ri, ci]
    return (np.clip(image, 0, 1) * 255 + 0.5).astype(np.uint8)


def _spatter(rgb: np.ndarray, pts: np.ndarray, dist_m: np.ndarray, weld: WeldSurroundings,
             rng: np.random.Generator) -> np.ndarray:
    """Dark droplets (0.2-0.9 mm) strewn near the toes, denser closer in."""
    near = np.nonzero(dist_m < weld.spatter_reach_m)[0]
    if not len(near):
        return rgb
    bead_length = len(weld.toes_m) * 0.5e-3 / 2  # toes are sampled every 0.5 mm on both sides
    n = int(weld.spatter_per_m * bead_length)
    p_near = np.exp(-dist_m[near] / (0.3 * weld.spatter_reach_m))
    centres = pts[rng.choice(near, size=min(n, len(near)), p=p_near / p_near.sum())]
    radii = rng.uniform(0.0002, 0.0009, len(centres))
    tree = cKDTree(pts[near])
    out = rgb.copy()
    for hit in tree.query_ball_point(centres, radii):
        rows = near[hit]
        out[rows] = out[rows] * 0.35 + 0.65 * SPATTER_RGB
    return out
