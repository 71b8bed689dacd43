"""Any part into the cell: a scene folder made from a part mesh and its seam, by one path.

``generate_scene`` reads the part and the seam, places the part on the table, builds the bead
along the seam where no bead mesh is given, paints the part and the bead, decomposes the part
into convex collision proxies, lays the marker sheets on free table area, writes every file of
the scene folder (DESIGN.md, on-disk contracts) and checks the result. It writes into a
temporary folder beside OUT and renames it into place at the end, so a failure leaves nothing.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import open3d as o3d
import trimesh
from scipy import ndimage

from cell.authoring import textures
from cell.authoring.bead import FLUSH_OPENING_RAD, Bead, BeadSpec, bead_mesh, build_bead
from cell.authoring.joint_sections import SeamPath, read_joint, resample_seam
from cell.authoring.meshio import TexturedMesh, write_obj
from cell.authoring.part_builder import PartBuilder, write_seam_csv
from cell.authoring.part_import import (SEAM_SPACING_M, Placement, UserSeam, check_seam_on_part, load_part,
                                        placement_transform, raycasting_scene, read_user_seam)
from cell.authoring.shop_marks import paint_shop_marks
from cell.authoring.surface_texture import (FINISHES, WELD_METAL, WeldSurroundings, atlas_image, build_atlas, paint,
                                            paint_texels)
from cell.authoring.table import TableTopSpec, write_table_top
from cell.errors import SceneError
from cell.sim.markers import A4_LANDSCAPE_M
from cell.sim.robot import ROBOTS_DIR

CELL_TEMPLATE = Path(__file__).with_name("cell_template.xml")
ROBOT = "ur5e"
SHEET_GAP_M = 0.02  # between the part's footprint and a marker sheet
TABLE_MARGIN_M = 0.01  # sheets keep this far from the table's edge
COLLISION_HULLS = 24  # most convex pieces the part's collision proxy is cut into
COLLISION_THRESHOLD = 0.05  # CoACD concavity bound, a share of the part's size
# CoACD's cut search (iterations, nodes): less than its defaults (150, 20) halves the time on a bolted
# flange for hulls of the same count; the robot keeps a 10 mm margin from them anyway
COLLISION_SEARCH = (60, 10)
# zlib level of the textures: a scene is made in seconds, and Pillow's optimize costs seconds per image
PNG_COMPRESS_LEVEL = 3
BEAD_REACH_FACTOR = 1.0  # the joint is read over the faces within one leg of the seam
SOURCE_DIR = "source"  # the scene folder's copy of the part, seam and bead files it was made from


@dataclass(frozen=True)
class SceneRequest:
    """What ``cell scene new`` is asked for. Lengths in metres unless the name says otherwise."""

    part: Path
    """part mesh (STL, OBJ, PLY, OFF, GLB/GLTF; STEP with build123d), in ``units``."""
    seam: Path
    """seam CSV ``seam_id,x,y,z``: the joint line(s) in the part's CAD frame and ``units``."""
    out: Path
    """scene folder to create; it must not exist yet."""
    bead: Path | None = None
    """a bead mesh in the CAD frame and units, used instead of a generated bead."""
    units: str = "mm"
    placement: Placement = Placement()
    finish: str = "mill_scale"
    """surface finish preset of the part (see FINISHES)."""
    seed: int = 0
    bead_spec: BeadSpec = BeadSpec()
    part_texels_per_m: float = 4000.0
    """texture density of the part (4 texels per mm); thinned for very large parts, the README says so."""
    bead_texels_per_m: float = 8000.0
    marker_texels_per_m: float = 8000.0
    """print resolution of the marker sheets' texture (8 per mm: sharp tag edges at any view distance)."""
    table_texels_per_m: float = 1000.0
    checks: bool = True
    """render and check the scene at the end (tags, weld mask, reach)."""
    collision_pieces: int = COLLISION_HULLS
    """most convex pieces of the part's collision proxy (CoACD); 1: the part's convex hull, at once but
    filling the part's concave insides, for scenes that are only rendered (training data)."""
    shop_marks: int = 0
    """soapstone guide lines, labels and paint strokes painted on the part (``cell.authoring.shop_marks``):
    look-alikes of a weld that are none, for testing that a seam found along one is flagged."""
    unasked_welds: int = 0
    """up to this many of the part's welds, the last ones (always leaving one), are made but left out of
    ``seam.csv`` and ``seam_prior.json``: welds the drawing does not ask for (one fillet of two to be
    ground), which the photos show as any other; a seam found along one is a wrong seam to be flagged."""
    description: str = ""
    """a paragraph for the README on where the part comes from."""
    remake: str = ""
    """the command that makes this scene again, for the README."""


