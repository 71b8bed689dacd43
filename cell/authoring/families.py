"""Parametric families of welded parts: random members as a mesh and its joint lines.

Every family draws its dimensions from stated ranges with one seeded generator and returns
what a user would bring: a closed part mesh and the seams' joint lines, in metres in the
part's own frame (z up, resting on z = 0). ``cell scene random`` then makes the scene by the
same path as ``cell scene new``. Finishes and bead sizes are drawn as well.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import trimesh

from cell.authoring.bead import BeadSpec
from cell.errors import CellError

PIPE_SECTIONS = 96  # facets around a pipe: within 0.03 mm of the round pipe at 60 mm radius
FINISH_WEIGHTS = {"mill_scale": 0.3, "ground": 0.15, "brushed": 0.1, "primer": 0.1, "galvanized": 0.1,
                  "stainless": 0.1, "rusty": 0.15}
EVALUATION_SEEDS_FROM = 1_000_000
"""Part seeds from here on are kept for evaluation (``cell benchmark``): training data draws its
parts below it, so a benchmark part is one no trained model has seen."""


@dataclass(frozen=True)
class FamilyPart:
    """A random family member: mesh (closed, metres, z up on z = 0), joint lines (N, 3) each,
    its finish and bead, and the drawn parameters (for the README)."""

    family: str
    mesh: trimesh.Trimesh
    seams_m: tuple[np.ndarray, ...]
    finish: str
    bead: BeadSpec
    parameters: dict = field(default_factory=dict)


def _box(x: tuple[float, float], y: tuple[float, float], z: tuple[float, float]) -> trimesh.Trimesh:
    box = trimesh.creation.box((x[1] - x[0], y[1] - y[0], z[1] - z[0]))
    box.apply_translation(((x[0] + x[1]) / 2, (y[0] + y[1]) / 2, (z[0] + z[1]) / 2))
    return box


def _cylinder(radius: float, length: float, axis: str, centre: tuple[float, float, float]) -> trimesh.Trimesh:
    c = trimesh.creation.cylinder(radius=radius, height=length, sections=PIPE_SECTIONS)
    if axis == "x":
        c.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    c.apply_translation(centre)
    return c


def _union(*parts: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(list(parts), engine="manifold")


def _minus(part: trimesh.Trimesh, *tools: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.difference([part, *tools], engine="manifold")


def _circle(radius: float, centre: np.ndarray, axis: str, n: int = 720) -> np.ndarray:
    """A joint circle about ``axis`` through ``centre`` (the pipes' facets lie within 0.03 mm of it)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    if axis == "z":
        pts = np.column_stack([radius * np.cos(a), radius * np.sin(a), np.zeros(n)])
    else:
        pts = np.column_stack([np.zeros(n), radius * np.sin(a), radius * np.cos(a)])
    return pts + centre


def _bead(rng: np.random.Generator) -> BeadSpec:
    return BeadSpec(fillet_leg_m=rng.uniform(0.004, 0.008), fillet_convexity_m=rng.uniform(0.0003, 0.0012),
                    butt_half_width_m=rng.uniform(0.003, 0.0055), butt_crown_m=rng.uniform(0.001, 0.0025))


def _line(a: np.ndarray, b: np.ndarray, n: int = 50) -> np.ndarray:
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)


def plate_butt(rng: np.random.Generator) -> dict:
    """Two plates butted flush, welded across the top along a straight or curved joint line."""
    length, width, thick = rng.uniform(0.2, 0.32), rng.uniform(0.12, 0.2), rng.uniform(0.006, 0.012)
    mesh = _box((-length / 2, length / 2), (-width / 2, width / 2), (0.0, thick))
    y = np.linspace(-width / 2 + 0.012, width / 2 - 0.012, 120)
    curved = bool(rng.random() < 0.5)
    sway = rng.uniform(0.02, 0.05) * (1 if curved else 0)
    x = sway * np.sin(np.pi * y / (width / 2 - 0.012) * rng.choice([0.5, 1.0]))
    seam = np.column_stack([x, y, np.full_like(y, thick)])
    return dict(mesh=mesh, seams=(seam,), params=dict(length_m=length, width_m=width, thickness_m=thick,
                                                      curved=curved, sway_m=sway))


