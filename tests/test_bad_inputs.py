"""Bad input to every command: exit code 2, one message naming the culprit, no traceback, and the
user's files as they were. Each case builds its input in a fresh folder (names in capitals are
paths under it) and runs in a second or two."""

from __future__ import annotations

import hashlib
import importlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
SCENE = REPO / "scenes" / "tube_butt_joint"


def _images(folder: Path, n: int, size=(64, 48)) -> None:
    import cv2

    (folder / "images").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    for i in range(n):
        cv2.imwrite(str(folder / "images" / f"view_{i:03d}.png"), rng.integers(0, 255, (size[1], size[0], 3), np.uint8))


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def _seam_run(folder: Path, doc: object) -> None:
    _write(folder / "RUN" / "seam.json", doc if isinstance(doc, str) else json.dumps(doc))


SETUPS = {
    "empty": lambda root: None,
    "no_images": lambda root: (root / "CAPTURE").mkdir(),
    "two_images": lambda root: (_images(root / "CAPTURE", 2), _write(root / "CAPTURE" / "markers.json", "{}")),
    "four_images": lambda root: _images(root / "CAPTURE", 4, (320, 240)),
    "bad_cameras": lambda root: (_images(root / "CAPTURE", 4, (320, 240)),
                                 _write(root / "CAPTURE" / "cameras.json", "{not json")),
    "bad_poses": lambda root: (_images(root / "CAPTURE", 4, (320, 240)),
                               _write(root / "CAPTURE" / "poses.json", '{"poses": {"view_000.png": 3}}')),
    "bad_markers": lambda root: (_images(root / "CAPTURE", 4, (320, 240)),
                                 _write(root / "CAPTURE" / "markers.json", '{"family": "tag36h11"}')),
    "bad_weights": lambda root: (_images(root / "CAPTURE", 1, (320, 240)), _write(root / "W.safetensors", "junk")),
    "run_no_masks": lambda root: (root / "RUN" / "reconstruction").mkdir(parents=True),
    "seam_not_json": lambda root: _seam_run(root, "{"),
    "seam_no_seams_key": lambda root: _seam_run(root, {"frame": "marker"}),
    "seam_empty": lambda root: _seam_run(root, {"seams": []}),
    "seam_line": lambda root: _seam_run(root, {"seams": [{"closed": False, "points_m": [[0, 0, 0.02], [0.05, 0, 0.02]]}]}),
    "seam_strings": lambda root: _seam_run(root, {"seams": [{"closed": False, "points_m": "abc"}]}),
    "scan_path_not_json": lambda root: _write(root / "RUN" / "scan_path.json", "[1, 2"),
    "grid_bad": lambda root: _write(root / "GRID.toml", 'preset = "ci"\n[axes]\nn_views = "many"\n'),
    "grid_json_bad": lambda root: _write(root / "GRID.json", '{"preset": "ci", "axes": {"seed": [0]}, "extra": 1}'),
    "user_folder": lambda root: _write(root / "OUT" / "notes.txt", "mine\n"),
    "seam_csv_columns": lambda root: (_write(root / "SEAM.csv", "a,b\n1,2\n"), _part(root)),
    "seam_csv_text": lambda root: (_write(root / "SEAM.csv", "seam_id,x,y,z\n0,a,b,c\n"), _part(root)),
    "seam_csv_one_point": lambda root: (_write(root / "SEAM.csv", "seam_id,x,y,z\n0,0,0,10\n"), _part(root)),
    "part_not_mesh": lambda root: (_write(root / "PART.stl", "solid nothing\n"),
                                   _write(root / "SEAM.csv", "seam_id,x,y,z\n0,0,0,1\n0,1,0,1\n")),
    "seam_nan": lambda root: _seam_run(root, {"seams": [{"closed": False, "points_m": [[0, 0, 0.02], [float("nan"), 0, 0.02],
                                                                              [0.05, 0, 0.02]]}]}),
    "seam_one_point": lambda root: _seam_run(root, {"seams": [{"closed": False, "points_m": [[0, 0, 0.02]]}]}),
    "seam_closed_text": lambda root: _seam_run(root, {"seams": [{"closed": "yes", "points_m": [[0, 0, 0.02],
                                                                                            [0.05, 0, 0.02]]}]}),
    "seam_repeated": lambda root: _seam_run(root, {"seams": [{"closed": False, "points_m": [[0, 0, 0.02]] * 5}]}),
    "seam_mm": lambda root: _seam_run(root, {"seams": [{"closed": False, "points_m": [[0, 0, 20], [50, 0, 20],
                                                                                      [100, 0, 20]]}]}),
    "poses_nan": lambda root: (_images(root / "CAPTURE", 4, (320, 240)), _markers(root), _poses(root, np.nan)),
    "poses_skewed": lambda root: (_images(root / "CAPTURE", 4, (320, 240)), _markers(root), _poses(root, 1.5)),
    "cameras_negative_focal": lambda root: (_images(root / "CAPTURE", 4, (320, 240)), _markers(root), _write(
        root / "CAPTURE" / "cameras.json", json.dumps({"camera": {"model": "OPENCV", "width": 320, "height": 240,
                                                                  "fx": -300, "fy": 300, "cx": 159.5, "cy": 119.5,
                                                                  "distortion": [0, 0, 0, 0, 0]}}))),
    "empty_image": lambda root: (_images(root / "CAPTURE", 3, (320, 240)), _markers(root),
                                 _write(root / "CAPTURE" / "images" / "x.jpg", "")),
    "grid_negative_seed": lambda root: _write(root / "GRID.toml", 'preset = "ci"\n[axes]\nseed = [0, -1]\n'),
    "grid_missing_scene": lambda root: _write(root / "GRID.toml", 'preset = "ci"\n[axes]\nscene = ["NOSCENE"]\n'),
    "scene_outside_file": lambda root: _scene_copy(root, lambda xml: xml.replace('file="', 'file="../../../../elsewhere/', 1)),
    "scene_robot_outside": lambda root: _scene_copy(root, lambda xml: xml, robot="../../../etc"),
    "run_without_recording": lambda root: (root / "RUN").mkdir(),
    "checkpoint_wrong_shape": lambda root: (_images(root / "CAPTURE", 1, (320, 240)), _wrong_checkpoint(root)),
}