@dataclass
class SceneSummary:
    """What was generated and measured; written into the scene's README."""

    name: str
    part_extent_m: tuple[float, float, float]
    seams: list[dict] = field(default_factory=list)
    part_texture_px: tuple[int, int] = (0, 0)
    part_texels_per_m: float = 0.0
    n_collision_hulls: int = 0
    marker_sheets: str = ""
    home: str = ""
    checks: dict = field(default_factory=dict)
    shop_marks: list[str] = field(default_factory=list)
    seconds: dict = field(default_factory=dict)


def joint_kind(opening_rad: float) -> str:
    """The bead's name for a joint whose faces open by ``opening_rad`` to the air."""
    if opening_rad > np.deg2rad(200.0):
        return "outside corner"
    return "butt" if opening_rad > FLUSH_OPENING_RAD else "fillet"


def _sheet_centres(mesh: trimesh.Trimesh, table: TableTopSpec) -> tuple[tuple[float, float], tuple[float, float]]:
    """Two sheets beside the part's long sides where they fit on the table, else beside its ends."""
    (x0, y0, _), (x1, y1, _) = mesh.bounds
    half_table = (table.length_m / 2 - TABLE_MARGIN_M, table.width_m / 2 - TABLE_MARGIN_M)
    sheet_x, sheet_y = A4_LANDSCAPE_M
    if max(abs(x0), abs(x1)) > half_table[0] or max(abs(y0), abs(y1)) > half_table[1]:
        raise SceneError(f"the part is {(x1 - x0) * 1000:.0f} x {(y1 - y0) * 1000:.0f} mm on the table but the table "
                         f"is {table.length_m * 1000:.0f} x {table.width_m * 1000:.0f} mm: check --units, or turn it "
                         "with --yaw-deg")
    ya, yb = y0 - SHEET_GAP_M - sheet_y / 2, y1 + SHEET_GAP_M + sheet_y / 2
    if max(abs(ya), abs(yb)) + sheet_y / 2 <= half_table[1]:
        return (0.0, ya), (0.0, yb)
    xa, xb = x0 - SHEET_GAP_M - sheet_x / 2, x1 + SHEET_GAP_M + sheet_x / 2
    if max(abs(xa), abs(xb)) + sheet_x / 2 <= half_table[0] and sheet_y / 2 <= half_table[1]:
        return (xa, 0.0), (xb, 0.0)
    raise SceneError(f"the part ({(x1 - x0) * 1000:.0f} x {(y1 - y0) * 1000:.0f} mm) leaves no room on the "
                     f"{table.length_m * 1000:.0f} x {table.width_m * 1000:.0f} mm table for two A4 marker sheets "
                     "beside it; turn it with --yaw-deg or check --units")


def _bead_from_mesh(bead: trimesh.Trimesh, bead_path: Path, seam: SeamPath, air_direction: np.ndarray,
                    reach_m: float) -> np.ndarray:
    """The crown line (S, 3) of a given bead mesh (workpiece frame, metres, read from bead_path):
    where a ray towards the joint along the air direction first meets the bead, at every station."""
    scene = raycasting_scene(bead)
    origins = seam.points_m + 3 * reach_m * air_direction
    rays = np.concatenate([origins, -air_direction], axis=1).astype(np.float32)
    t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    if not np.isfinite(t_hit).mean() > 0.9:
        raise SceneError(f"the bead mesh {bead_path} does not cover the seam: rays from above the joint hit it at "
                         f"{np.isfinite(t_hit).mean():.0%} of the stations; is it in the part's frame and units?")
    t_hit = np.where(np.isfinite(t_hit), t_hit, 3 * reach_m)
    return origins - t_hit[:, None] * air_direction