def t_joint(rng: np.random.Generator) -> dict:
    """A web standing on a base plate, fillet-welded along both feet."""
    length, width, base_t = rng.uniform(0.2, 0.32), rng.uniform(0.12, 0.18), rng.uniform(0.006, 0.012)
    web_t, web_h = rng.uniform(0.006, 0.012), rng.uniform(0.04, 0.08)
    mesh = _union(_box((-length / 2, length / 2), (-width / 2, width / 2), (0.0, base_t)),
                  _box((-length / 2, length / 2), (-web_t / 2, web_t / 2), (base_t, base_t + web_h)))
    end = length / 2 - 0.012
    seams = tuple(_line(np.array([-end, s * web_t / 2, base_t]), np.array([end, s * web_t / 2, base_t]))
                  for s in (1, -1))
    return dict(mesh=mesh, seams=seams, params=dict(length_m=length, base_width_m=width, base_thickness_m=base_t,
                                                    web_thickness_m=web_t, web_height_m=web_h))


def lap_joint(rng: np.random.Generator) -> dict:
    """A plate lying over another's edge, fillet-welded along its own edge."""
    length, width, base_t = rng.uniform(0.2, 0.32), rng.uniform(0.12, 0.18), rng.uniform(0.006, 0.012)
    upper_w, upper_t, overlap = rng.uniform(0.08, 0.14), rng.uniform(0.006, 0.01), rng.uniform(0.03, 0.06)
    edge = width / 2 - overlap
    mesh = _union(_box((-length / 2, length / 2), (-width / 2, width / 2), (0.0, base_t)),
                  _box((-length / 2, length / 2), (edge, edge + upper_w), (base_t, base_t + upper_t)))
    end = length / 2 - 0.012
    seam = _line(np.array([-end, edge, base_t]), np.array([end, edge, base_t]))
    return dict(mesh=mesh, seams=(seam,), params=dict(length_m=length, base_width_m=width, upper_width_m=upper_w,
                                                      upper_thickness_m=upper_t, overlap_m=overlap))


def outside_corner(rng: np.random.Generator) -> dict:
    """Two plates meeting edge to edge at a right angle, ridge up, welded along the outside corner."""
    length, leg, thick = rng.uniform(0.2, 0.32), rng.uniform(0.06, 0.1), rng.uniform(0.006, 0.01)
    # an L section turned 45 degrees so that both plates' far edges rest on the table
    a = _box((-length / 2, length / 2), (0.0, leg), (0.0, thick))
    b = _box((-length / 2, length / 2), (0.0, thick), (0.0, leg))
    ell = _union(a, b)
    # the outer corner is the x axis, its faces' normals -y and -z: turned 225 deg, it points up
    ell.apply_transform(trimesh.transformations.rotation_matrix(np.pi * 1.25, (1, 0, 0)))
    lift = -ell.bounds[0, 2]
    ell.apply_translation((0, 0, lift))
    end = length / 2 - 0.012
    ridge = np.array([0.0, 0.0, lift])
    seam = _line(ridge + [-end, 0, 0], ridge + [end, 0, 0])
    return dict(mesh=ell, seams=(seam,), params=dict(length_m=length, plate_width_m=leg, thickness_m=thick))


def tube_butt(rng: np.random.Generator) -> dict:
    """Two rectangular hollow sections butted end to end (the paper's part), welded around."""
    w, h, wall = rng.uniform(0.06, 0.12), rng.uniform(0.04, 0.08), rng.uniform(0.003, 0.005)
    length = rng.uniform(0.3, 0.42)
    radius = rng.uniform(1.6, 2.4) * wall  # EN 10219 outer corner radii
    outer = _rounded_box(length, w, h, radius)
    inner = _rounded_box(length + 0.01, w - 2 * wall, h - 2 * wall, max(radius - wall, 0.0005))
    mesh = _minus(outer, inner)
    mesh.apply_translation((0, 0, h / 2))
    section = trimesh.intersections.mesh_plane(outer, (1, 0, 0), (0, 0, 0))
    loop = _ordered_loop(section.reshape(-1, 3)) + np.array([0, 0, h / 2])
    seam = np.concatenate([loop, loop[:1]])  # closed: the loop returns to its first point
    return dict(mesh=mesh, seams=(seam,), params=dict(section_width_m=w, section_height_m=h, wall_m=wall,
                                                      length_m=length, corner_radius_m=radius))


def _rounded_box(length: float, w: float, h: float, radius: float) -> trimesh.Trimesh:
    """A box along x with rounded edges along x (a hollow section's outline), centred on the origin."""
    cores = [_box((-length / 2, length / 2), (-w / 2 + radius, w / 2 - radius), (-h / 2, h / 2)),
             _box((-length / 2, length / 2), (-w / 2, w / 2), (-h / 2 + radius, h / 2 - radius))]
    corners = [_cylinder(radius, length, "x", (0, sy * (w / 2 - radius), sz * (h / 2 - radius)))
               for sy in (-1, 1) for sz in (-1, 1)]
    return _union(*cores, *corners)