def _markers(root: Path) -> None:
    _write(root / "CAPTURE" / "markers.json", (SCENE / "markers.json").read_text())


def _poses(root: Path, bad: float) -> None:
    """poses.json with one pose broken: a NaN in it, or its rotation scaled (not orthonormal)."""
    T = np.eye(4)
    T[2, 3] = 0.4
    poses = {f"view_{i:03d}.png": {"T_world_cam": T.tolist()} for i in range(4)}
    broken = T.copy()
    if np.isnan(bad):
        broken[0, 3] = np.nan
    else:
        broken[:3, :3] *= bad
    poses["view_002.png"]["T_world_cam"] = broken.tolist()
    _write(root / "CAPTURE" / "poses.json", json.dumps({"frame": "world", "poses": poses}))


def _scene_copy(root: Path, edit, robot: str | None = None) -> None:
    import shutil

    shutil.copytree(SCENE, root / "SCENE")
    workpiece = root / "SCENE" / "workpiece.xml"
    workpiece.write_text(edit(workpiece.read_text()))
    if robot is not None:
        scene = root / "SCENE" / "scene.xml"
        scene.write_text(re.sub(r'(name="cell/robot" data=)"[^"]*"', rf'\1"{robot}"', scene.read_text()))


def _wrong_checkpoint(root: Path) -> None:
    from safetensors.numpy import load_file, save_file

    tensors = load_file(str(REPO / "weldmap" / "weights" / "segformer_b0_weld.safetensors"))
    name = sorted(tensors)[0]
    tensors[name] = np.zeros((3, 5), tensors[name].dtype)
    save_file(tensors, str(root / "W.safetensors"))


def _part(root: Path) -> None:
    import trimesh

    trimesh.creation.box((100.0, 50.0, 20.0)).export(root / "PART.stl")