def _bead_texture(bead: Bead, spec: SceneRequest, rng: np.random.Generator) -> np.ndarray:
    """Weld metal with ripples, rows across the bead and columns along it (the mesh's u)."""
    phase = np.concatenate([bead.ripple_phase, bead.ripple_phase[:1]]) if bead.closed else bead.ripple_phase
    length = float(np.linalg.norm(np.diff(bead.crown_m, axis=0), axis=1).sum())
    cols = max(int(length * spec.bead_texels_per_m), 16)
    rows = max(int(float(bead.width_m.mean()) * 1.3 * spec.bead_texels_per_m), 8)
    if cols > 16384:  # the longest texture MuJoCo and most GPUs take
        cols = 16384
    phase_img = ndimage.zoom(phase.T, (rows / phase.shape[1], cols / phase.shape[0]), order=1)
    return np.flipud(textures.weld_bead(phase_img.shape, rng, phase_img))


def _collision_hulls(mesh: trimesh.Trimesh, seed: int, max_pieces: int = COLLISION_HULLS) -> list[TexturedMesh]:
    """Convex pieces of the part (CoACD) for MuJoCo's collisions, which take each mesh's hull."""
    if max_pieces == 1:
        parts = [(mesh.vertices, mesh.faces)]
    else:
        # imported here, after open3d: once coacd's library is loaded, importing open3d fails (std::bad_cast)
        import coacd

        coacd.set_log_level("error")
        parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), threshold=COLLISION_THRESHOLD,
                                max_convex_hull=max_pieces, preprocess_mode="auto", seed=seed,
                                mcts_iterations=COLLISION_SEARCH[0], mcts_nodes=COLLISION_SEARCH[1])
    hulls = []
    for vertices, faces in parts:
        hull = trimesh.Trimesh(vertices, faces).convex_hull
        hulls.append(TexturedMesh(np.asarray(hull.vertices), np.zeros((len(hull.vertices), 2)), np.asarray(hull.faces)))
    return hulls


def _parse_xml(path: Path) -> ET.ElementTree:
    """The MJCF as an element tree with its comments, which say why the cell is built as it is."""
    return ET.parse(path, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))


def _write_scene_xml(out_tmp: Path, out_final: Path, name: str) -> None:
    """scene.xml from the cell template: the scene's name and the path to the robot's MJCF."""
    tree = _parse_xml(CELL_TEMPLATE)
    root = tree.getroot()
    root.set("model", f"{name}_cell")
    robot_xml = ROBOTS_DIR / ROBOT / f"{ROBOT}.xml"
    for model in root.iter("model"):
        if model.get("name") == ROBOT:
            model.set("file", os.path.relpath(robot_xml, out_final.resolve()))
    tree.write(out_tmp / "scene.xml", encoding="unicode", xml_declaration=False)


def _choose_home(scene_dir: Path, summary: SceneSummary) -> None:
    """A part that comes close to the hanging arm's home pose gets the park pose (folded up under
    the beam) as home instead, where that is clear of it; both clearances go into the README."""
    from cell.authoring.scene_checks import CHECK_CAMERA, HOME_MARGIN_M, KEY_CLEARANCE_CAP_M, key_clearances
    from cell.sim.scene import load_cell

    clear = {key: m for key, (m, _) in key_clearances(load_cell(scene_dir, CHECK_CAMERA), ("home", "park")).items()}
    cap_mm = KEY_CLEARANCE_CAP_M * 1000
    summary.home = (f"home pose clearance {clear['home'] * 1000:.0f} mm, park pose {clear['park'] * 1000:.0f} mm "
                    f"({cap_mm:.0f} mm and more shown as {cap_mm:.0f})")
    if clear["home"] >= HOME_MARGIN_M or clear["park"] < HOME_MARGIN_M:
        return
    tree = _parse_xml(scene_dir / "scene.xml")
    keyframe = tree.getroot().find("keyframe")
    keys = {key.get("name"): key for key in keyframe.iter("key")}
    for attribute in ("qpos", "ctrl"):
        keys["home"].set(attribute, keys["park"].get(attribute))
    children = list(keyframe)
    at = children.index(keys["home"])
    if at > 0 and children[at - 1].tag is ET.Comment:
        children[at - 1].text = " home is the park pose: this part comes too close to the hanging arm's home (README) "
    tree.write(scene_dir / "scene.xml", encoding="unicode", xml_declaration=False)
    summary.home += ": the part comes too close to the template's home, so home is the park pose here"