def _ordered_loop(points: np.ndarray) -> np.ndarray:
    """Cut points of a convex section ordered by angle around their centre (duplicates merged)."""
    pts = np.unique(np.round(points, 9), axis=0)
    centre = pts.mean(axis=0)
    angle = np.arctan2(pts[:, 2] - centre[2], pts[:, 1] - centre[1])
    return pts[np.argsort(angle)]


def pipe_butt(rng: np.random.Generator) -> dict:
    """Two round pipes butted end to end, lying on the table, welded around (a girth weld)."""
    r, wall, length = rng.uniform(0.03, 0.06), rng.uniform(0.003, 0.006), rng.uniform(0.25, 0.4)
    mesh = _minus(_cylinder(r, length, "x", (0, 0, 0)), _cylinder(r - wall, length + 0.01, "x", (0, 0, 0)))
    lift = -mesh.bounds[0, 2]
    mesh.apply_translation((0, 0, lift))
    seam = _circle(r, np.array([0.0, 0.0, lift]), "x")
    return dict(mesh=mesh, seams=(seam,), params=dict(outer_radius_m=r, wall_m=wall, length_m=length))


def pipe_on_plate(rng: np.random.Generator) -> dict:
    """A pipe standing on a plate, fillet-welded around its foot."""
    r, wall, height = rng.uniform(0.03, 0.06), rng.uniform(0.003, 0.006), rng.uniform(0.06, 0.14)
    side, thick = rng.uniform(2.6, 4.0) * r, rng.uniform(0.008, 0.014)
    pipe = _minus(_cylinder(r, height, "z", (0, 0, thick + height / 2)),
                  _cylinder(r - wall, height + 0.01, "z", (0, 0, thick + height / 2)))
    mesh = _union(_box((-side / 2, side / 2), (-side / 2, side / 2), (0.0, thick)), pipe)
    return dict(mesh=mesh, seams=(_circle(r, np.array([0, 0, thick]), "z"),),
                params=dict(outer_radius_m=r, wall_m=wall, height_m=height, plate_side_m=side, plate_thickness_m=thick))


def set_on_branch(rng: np.random.Generator) -> dict:
    """A branch pipe set on a header pipe, fillet-welded along the saddle where they meet."""
    big_r, wall, length = rng.uniform(0.045, 0.07), rng.uniform(0.004, 0.006), rng.uniform(0.28, 0.4)
    small_r, height = rng.uniform(0.4, 0.75) * big_r, rng.uniform(0.05, 0.1)
    header = _cylinder(big_r, length, "x", (0, 0, big_r))
    branch = _cylinder(small_r, height + big_r, "z", (0, 0, big_r + (height + big_r) / 2))
    mesh = _minus(_union(header, branch), _cylinder(big_r - wall, length + 0.01, "x", (0, 0, big_r)),
                  _cylinder(small_r - wall, height + 2 * big_r, "z", (0, 0, big_r + height / 2 + big_r / 2)))
    # the saddle: the branch's cylinder meets the header's at z = R + sqrt(R^2 - y^2)
    a = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    x, y = small_r * np.cos(a), small_r * np.sin(a)
    z = big_r + np.sqrt(big_r**2 - y**2)
    return dict(mesh=mesh, seams=(np.column_stack([x, y, z]),),
                params=dict(header_radius_m=big_r, branch_radius_m=small_r, wall_m=wall, header_length_m=length,
                            branch_height_m=height))


def flange_on_pipe(rng: np.random.Generator) -> dict:
    """A slip-on flange on a pipe standing on it, fillet-welded where the pipe leaves the flange."""
    r, wall, height = rng.uniform(0.03, 0.05), rng.uniform(0.003, 0.006), rng.uniform(0.06, 0.14)
    flange_r, flange_t = rng.uniform(2.0, 2.6) * r, rng.uniform(0.012, 0.02)
    n_bolts = int(rng.choice([4, 6, 8]))
    bolt_circle, bolt_r = 0.5 * (flange_r + r) + 0.004, rng.uniform(0.005, 0.008)
    flange = _cylinder(flange_r, flange_t, "z", (0, 0, flange_t / 2))
    holes = [_cylinder(bolt_r, flange_t + 0.01, "z", (bolt_circle * np.cos(t), bolt_circle * np.sin(t), flange_t / 2))
             for t in np.arange(n_bolts) * 2 * np.pi / n_bolts + np.pi / n_bolts]
    pipe = _cylinder(r, height + flange_t, "z", (0, 0, (height + flange_t) / 2))
    bore = _cylinder(r - wall, height + flange_t + 0.01, "z", (0, 0, (height + flange_t) / 2))
    mesh = _minus(_union(flange, pipe), bore, *holes)
    return dict(mesh=mesh, seams=(_circle(r, np.array([0, 0, flange_t]), "z"),),
                params=dict(pipe_radius_m=r, wall_m=wall, pipe_height_m=height, flange_radius_m=flange_r,
                            flange_thickness_m=flange_t, bolts=n_bolts))