CASES = [
    # (setup, command line, a pattern the message must hold)
    ("empty", "weldmap reconstruct CAPTURE --out RUN", r"CAPTURE"),
    ("no_images", "weldmap reconstruct CAPTURE --out RUN", r"not a capture folder"),
    ("two_images", "weldmap reconstruct CAPTURE --out RUN", r"2 image.*at least 3"),
    ("four_images", "weldmap reconstruct CAPTURE --out RUN", r"markers\.json does not exist"),
    ("four_images", "weldmap reconstruct CAPTURE --out RUN --markers NOWHERE.json", r"NOWHERE\.json"),
    ("bad_cameras", "weldmap reconstruct CAPTURE --out RUN", r"cameras\.json"),
    ("bad_poses", "weldmap reconstruct CAPTURE --out RUN", r"poses\.json"),
    ("bad_markers", "weldmap reconstruct CAPTURE --out RUN", r"markers\.json"),
    ("four_images", "weldmap segment CAPTURE --out RUN --weights NOWHERE.safetensors", r"NOWHERE\.safetensors"),
    ("bad_weights", "weldmap segment CAPTURE --out RUN --weights W.safetensors", r"W\.safetensors"),
    ("four_images", "weldmap segment CAPTURE --out RUN --segmenter oracle", r"gt/masks"),
    ("empty", "weldmap segment CAPTURE --out RUN", r"CAPTURE"),
    ("run_no_masks", "weldmap localize RUN", r"cameras\.json does not exist"),
    ("empty", "weldmap localize RUN", r"RUN"),
    ("empty", "weldmap plan-scan RUN", r"seam\.json does not exist"),
    ("seam_not_json", "weldmap plan-scan RUN", r"not a seam map"),
    ("seam_no_seams_key", "weldmap plan-scan RUN", r"not a seam map"),
    ("seam_empty", "weldmap plan-scan RUN", r"no seams"),
    ("seam_strings", "weldmap plan-scan RUN", r"not a seam map"),
    ("seam_line", "weldmap plan-scan RUN --speed-m-s 0", r"speed_m_s = 0"),
    ("seam_line", "weldmap plan-scan RUN --standoff-m -0.1", r"standoff_m = -0\.1"),
    ("empty", "weldmap budget CAPTURE RUN", r"gt/"),
    ("empty", "weldmap train --data DATA --out OUT", r"DATA"),
    ("empty", "weldmap train --data DATA --out OUT --crop-hw 100 160", r"multiples of 32"),
    ("empty", "weldmap run CAPTURE --out RUN", r"CAPTURE"),
    ("empty", "cell capture --preset ci --scene NOSCENE --out OUT", r"NOSCENE"),
    ("user_folder", "cell capture --preset ci --n-views 2 --out OUT", r"not empty"),
    ("empty", "cell episode --preset ci --scene NOSCENE --out OUT", r"NOSCENE"),
    ("empty", "cell scan RUN", r"scan_path\.json"),
    ("scan_path_not_json", "cell scan RUN", r"scan_path\.json"),
    ("empty", "cell validate-scan RUN/scan_path.json", r"scan_path\.json"),
    ("empty", "cell export-urscript RUN/scan_path.json", r"scan_path\.json"),
    ("scan_path_not_json", "cell export-urscript RUN/scan_path.json", r"scan_path\.json"),
    ("empty", "cell sweep --grid GRID.toml --out OUT", r"GRID\.toml"),
    ("grid_bad", "cell sweep --grid GRID.toml --out OUT", r"n_views"),
    ("grid_json_bad", "cell sweep --grid GRID.json --out OUT", r"unknown key"),
    ("empty", "cell sweep-report OUT", r"cell sweep"),
    ("empty", "cell benchmark --parts 0 --out OUT", r"--parts"),
    ("empty", "cell benchmark --parts 2 --families plate_butt teapot --out OUT", r"teapot"),
    ("empty", "cell markers --out OUT --sheets 0", r"sheets"),
    ("empty", "cell markers --out OUT --spacing-mm -5", r"spacing"),
    ("user_folder", "cell markers --out OUT", r"OUT"),
    ("empty", "cell view NOWHERE", r"NOWHERE"),
    ("empty", "cell render --scene NOSCENE --out OUT", r"NOSCENE"),
    ("empty", "cell scene new --part NOPART.stl --seam SEAM.csv --out OUT", r"NOPART\.stl"),
    ("part_not_mesh", "cell scene new --part PART.stl --seam SEAM.csv --out OUT", r"PART\.stl"),
    ("seam_csv_columns", "cell scene new --part PART.stl --seam SEAM.csv --out OUT --no-checks", r"SEAM\.csv"),
    ("seam_csv_text", "cell scene new --part PART.stl --seam SEAM.csv --out OUT --no-checks", r"SEAM\.csv"),
    ("seam_csv_one_point", "cell scene new --part PART.stl --seam SEAM.csv --out OUT --no-checks", r"seam"),
    ("empty", "cell scene new --part PART.stl --seam SEAM.csv --out OUT --texels-per-mm 0", r"texels"),
    ("empty", "cell scene random --family teapot --seed 0 --out OUT", r"teapot"),
    ("seam_nan", "weldmap plan-scan RUN", r"seam\.json.*(NaN|finite)"),
    ("seam_one_point", "weldmap plan-scan RUN", r"seam\.json.*2 distinct points"),
    ("seam_repeated", "weldmap plan-scan RUN", r"seam\.json.*2 distinct points"),
    ("seam_mm", "weldmap plan-scan RUN", r"seam\.json.*(millimetres|metres)"),
    ("seam_line", "weldmap plan-scan RUN --line-length-m 0", r"line_length_m = 0"),
    ("seam_line", "weldmap plan-scan RUN --tilt-deg 120", r"tilt"),
    ("poses_nan", "weldmap reconstruct CAPTURE --out RUN", r"poses\.json.*view_002"),
    ("poses_skewed", "weldmap reconstruct CAPTURE --out RUN", r"poses\.json.*view_002.*(rigid|orthonormal)"),
    ("cameras_negative_focal", "weldmap reconstruct CAPTURE --out RUN", r"cameras\.json.*(fx|focal)"),
    ("empty_image", "weldmap segment CAPTURE --out RUN", r"x\.jpg"),
    ("empty_image", "weldmap reconstruct CAPTURE --out RUN", r"x\.jpg"),
    ("checkpoint_wrong_shape", "weldmap segment CAPTURE --out RUN --weights W.safetensors", r"W\.safetensors.*shape"),
    ("empty", "weldmap export-onnx NOWHERE.safetensors", r"NOWHERE\.safetensors"),
    ("bad_weights", "weldmap export-onnx W.safetensors", r"W\.safetensors"),
    ("empty", "weldmap train --data DATA --out OUT --epochs 0", r"epochs"),
    ("empty", "weldmap train --data DATA --out OUT --learning-rate -1", r"learning_rate|learning rate"),
    ("empty", "weldmap localize RUN --lifting sideways", r"sideways"),
    ("empty", "cell capture --preset ci --stereo-baseline-m -1 --out OUT", r"stereo"),
    ("empty", "cell capture --preset ci --n-views 100000 --out OUT", r"n_views|n-views"),
    ("empty", "cell capture --preset ci --n-views 0 --out OUT", r"n_views|n-views"),
    ("empty", "cell sweep --grid GRID.toml --out OUT --workers 0", r"workers"),
    ("grid_negative_seed", "cell sweep --grid GRID.toml --out OUT", r"seed"),
    ("grid_missing_scene", "cell sweep --grid GRID.toml --out OUT", r"NOSCENE"),
    ("scene_outside_file", "cell render --scene SCENE --out OUT", r"outside"),
    ("scene_robot_outside", "cell render --scene SCENE --out OUT", r"robot"),
    ("empty", "cell episode --preset ci --out OUT --segment.bakend torch", r"bakend"),
    ("empty", "cell episode --preset ci --out OUT --capture.strategy.n-views 0", r"n_views"),
    ("empty", "cell episode --preset ci --out OUT --reconstruct.mapping-threads 0", r"mapping_threads"),
    ("empty", "cell episode --config NOWHERE.json --out OUT", r"NOWHERE\.json"),
    ("run_without_recording", "cell view RUN", r"episode\.rrd"),
    ("empty", "cell scene random --family t_joint --seed -1 --out OUT", r"seed"),
    ("empty", "cell dataset --out OUT --n-train -1", r"n_train|n-train"),
    ("empty", "cell sweep-report OUT --target-rmse-mm -1", r"target|OUT"),
    ("seam_closed_text", "weldmap plan-scan RUN", r"seam\.json.*closed.*true or false"),
    ("seam_line", "cell export-urscript RUN", r"RUN is a folder.*holds none.*plan-scan"),
    ("empty", "weldmap localize RUN", r"RUN/reconstruction does not exist.*weldmap reconstruct"),
    ("empty", "cell render --scene scenes/nope --out OUT", r"scenes/nope does not exist.*--scene"),
]


def _digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("setup, line, pattern", CASES, ids=[f"{s}: {line}" for s, line, _ in CASES])
def test_bad_input_is_refused_with_a_message_naming_it(setup, line, pattern, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(REPO)  # the commands' default scene paths are relative to the repository
    SETUPS[setup](tmp_path)
    before = _digest(tmp_path)
    prog, *argv = line.split()
    argv = [str(tmp_path / a) if re.match(r"^[A-Z][A-Z_./a-z]*$", a) and a[0].isupper() and a != "NOWHERE"
            else a for a in argv]
    argv = [str(tmp_path / a) if a == "NOWHERE" else a for a in argv]
    try:
        code = importlib.import_module(f"{prog}.cli").main(argv)
    except SystemExit as exit_:  # the argument parser's own refusal (a value of the wrong type)
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and re.search(pattern, err), err
    assert {k: v for k, v in _digest(tmp_path).items() if k in before} == before  # the user's files unchanged