def _seam_rows(seam_id: int, crown_m: np.ndarray, air_direction: np.ndarray) -> np.ndarray:
    """seam.csv rows; a stretch whose bead faces downwards or lies on the table is marked hidden."""
    hidden = (air_direction[:, 2] < -0.5) | (crown_m[:, 2] < 0.0005)
    return np.column_stack([np.full(len(crown_m), seam_id), crown_m, hidden.astype(float)])


def _write_seam_prior(seam: UserSeam, source: str, path: Path, spacing_m: float = 0.002) -> None:
    """What the user's drawing says: the joint lines themselves, to within the bead's size."""
    lines = []
    for pts, closed in zip(seam.polylines_m, seam.closed):
        resampled = resample_seam(pts, spacing_m, closed).points_m
        lines.append(np.round(np.concatenate([resampled, resampled[:1]]) if closed else resampled, 6).tolist())
    doc = {"frame": "workpiece", "units": "m", "source": source, "uncertainty_m": 0.01, "polylines": lines}
    path.write_text(json.dumps(doc) + "\n")


def generate_scene(request: SceneRequest) -> SceneSummary:
    """Write the scene folder ``request.out``; see the module docstring."""
    t_start = time.perf_counter()
    out = Path(request.out)
    if out.exists():
        raise SceneError(f"{out} already exists: choose a new --out (a scene folder is made whole, never mixed "
                         "into an existing one) or remove it first")
    if request.finish not in FINISHES:
        raise SceneError(f"unknown finish {request.finish!r}; finishes: {', '.join(FINISHES)}")
    if not out.parent.is_dir():
        raise SceneError(f"the folder {out.parent} for the new scene does not exist")
    if request.shop_marks < 0 or request.unasked_welds < 0:
        raise SceneError(f"shop_marks ({request.shop_marks}) and unasked_welds ({request.unasked_welds}) must be "
                         "0 or more")
    if request.collision_pieces < 1:
        raise SceneError(f"collision_pieces is {request.collision_pieces}: the part needs at least one convex piece")
    finish = FINISHES[request.finish]
    rng = np.random.default_rng(request.seed)

    mesh_cad = load_part(request.part, request.units)
    T_wp_cad = placement_transform(mesh_cad, request.placement)
    mesh = mesh_cad.copy()
    mesh.apply_transform(T_wp_cad)
    table = TableTopSpec(seed=request.seed + 7, texels_per_m=request.table_texels_per_m)
    sheets = _sheet_centres(mesh, table)
    user_seam = read_user_seam(request.seam, request.units, T_wp_cad)
    check_seam_on_part(mesh, user_seam, request.seam)
    name = out.name
    summary = SceneSummary(name=name, part_extent_m=tuple(float(v) for v in mesh.extents))
    summary.seconds["read"] = time.perf_counter() - t_start

    tmp = out.parent / f".{out.name}.partial"
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        _build(request, tmp, out, mesh, T_wp_cad, user_seam, sheets, table, finish, rng, summary)
        _choose_home(tmp, summary)
        if request.checks:
            from cell.authoring.scene_checks import run_checks

            t = time.perf_counter()
            summary.checks = run_checks(tmp)
            summary.seconds["checks"] = time.perf_counter() - t
        summary.seconds["total"] = time.perf_counter() - t_start
        (tmp / "README.md").write_text(readme(request, summary))
        tmp.rename(out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    return summary


def _build(request: SceneRequest, tmp: Path, out: Path, mesh: trimesh.Trimesh, T_wp_cad: np.ndarray,
           user_seam: UserSeam, sheets: tuple, table: TableTopSpec, finish, rng: np.random.Generator,
           summary: SceneSummary) -> None:
    part = PartBuilder(out.name, tmp, png_compress_level=PNG_COMPRESS_LEVEL)
    # the files the scene was made from travel with it, so that it can be made again
    source = tmp / SOURCE_DIR
    source.mkdir()
    for given in (request.part, request.seam, request.bead):
        if given is not None:
            shutil.copyfile(given, source / Path(given).name)
    spec = request.bead_spec

    t = time.perf_counter()
    given = None
    if request.bead is not None:
        given = load_part(request.bead, request.units)
        given.apply_transform(T_wp_cad)
    reach = BEAD_REACH_FACTOR * max(spec.fillet_leg_m, spec.butt_half_width_m)
    beads, rows, toes, joint_lines = [], [], [], []
    for seam_id, pts, closed in zip(user_seam.ids, user_seam.polylines_m, user_seam.closed):
        path = resample_seam(pts, SEAM_SPACING_M, closed)
        joint = read_joint(mesh, path, reach)
        joint_lines.append(path.points_m)
        opening = float(np.median(joint.opening_rad))
        if given is None:
            bead = build_bead(path, joint, spec, rng)
            crown = bead.crown_m
            beads.append(bead)
            toes.append(bead.toes_m.reshape(-1, 3))
            kind = joint_kind(opening)
        else:
            crown = _bead_from_mesh(given, request.bead, path, joint.air_direction, reach)
            toes.append(crown)
            kind = "given mesh"
        rows.append(_seam_rows(seam_id, crown, joint.air_direction))
        summary.seams.append({"seam_id": seam_id, "closed": closed, "length_mm": round(path.length_m * 1000, 1),
                              "bead": kind, "opening_deg_median": round(float(np.rad2deg(opening)), 1)})
    summary.seconds["bead"] = time.perf_counter() - t

    t = time.perf_counter()
    atlas = build_atlas(np.asarray(mesh.vertices), np.asarray(mesh.faces), request.part_texels_per_m)
    all_toes = np.concatenate(toes)
    rgb = paint_texels(atlas, finish, request.seed, WeldSurroundings(all_toes))
    if request.shop_marks:
        rgb, marks = paint_shop_marks(rgb, atlas.positions_m[atlas.covered], atlas.normals[atlas.covered], all_toes,
                                      joint_lines, request.shop_marks, atlas.texels_per_m, request.seed + 11)
        summary.shop_marks = [mark.describe() for mark in marks]
    image = atlas_image(atlas, rgb)
    part.add_textured_geom("part", atlas.mesh, image, specular=finish.specular, shininess=finish.shininess,
                           collide=False)
    summary.part_texture_px = (image.shape[1], image.shape[0])
    summary.part_texels_per_m = atlas.texels_per_m
    if given is None:
        for k, bead in enumerate(beads):
            # weld metal is bright and specular: the reflections that make weld segmentation hard
            part.add_textured_geom(f"weld_bead_{k}", bead_mesh(bead), _bead_texture(bead, request, rng),
                                   specular=1.0, shininess=0.8, collide=False)
    else:
        bead_atlas = build_atlas(np.asarray(given.vertices), np.asarray(given.faces), request.bead_texels_per_m)
        part.add_textured_geom("weld_bead_0", bead_atlas.mesh, paint(bead_atlas, WELD_METAL, request.seed + 1),
                               specular=1.0, shininess=0.8, collide=False)
    summary.seconds["textures"] = time.perf_counter() - t

    t = time.perf_counter()
    hulls = _collision_hulls(mesh, request.seed, request.collision_pieces)
    for k, hull in enumerate(hulls):
        write_obj(hull, part.assets / f"part_collision_{k}.obj")
        part.spec.add_mesh(name=f"part_collision_{k}", file=f"part_collision_{k}.obj")
        geom = part.body.add_geom(name=f"part_collision_{k}", type=mujoco.mjtGeom.mjGEOM_MESH,
                                  meshname=f"part_collision_{k}")
        geom.group = 3  # collision proxies: not rendered, not seen by the scanner's rays
        geom.rgba = [0.5, 0.5, 0.5, 0.0]
    summary.n_collision_hulls = len(hulls)
    summary.seconds["collision"] = time.perf_counter() - t

    part.add_marker_sheets_at(sheets, request.seed, request.marker_texels_per_m)
    summary.marker_sheets = ", ".join(f"({x * 1000:.0f}, {y * 1000:.0f}) mm" for x, y in sheets)
    # the drawing and the truth hold the welds asked for; the beads of the others are made all the same
    asked = len(rows) - min(request.unasked_welds, len(rows) - 1)
    for seam in summary.seams[asked:]:
        seam["asked"] = False
    write_seam_csv(np.concatenate(rows[:asked]), tmp / "seam.csv")
    drawing = UserSeam(user_seam.polylines_m[:asked], user_seam.closed[:asked], user_seam.ids[:asked])
    _write_seam_prior(drawing, f"user seam {Path(request.seam).name}", tmp / "seam_prior.json")
    write_table_top(table, part.assets)
    part.write()
    _write_scene_xml(tmp, out, out.name)


def readme(request: SceneRequest, summary: SceneSummary) -> str:
    """The scene's README: what was generated, from what, with which parameters, and the checks."""
    ex = summary.part_extent_m
    lines = [f"# {summary.name}", "",
             f"Generated by `cell scene new` from the part `{Path(request.part).name}` and the seam "
             f"`{Path(request.seam).name}` ({request.units}), seed {request.seed}.", "",
             *([request.description, ""] if request.description else []),
             "## The part",
             f"- {ex[0] * 1000:.1f} x {ex[1] * 1000:.1f} x {ex[2] * 1000:.1f} mm, placed {request.placement.mode}, "
             f"turned {request.placement.yaw_deg:g} deg about z, resting on the table (z = 0) and centred"
             + (" then shifted by ({:g}, {:g}) mm.".format(*(1000 * v for v in request.placement.offset_xy_m))
                if any(request.placement.offset_xy_m) else "."),
             f"- Finish `{request.finish}`; one texture atlas {summary.part_texture_px[0]} x "
             f"{summary.part_texture_px[1]} px (xatlas charts) at {summary.part_texels_per_m / 1000:.2f} texels per "
             "mm, painted from solid noise so nothing repeats; heat tint and spatter beside the bead.",
             *([f"- Shop marks painted on the part, none of them a weld: {'; '.join(summary.shop_marks)}."]
               if summary.shop_marks else []),
             f"- Collisions against {summary.n_collision_hulls} convex pieces (CoACD, threshold "
             f"{COLLISION_THRESHOLD}) in geom group 3; the textured mesh is visual only.",
             f"- Marker sheets (A4, 15 tags of 40 mm each, tag36h11) centred at {summary.marker_sheets}; "
             "`markers.json`.",
             "", "## The seams"]
    for seam in summary.seams:
        lines.append(f"- seam {seam['seam_id']}: {'closed' if seam['closed'] else 'open'}, {seam['length_mm']} mm, "
                     f"bead {seam['bead']}, faces opening {seam['opening_deg_median']} deg (median)"
                     + ("; a weld the drawing does not ask for: not in `seam.csv` nor `seam_prior.json`."
                        if seam.get("asked") is False else "."))
    b = request.bead_spec
    if request.bead is None:
        lines.append(f"- Generated beads: fillet leg {b.fillet_leg_m * 1000:.2f} mm with "
                     f"{b.fillet_convexity_m * 1000:.2f} mm convexity; butt bead {2 * b.butt_half_width_m * 1000:.2f} "
                     f"mm wide, {b.butt_crown_m * 1000:.2f} mm crown; leg +-{b.leg_variation:.0%}, crown +-{b.crown_variation:.0%}, meander "
                     f"{b.meander_m * 1000:.2f} mm, ripples {b.ripple_pitch_m * 1000:.2f} mm pitch, craters over "
                     f"{b.crater_m * 1000:.0f} mm at open ends.")
    else:
        lines.append(f"- The bead is the given mesh `{SOURCE_DIR}/{Path(request.bead).name}`, placed with the part.")
    lines += ["- `seam.csv` is the bead's crown line every 0.5 mm in the workpiece frame (`touches_table` marks "
              "stretches facing down or lying on the table); `seam_prior.json` is the given joint line.",
              "", "## Frames",
              "Workpiece frame: origin on the table top at the centre of the part's footprint, z up. The table "
              "top is at z = 0.75 m in the world; the robot hangs from the overhead frame (`scene.xml`, from the "
              f"cell template); {summary.home}.", ""]
    if summary.checks:
        lines += ["## Checks", "", "| check | result | passed |", "|---|---|---|"]
        for key, check in summary.checks.items():
            lines.append(f"| {key} | {check['value']} | {'yes' if check['passed'] else 'NO'} |")
        lines.append("")
    lines += ["## Times", ", ".join(f"{k} {v:.1f} s" for k, v in summary.seconds.items()), "",
              "## Regenerating",
              f"`{request.remake or 'cell scene new'}` writes the same files into another folder; "
              f"`{SOURCE_DIR}/` holds the files this scene was made from.", ""]
    return "\n".join(lines)