def curved_bracket(rng: np.random.Generator) -> dict:
    """A web bent along an arc standing on a base plate, fillet-welded along its curved feet."""
    radius, sweep = rng.uniform(0.08, 0.16), np.deg2rad(rng.uniform(60.0, 110.0))
    web_t, web_h, base_t = rng.uniform(0.006, 0.01), rng.uniform(0.04, 0.07), rng.uniform(0.008, 0.012)
    n = 90
    a = np.linspace(-sweep / 2, sweep / 2, n)
    ring = [np.column_stack([r * np.sin(a), r * np.cos(a) - radius]) for r in (radius + web_t / 2, radius - web_t / 2)]
    outline = np.concatenate([ring[0], ring[1][::-1]])
    faces = []
    for i in range(n - 1):
        j = 2 * n - 1 - i
        faces += [[i, i + 1, j - 1], [i, j - 1, j]]
    web = trimesh.creation.extrude_triangulation(outline, np.array(faces), web_h)
    if web.volume < 0:
        web.invert()
    web.apply_translation((0, 0, base_t))
    (x0, y0), (x1, y1) = outline.min(axis=0) - 0.03, outline.max(axis=0) + 0.03
    mesh = _union(_box((x0, x1), (y0, y1), (0.0, base_t)), web)
    inset = 0.012 / radius  # the beads stop short of the web's ends
    a_seam = np.linspace(-sweep / 2 + inset, sweep / 2 - inset, 240)
    seams = tuple(np.column_stack([r * np.sin(a_seam), r * np.cos(a_seam) - radius, np.full_like(a_seam, base_t)])
                  for r in (radius + web_t / 2, radius - web_t / 2))
    return dict(mesh=mesh, seams=seams, params=dict(arc_radius_m=radius, sweep_deg=float(np.rad2deg(sweep)),
                                                    web_thickness_m=web_t, web_height_m=web_h, base_thickness_m=base_t))


FAMILIES: dict[str, Callable[[np.random.Generator], dict]] = {
    "plate_butt": plate_butt, "t_joint": t_joint, "lap_joint": lap_joint, "outside_corner": outside_corner,
    "tube_butt": tube_butt, "pipe_butt": pipe_butt, "pipe_on_plate": pipe_on_plate, "set_on_branch": set_on_branch,
    "flange_on_pipe": flange_on_pipe, "curved_bracket": curved_bracket,
}


def check_family_names(names: tuple[str, ...] | list[str]) -> None:
    """A CellError naming every unknown family among names, and the families there are."""
    unknown = sorted(set(names) - set(FAMILIES))
    if unknown:
        raise CellError(f"unknown part famil{'ies' if len(unknown) > 1 else 'y'} {', '.join(unknown)}; "
                        f"families: {', '.join(FAMILIES)}")


def random_part(family: str, seed: int) -> FamilyPart:
    """The family's member for ``seed``: the same seed gives the same part, finish and bead."""
    if family not in FAMILIES:
        raise CellError(f"unknown part family {family!r}; families: {', '.join(FAMILIES)}")
    if seed < 0:
        raise CellError(f"--seed must be 0 or more, got {seed}")
    rng = np.random.default_rng([seed, list(FAMILIES).index(family)])
    drawn = FAMILIES[family](rng)
    mesh = drawn["mesh"]
    if not mesh.is_watertight:
        raise CellError(f"the {family} member of seed {seed} is not a closed mesh; this is a bug of the family")
    finish = str(rng.choice(list(FINISH_WEIGHTS), p=np.array(list(FINISH_WEIGHTS.values()))))
    params = {k: round(v, 5) if isinstance(v, float) else v for k, v in drawn["params"].items()}
    return FamilyPart(family=family, mesh=mesh, seams_m=tuple(drawn["seams"]), finish=finish, bead=_bead(rng),
                      parameters=params)
