"""`cell scene new`: a user's part mesh and seam CSV become a scene that passes its checks."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
import trimesh

from cell.authoring.bead import BeadSpec, bead_mesh, build_bead
from cell.authoring.families import FAMILIES, random_part
from cell.authoring.joint_sections import read_joint, resample_seam
from cell.authoring.part_import import distance_to_surface_m
from cell.authoring.scene_new import SceneRequest, generate_scene
from cell.authoring.scene_random import generate_random_scene
from cell.cli import main
from weldmap.io.ground_truth import read_seam_csv
from weldmap.io.seam_prior import SeamPrior

from .parts import BASE_MM, PIPE_MM, PLATE_MM, WEB_MM, pipe_on_plate_mm, t_joint_mm, write_part

LOW_TEXELS_PER_M = 800.0  # bookkeeping tests: textures at a fifth of the density cost a twentieth


@pytest.fixture(scope="module")
def t_joint_scene(tmp_path_factory) -> Path:
    """The T-joint through the command line, in millimetres, with every check."""
    folder = tmp_path_factory.mktemp("user")
    part, seam = write_part(folder, "t_joint", *t_joint_mm())
    out = folder / "t_joint_scene"
    assert main(["scene", "new", "--part", str(part), "--seam", str(seam), "--out", str(out), "--units", "mm",
                 "--texels-per-mm", "2", "--seed", "3"]) == 0
    return out


def test_t_joint_scene_passes_every_check(t_joint_scene):
    readme = (t_joint_scene / "README.md").read_text()
    table = readme.split("## Checks")[1].split("##")[0]
    rows = [line for line in table.splitlines() if line.startswith("| ") and not line.startswith("| check")]
    assert len(rows) == 6
    assert all(row.rstrip().endswith("| yes |") for row in rows), table
    for name in ("scene.xml", "workpiece.xml", "seam.csv", "markers.json", "seam_prior.json"):
        assert (t_joint_scene / name).is_file()


def test_fillet_crown_stands_on_the_corner_bisector(t_joint_scene):
    # placed on the table as drawn and centred: the corner is at y = web/2, z = base thickness
    truth = read_seam_csv(t_joint_scene / "seam.csv")
    dy = truth.points_m[:, 1] * 1000 - WEB_MM[1] / 2
    dz = truth.points_m[:, 2] * 1000 - BASE_MM[2]
    leg, convexity = BeadSpec().fillet_leg_m * 1000, BeadSpec().fillet_convexity_m * 1000
    nominal = leg / 2 * np.sqrt(2) + convexity  # chord midpoint, then the convexity, along the bisector
    along = (dy + dz) / np.sqrt(2)
    full = np.abs(truth.points_m[:, 0] * 1000) < 70  # away from the craters
    assert np.all(np.abs(along[full] - nominal) < 0.15 * nominal)
    assert np.all(np.abs(dy - dz)[full] / np.sqrt(2) < 0.6)  # meander and leg variation only
    spacing = np.linalg.norm(np.diff(truth.points_m, axis=0), axis=1)
    assert spacing.max() <= 0.001


def test_flush_faces_get_a_butt_bead_with_its_crown():
    plate = trimesh.creation.box((0.2, 0.1, 0.01))
    plate.apply_translation((0, 0, 0.005))
    y = np.linspace(-0.04, 0.04, 9)
    seam = resample_seam(np.column_stack([np.zeros_like(y), y, np.full_like(y, 0.01)]), 0.0005, closed=False)
    spec = BeadSpec()
    joint = read_joint(plate, seam, spec.butt_half_width_m)
    assert np.allclose(np.rad2deg(joint.opening_rad), 180.0, atol=1.0)
    bead = build_bead(seam, joint, spec, np.random.default_rng(0))
    middle = np.abs(seam.points_m[:, 1]) < 0.03
    crown_mm = (bead.crown_m[middle, 2] - 0.01) * 1000
    assert np.all(np.abs(crown_mm - spec.butt_crown_m * 1000) <= spec.butt_crown_m * 1000 * spec.crown_variation + 0.12)
    width_mm = bead.width_m[middle] * 1000
    assert np.all(np.abs(width_mm - 2 * spec.butt_half_width_m * 1000) < 2 * spec.butt_half_width_m * 1000 * 0.15)


def test_circular_fillet_is_one_closed_bead_around_the_pipe():
    part, seam_mm = pipe_on_plate_mm()
    part.apply_scale(0.001)
    seam = resample_seam(seam_mm / 1000, 0.0005, closed=True)
    joint = read_joint(part, seam, BeadSpec().fillet_leg_m)
    assert np.allclose(np.rad2deg(joint.opening_rad), 90.0, atol=3.0)
    bead = build_bead(seam, joint, BeadSpec(), np.random.default_rng(1))
    mesh = bead_mesh(bead)
    assert mesh.volume_m3() > 0
    # every crown point stands out of the pipe and above the plate by about the same amount
    radius_mm = np.linalg.norm(bead.crown_m[:, :2], axis=1) * 1000 - PIPE_MM[0]
    height_mm = bead.crown_m[:, 2] * 1000 - PLATE_MM[2]
    assert np.all((radius_mm > 2.5) & (radius_mm < 5.0)) and np.all((height_mm > 2.5) & (height_mm < 5.0))
    assert np.linalg.norm(bead.crown_m[0] - bead.crown_m[-1]) < 0.001


def _tree_digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != "README.md"}


def test_same_seed_gives_the_same_bytes(t_joint_scene, tmp_path):
    # the same request as the fixture's, into a folder of the same name elsewhere
    user = t_joint_scene.parent
    again = tmp_path / t_joint_scene.name
    generate_scene(SceneRequest(part=user / "t_joint.stl", seam=user / "t_joint_seam.csv", out=again, seed=3,
                                part_texels_per_m=2000.0, checks=False))
    assert _tree_digest(again) == _tree_digest(t_joint_scene)


def test_shop_marks_change_the_parts_colours_and_nothing_else(t_joint_scene, tmp_path):
    user = t_joint_scene.parent
    marked = tmp_path / t_joint_scene.name
    summary = generate_scene(SceneRequest(part=user / "t_joint.stl", seam=user / "t_joint_seam.csv", out=marked,
                                          seed=3, part_texels_per_m=2000.0, checks=False, shop_marks=3))
    assert len(summary.shop_marks) == 3 and "Shop marks painted on the part" in (marked / "README.md").read_text()
    plain, with_marks = _tree_digest(t_joint_scene), _tree_digest(marked)
    assert plain.keys() == with_marks.keys()
    changed = [name for name in plain if plain[name] != with_marks[name]]
    assert len(changed) == 1 and Path(changed[0]).suffix == ".png" and "part" in Path(changed[0]).name, changed


def test_a_weld_the_drawing_does_not_ask_for_is_made_and_left_out_of_the_truth(tmp_path):
    # both feet of the web welded; the drawing asks for the +y one alone
    from cell.authoring.part_import import write_user_seam

    part, seam = t_joint_mm()
    part_path = tmp_path / "t_joint.stl"
    part.export(part_path)
    write_user_seam((seam, seam * [1.0, -1.0, 1.0]), tmp_path / "t_joint_seams.csv")
    out = tmp_path / "scene"
    summary = generate_scene(SceneRequest(part=part_path, seam=tmp_path / "t_joint_seams.csv", out=out, seed=3,
                                          part_texels_per_m=1000.0, checks=False, collision_pieces=1,
                                          unasked_welds=1))
    assert [s.get("asked", True) for s in summary.seams] == [True, False]
    truth = read_seam_csv(out / "seam.csv")
    assert set(truth.seam_id) == {0} and (truth.points_m[:, 1] > 0).all()
    drawing = SeamPrior.from_json(out / "seam_prior.json")
    assert len(drawing.polylines_m) == 1 and (drawing.polylines_m[0][:, 1] > 0).all()
    assert "weld_bead_1" in (out / "workpiece.xml").read_text()  # the unasked bead is on the part
    assert "a weld the drawing does not ask for" in (out / "README.md").read_text()


@pytest.fixture(scope="module")
def user_files(tmp_path_factory) -> tuple[Path, Path, Path]:
    folder = tmp_path_factory.mktemp("bad")
    part, seam = write_part(folder, "t", *t_joint_mm())
    return folder, part, seam


def _refused(args: list[str], capsys, *words: str) -> None:
    assert main(["scene", "new", *args, "--texels-per-mm", "0.8", "--no-checks"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for word in words:
        assert word in err, err


def test_seam_off_the_part_is_refused_and_nothing_written(user_files, capsys):
    folder, part, _ = user_files
    part_mesh, seam = t_joint_mm()
    off = seam + np.array([0.0, 3.0, 3.0])  # 3 mm from both faces, in the air beside the corner
    _, off_seam = write_part(folder / "off", "t", part_mesh, off)
    out = folder / "scene_off"
    _refused(["--part", str(part), "--seam", str(off_seam), "--out", str(out)], capsys, "mm from the part", "units")
    assert not out.exists() and not any(p.name.endswith(".partial") for p in folder.iterdir())


@pytest.mark.parametrize("units, words", [("m", ("table", "--units")), ("in", ("table",))])
def test_units_that_make_the_part_too_large_are_refused(user_files, capsys, units, words):
    folder, part, seam = user_files
    _refused(["--part", str(part), "--seam", str(seam), "--out", str(folder / f"big_{units}"), "--units", units],
             capsys, *words)
    assert not (folder / f"big_{units}").exists()


def test_a_part_smaller_than_10_mm_is_refused(user_files, capsys):
    folder, _, _ = user_files
    part_mesh, seam = t_joint_mm()
    part_mesh.apply_scale(0.01)
    small, small_seam = write_part(folder / "small", "t", part_mesh, seam * 0.01)
    _refused(["--part", str(small), "--seam", str(small_seam), "--out", str(folder / "small_scene")], capsys,
             "smaller than 10 mm", "units")


def test_an_open_mesh_is_refused(user_files, capsys):
    folder, _, seam = user_files
    part_mesh, _ = t_joint_mm()
    open_mesh = part_mesh.copy()
    open_mesh.update_faces(np.arange(len(open_mesh.faces)) != 0)
    path = folder / "open.stl"
    open_mesh.export(path)
    _refused(["--part", str(path), "--seam", str(seam), "--out", str(folder / "open_scene")], capsys,
             "not a closed surface", str(path))


def test_an_existing_folder_is_never_written_into(user_files, capsys):
    folder, part, seam = user_files
    existing = folder / "existing"
    existing.mkdir()
    (existing / "mine.txt").write_text("user data")
    _refused(["--part", str(part), "--seam", str(seam), "--out", str(existing)], capsys, "already exists")
    assert [p.name for p in existing.iterdir()] == ["mine.txt"]


def test_a_part_in_the_robots_way_at_home_is_refused(user_files, capsys):
    folder, _, _ = user_files
    # a column up to the overhead frame: the hanging arm's home pose reaches into it
    column = trimesh.creation.box((120.0, 120.0, 700.0))
    column.apply_translation((0, 0, 350.0))
    seam = np.column_stack([np.linspace(-50, 50, 11), np.full(11, 60.0), np.full(11, 300.0)])
    part, seam_path = write_part(folder / "column", "column", column, seam)
    out = folder / "column_scene"
    assert main(["scene", "new", "--part", str(part), "--seam", str(seam_path), "--out", str(out),
                 "--texels-per-mm", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "collides with the robot" in err and "Traceback" not in err
    assert not out.exists()


# bookkeeping densities: the checks see the same geometry at a fraction of the texture cost
DRAFT = dict(part_texels_per_m=1000.0, bead_texels_per_m=4000.0, marker_texels_per_m=4000.0, table_texels_per_m=250.0)


# one member of every family, the seeds taken in turn (each check renders the scene: tens of
# seconds); the geometry of three members of each is checked below without rendering
@pytest.mark.parametrize("family, seed", [(family, k % 3) for k, family in enumerate(FAMILIES)])
def test_every_family_passes_the_scene_checks(family, seed, tmp_path):
    summary = generate_random_scene(family, seed, tmp_path / family,
                                    SceneRequest(part=Path(), seam=Path(), out=tmp_path / family, **DRAFT))
    failed = {name: check["value"] for name, check in summary.checks.items() if not check["passed"]}
    assert len(summary.checks) == 6 and not failed, failed
    assert (tmp_path / family / "source" / f"{family}_{seed}.stl").is_file()


@pytest.mark.parametrize("family", list(FAMILIES))
def test_family_seams_lie_on_joints_of_their_parts(family):
    for seed in range(3):
        part = random_part(family, seed)
        assert part.mesh.is_watertight and part.mesh.volume > 0
        lo, hi = part.mesh.bounds
        assert lo[2] == pytest.approx(0.0, abs=1e-6) and np.all(hi - lo > 0.005)
        for seam in part.seams_m:
            assert distance_to_surface_m(part.mesh, seam).max() < 1e-4
            closed = bool(np.linalg.norm(seam[0] - seam[-1]) < 0.01)
            joint = read_joint(part.mesh, resample_seam(seam, 0.0005, closed), part.bead.fillet_leg_m)
            opening = np.rad2deg(np.median(joint.opening_rad))
            assert 80.0 < opening < 280.0


def test_the_same_family_seed_gives_the_same_part_and_another_seed_another():
    a, b, c = random_part("set_on_branch", 4), random_part("set_on_branch", 4), random_part("set_on_branch", 5)
    assert np.array_equal(a.mesh.vertices, b.mesh.vertices) and a.parameters == b.parameters
    assert a.parameters != c.parameters


def test_a_given_bead_mesh_gives_its_own_crown_line(tmp_path):
    from cell.authoring.part_import import load_part
    from cell.authoring.scene_new import _bead_from_mesh

    part_mm, seam_mm = t_joint_mm()
    part = part_mm.copy()
    part.apply_scale(0.001)
    seam = resample_seam(seam_mm / 1000, 0.0005, closed=False)
    joint = read_joint(part, seam, BeadSpec().fillet_leg_m)
    bead = build_bead(seam, joint, BeadSpec(), np.random.default_rng(2))
    given = bead_mesh(bead)
    path = tmp_path / "bead.stl"
    trimesh.Trimesh(given.vertices_m * 1000, given.faces).export(path)  # the user's bead, in mm
    crown = _bead_from_mesh(load_part(path, "mm"), path, seam, joint.air_direction, BeadSpec().fillet_leg_m)
    # the ray along the bisector meets the bead face near the generated crown (ripples and meander aside)
    assert np.median(np.linalg.norm(crown - bead.crown_m, axis=1)) < 3e-4


def test_a_seam_drawn_a_little_off_the_corner_gives_the_bead_in_the_corner():
    part_mm, seam_mm = t_joint_mm()
    part = part_mm.copy()
    part.apply_scale(0.001)
    beads = []
    for offset_mm in ([0.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, -1.0, 0.5]):  # exact, in the air, in the web
        seam = resample_seam((seam_mm + offset_mm) / 1000, 0.0005, closed=False)
        joint = read_joint(part, seam, BeadSpec().fillet_leg_m)
        beads.append(build_bead(seam, joint, BeadSpec(), np.random.default_rng(4)))
    corner = np.array([WEB_MM[1] / 2, BASE_MM[2]]) / 1000  # (y, z) of the web's +y foot
    for bead in beads[1:]:
        # out of the corner along its bisector as the exact seam's bead; sideways within the meander
        # (which face the meander favours depends on how each cut's arms were labelled)
        dy, dz = (bead.crown_m[:, 1:] - corner).T
        dy0, dz0 = (beads[0].crown_m[:, 1:] - corner).T
        assert np.abs((dy + dz) - (dy0 + dz0)).max() / np.sqrt(2) < 5e-5
        assert np.abs(dy - dz).max() / np.sqrt(2) <= BeadSpec().meander_m * 1.01


def test_a_fillet_on_a_lap_joints_edge_ends_below_the_upper_plates_top():
    """The upper plate's edge of a lap joint is only as high as the plate is thick (5 mm here):
    an 8 mm leg would stand in the air over its top corner, and the face's direction read past
    that corner would lean onto the plate's top."""
    base = trimesh.creation.box((0.2, 0.12, 0.008))
    base.apply_translation((0, 0, 0.004))
    upper = trimesh.creation.box((0.2, 0.08, 0.005))
    upper.apply_translation((0, 0.03, 0.0105))
    part = trimesh.boolean.union([base, upper], engine="manifold")
    x = np.linspace(-0.08, 0.08, 9)
    seam = resample_seam(np.column_stack([x, np.full_like(x, -0.01), np.full_like(x, 0.008)]), 0.0005, closed=False)
    spec = BeadSpec(fillet_leg_m=0.008)
    joint = read_joint(part, seam, spec.fillet_leg_m)
    assert np.allclose(np.sort(np.stack([joint.extent_a_m, joint.extent_b_m], axis=1), axis=1)[:, 0], 0.005,
                       atol=2e-4)
    bead = build_bead(seam, joint, spec, np.random.default_rng(0))
    # the toe on the edge face: on the face (y = -10 mm), below the top (z = 13 mm)
    on_edge = np.argmax(bead.toes_m[:, :, 2].mean(axis=0))
    toes = bead.toes_m[:, on_edge]
    assert np.abs(toes[:, 1] + 0.01).max() < 2e-4 and toes[:, 2].max() < 0.013
    # the toe on the base plate: as far out as the leg asks (the meander and the variation aside)
    other = bead.toes_m[:, 1 - on_edge]
    middle = np.abs(seam.points_m[:, 0]) < 0.06
    assert np.median(-0.01 - other[middle, 1]) > 0.8 * spec.fillet_leg_m
