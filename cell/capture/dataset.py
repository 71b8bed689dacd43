"""Synthetic weld-segmentation data: randomized renders of a scene with exact weld masks.

The samples are spread over the scenes (several workpiece shapes, so the model learns welds
and not one part): the given scene folders and, with ``family_parts``, random members of the
part families made into scenes for the purpose. Each sample draws the steel's and the bead's
tint and gloss, the lights (how many, where,
what colour, how bright), clutter on the table, the camera's distance, direction and roll
(aimed near a random point of the seam), and the lens and sensor of the realistic camera,
then renders RGB and the weld mask from segmentation. Like a capture, a sample is rendered
through the camera at twice the stored size (by default) and reduced by area, as the segment
stage reduces a 1920x1080 photo to the model's 960 px: a render at the stored size would alias
the bead's edges, which no photo the model segments has. Splits use disjoint seeds;
``test_unseen`` draws the camera distance and the light colour from ranges training never
sees. Written in weldmap's dataset layout
(``SPLIT/images/NAME.png``, or ``NAME.jpg`` as the camera wrote it when not supersampled, and
``SPLIT/masks/NAME.png`` with 0 / 255), plus ``dataset.json``.
"""

from __future__ import annotations

import json
import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import cv2
import mujoco
import numpy as np

from cell.errors import CellError
from cell.sensors.camera_model import (REALISTIC, apply_camera, encode, lens_warp, linear_light, required_padding_px,
                                       warp_nearest)
from cell.sim.camera_tool import CameraSpec
from cell.sim.paths import KNOWN_SCENES
from cell.sim.render import CellRenderer
from cell.sim.scene import Cell, load_cell
from cell.transforms import look_at, make_T
from weldmap.io.ground_truth import read_seam_csv
from weldmap.seg.model import resize_image, resize_mask

CLUTTER_PREFIX = "clutter_"
N_CLUTTER = 6


@dataclass(frozen=True)
class Randomization:
    """Ranges of one split's draws (uniform unless said otherwise)."""

    distance_m: tuple[float, float] = (0.25, 0.65)
    elevation_deg: tuple[float, float] = (15.0, 88.0)
    target_jitter_m: float = 0.08  # the look-at point wanders over the part by up to this
    roll_deg: float = 180.0  # camera roll about its axis, +-
    lights: tuple[int, int] = (1, 3)  # how many lights are on
    light_intensity: tuple[float, float] = (0.3, 1.1)
    light_colour_spread: float = 0.12  # per-channel deviation from white
    steel_tint: tuple[float, float] = (0.6, 1.25)
    steel_specular: tuple[float, float] = (0.2, 1.0)
    bead_tint: tuple[float, float] = (0.55, 1.3)
    bead_specular: tuple[float, float] = (0.3, 1.0)
    clutter: tuple[int, int] = (0, N_CLUTTER)


TRAIN = Randomization()
# never seen in training: farther cameras and strongly coloured light
UNSEEN = replace(TRAIN, distance_m=(0.7, 0.9), light_colour_spread=0.35)


SUPERSAMPLE = 2
"""Renders at twice the stored size: a 960x540 sample is a 1920x1080 photo (the capture camera's)
reduced as the segment stage reduces one."""


@dataclass(frozen=True)
class DatasetConfig:
    scenes: tuple[Path, ...] = KNOWN_SCENES
    """Scene folders rendered, beside the family parts'."""
    family_parts: int = 0
    """Random members of the part families made into scenes (``parts/`` in the dataset folder) and
    rendered beside ``scenes``: part j is of the j-th of ``families``, cycling, with seed j (every
    seed below EVALUATION_SEEDS_FROM, so no benchmark part is ever trained on)."""
    families: tuple[str, ...] = ()
    """The families the parts are drawn from (default: all); leave one out to measure on a family
    training never saw."""
    part_texels_per_mm: float = 2.0
    """Texture density of the family parts' scenes."""
    width_px: int = 960
    height_px: int = 540
    supersample: int = SUPERSAMPLE
    """Render at this many times width_px x height_px through the camera, then reduce by area
    (the mask by bead coverage); 1 stores the render as the camera encoded it."""
    n_train: int = 400
    n_val: int = 40
    n_test: int = 60
    n_test_unseen: int = 40
    seed: int = 0

    def __post_init__(self) -> None:
        from cell.authoring.families import EVALUATION_SEEDS_FROM, check_family_names

        if not 0 <= self.family_parts <= EVALUATION_SEEDS_FROM:
            raise CellError(f"family_parts must lie between 0 and {EVALUATION_SEEDS_FROM} (the seeds below the "
                            f"evaluation range), got {self.family_parts}")
        check_family_names(self.families)
        if not self.scenes and not self.family_parts:
            raise CellError("a dataset needs scenes to render: give scene folders or family_parts")
        if self.part_texels_per_mm <= 0:
            raise CellError(f"part_texels_per_mm must be positive, got {self.part_texels_per_mm}")
        negative = {k: getattr(self, k) for k in ("n_train", "n_val", "n_test", "n_test_unseen") if getattr(self, k) < 0}
        if negative:
            raise CellError("sample counts cannot be negative: " + ", ".join(f"{k} = {v}" for k, v in negative.items()))
        if min(self.width_px, self.height_px) < 32 or self.supersample < 1:
            raise CellError(f"samples of {self.width_px}x{self.height_px} px at supersample {self.supersample}: give "
                            "at least 32 px a side and a supersample of 1 or more")

    def family_members(self) -> list[tuple[str, int]]:
        """(family, seed) of every family part."""
        from cell.authoring.families import FAMILIES

        families = self.families or tuple(FAMILIES)
        return [(families[j % len(families)], j) for j in range(self.family_parts)]


def _add_clutter(spec: mujoco.MjSpec) -> None:
    """Mocap bodies with one box each, moved, sized and coloured per sample (hidden below the floor when unused)."""
    for k in range(N_CLUTTER):
        body = spec.worldbody.add_body(name=f"{CLUTTER_PREFIX}{k}", mocap=True, pos=[0, 0, -1])
        body.add_geom(name=f"{CLUTTER_PREFIX}{k}_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02],
                      contype=0, conaffinity=0, rgba=[0.5, 0.5, 0.5, 1])


class SampleRenderer:
    """Draws randomized scene states and renders them through the realistic camera."""

    def __init__(self, scene: Path, width_px: int, height_px: int, supersample: int = SUPERSAMPLE):
        if supersample < 1:
            raise CellError(f"supersample is {supersample}: render at least at the stored size (1)")
        self.size_px = (width_px, height_px)
        self.supersample = supersample
        nominal = CameraSpec(width_px * supersample, height_px * supersample)
        self.lens = REALISTIC.lens(nominal.intrinsics())
        self.pad = required_padding_px(self.lens)
        self.cell: Cell = load_cell(scene, nominal.padded(self.pad), edit=_add_clutter)
        truth = read_seam_csv(Path(scene) / "seam.csv")
        self.seam_wp = truth.points_m[~truth.hidden]
        self.data = self.cell.make_parked_data()
        self.renderer = CellRenderer(self.cell)
        model = self.cell.model
        # the arm and its camera are not in their own pictures: free cameras would fly into them
        for g in range(model.ngeom):
            if model.body(model.geom_bodyid[g]).name.startswith((self.cell.robot_prefix, "camera_tool/")):
                model.geom_rgba[g, 3] = 0.0
        self._defaults = {name: getattr(model, name).copy() for name in
                          ("mat_rgba", "mat_specular", "light_diffuse", "light_specular", "light_dir", "light_pos",
                           "light_active")}
        names = [model.material(i).name for i in range(model.nmat)]
        self._bead_mats = [i for i, n in enumerate(names) if n.split("/")[-1].startswith("weld")]
        # the part's own materials: the generated parts' tubes and plates, an imported part's "part"
        self._steel_mats = [i for i, n in enumerate(names) if n.split("/")[-1].startswith(("tube", "plate", "part"))]
        self._clutter = [model.body(f"{CLUTTER_PREFIX}{k}").mocapid[0] for k in range(N_CLUTTER)]
        self._clutter_geoms = [model.geom(f"{CLUTTER_PREFIX}{k}_geom").id for k in range(N_CLUTTER)]
        lo, hi = self.cell.part_bounds_workpiece(self.data)
        self.part_half_extent_m = np.maximum(np.abs(lo), np.abs(hi))[:2]  # (x, y), marker sheets excluded

    def close(self) -> None:
        self.renderer.close()

    def _randomize(self, r: Randomization, rng: np.random.Generator) -> np.ndarray:
        """Set materials, lights and clutter; returns the camera pose T_world_cam."""
        model, data = self.cell.model, self.data
        for name, value in self._defaults.items():
            getattr(model, name)[:] = value
        for mats, tint, spec in ((self._steel_mats, r.steel_tint, r.steel_specular),
                                 (self._bead_mats, r.bead_tint, r.bead_specular)):
            for m in mats:
                model.mat_rgba[m, :3] = np.clip(rng.uniform(*tint) * rng.uniform(0.9, 1.1, 3), 0, 1)
                model.mat_specular[m] = rng.uniform(*spec)
        n_on = int(rng.integers(r.lights[0], min(r.lights[1], model.nlight) + 1))
        on = rng.permutation(model.nlight)[:n_on]
        model.light_active[:] = 0
        for i in on:
            model.light_active[i] = 1
            direction = np.array([rng.normal(0, 0.6), rng.normal(0, 0.6), -1.0])
            model.light_dir[i] = direction / np.linalg.norm(direction)
            colour = np.clip(1.0 + rng.normal(0, r.light_colour_spread, 3), 0.2, 1.5)
            model.light_diffuse[i] = np.clip(rng.uniform(*r.light_intensity) * colour, 0, 1.5)
            model.light_specular[i] = model.light_diffuse[i] * rng.uniform(0.3, 0.9)
        T_world_wp = self.cell.T_world_workpiece(data)
        n_clutter = int(rng.integers(r.clutter[0], r.clutter[1] + 1))
        for k, (mocap, geom) in enumerate(zip(self._clutter, self._clutter_geoms)):
            if k >= n_clutter:
                data.mocap_pos[mocap] = [0, 0, -1]
                continue
            size = rng.uniform([0.01, 0.01, 0.005], [0.06, 0.04, 0.04])
            model.geom_size[geom] = size
            model.geom_rgba[geom, :3] = rng.uniform(0.05, 0.9, 3)
            # on the table, beside the part or past its ends
            hx, hy = self.part_half_extent_m + 0.02
            x = rng.uniform(-0.5, 0.5)
            y = rng.choice([-1, 1]) * rng.uniform(hy, max(hy + 0.05, 0.35)) if abs(x) < hx else rng.uniform(-0.35, 0.35)
            data.mocap_pos[mocap] = T_world_wp[:3, :3] @ np.array([x, y, size[2]]) + T_world_wp[:3, 3]
            quat = np.zeros(4)
            mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 0.0, 1.0]), rng.uniform(0, np.pi))
            data.mocap_quat[mocap] = quat
        mujoco.mj_forward(model, data)
        # camera: a direction above the table, a target near the seam, a random roll
        az = rng.uniform(0, 2 * np.pi)
        el = np.deg2rad(rng.uniform(*r.elevation_deg))
        target_wp = self.seam_wp[rng.integers(len(self.seam_wp))] + rng.uniform(-1, 1, 3) * r.target_jitter_m * \
            np.array([1.0, 0.5, 0.25])
        eye_wp = target_wp + rng.uniform(*r.distance_m) * np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el),
                                                                     np.sin(el)])
        target, eye = (T_world_wp[:3, :3] @ p + T_world_wp[:3, 3] for p in (target_wp, eye_wp))
        T = look_at(eye, target, up_hint=T_world_wp[:3, 2])
        roll = np.deg2rad(rng.uniform(-r.roll_deg, r.roll_deg))
        c, s = np.cos(roll), np.sin(roll)
        return T @ make_T(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), np.zeros(3))

    def unweld(self) -> None:
        """Render the part as it was before welding from now on: the bead is not drawn and the steel
        loses its material, whose texture holds the heat tint beside the bead (plain grey instead)."""
        model = self.cell.model
        bead = self.cell.weld_geom_ids()
        model.geom_matid[bead] = -1  # a material's colour would override the geom's
        model.geom_rgba[bead, 3] = 0.0
        steel = np.isin(model.geom_matid, self._steel_mats)
        model.geom_matid[steel] = -1
        model.geom_rgba[steel] = [0.55, 0.56, 0.58, 1.0]

    def sample(self, r: Randomization, rng: np.random.Generator) -> tuple[bytes, np.ndarray]:
        """One randomized view: image file bytes (the realistic camera's JPEG, or, when supersampled,
        that JPEG reduced to the stored size as a PNG: see image_suffix), and its weld mask (H, W) bool."""
        T_world_cam = self._randomize(r, rng)
        frame = self.renderer.render(self.data, T_world_cam=T_world_cam)
        # each sample gets its own lens and sensor draw around the realistic camera
        k1 = rng.uniform(-0.08, 0.0)
        model = replace(REALISTIC, distortion=(k1, rng.uniform(0, 0.03), 0.0, 0.0, 0.0),
                        defocus_sigma_px=float(rng.choice([0.0, rng.uniform(0.3, 1.2)])),
                        exposure_jitter=0.15, white_balance_jitter=0.06, jpeg_quality=int(rng.integers(75, 96)))
        warp = lens_warp(model.lens(self.lens), self.pad)
        rgb = apply_camera(model, linear_light(frame.rgb), warp, rng)
        mask = warp_nearest(frame.weld_mask.astype(np.uint8), warp).astype(bool)
        payload, _ = encode(model, rgb)
        if self.supersample == 1:
            return payload, mask
        photo = cv2.imdecode(np.frombuffer(payload, np.uint8), cv2.IMREAD_COLOR)
        ok, png = cv2.imencode(".png", resize_image(photo, *self.size_px))
        if not ok:
            raise CellError("OpenCV could not encode a reduced sample as PNG")
        return png.tobytes(), resize_mask(mask, *self.size_px)


def image_suffix(supersample: int) -> str:
    """A sample's image file type: the camera's JPEG as it is, or a lossless PNG of its reduction
    (a second JPEG pass would add artefacts no photo has)."""
    return ".jpg" if supersample == 1 else ".png"


_SPLITS = {"train": (TRAIN, 0), "val": (TRAIN, 1), "test": (TRAIN, 2), "test_unseen": (UNSEEN, 3)}
"""Each split's ranges and random stream."""
PARTS_DIR = "parts"  # in the dataset folder: the family parts' scenes


def make_part_scene(family: str, seed: int, out: Path, texels_per_mm: float) -> Path:
    """The family member's scene for rendering only: no checks, its convex hull for collisions."""
    from cell.authoring.scene_new import SceneRequest
    from cell.authoring.scene_random import generate_random_scene

    if not (out / "scene.xml").is_file():
        generate_random_scene(family, seed, out, SceneRequest(part=Path(), seam=Path(), out=out, checks=False,
                                                              collision_pieces=1,
                                                              part_texels_per_m=texels_per_mm * 1000.0))
    return out


def _scene_samples(sizes: dict[str, int], n_scenes: int, k: int) -> dict[str, range]:
    """The sample indices of every split that scene k renders: every n_scenes-th from k."""
    return {split: range(k, n, n_scenes) for split, n in sizes.items()}


def _write_scene_samples(config: DatasetConfig, out: Path, scene: Path | tuple[str, int],
                         samples: dict[str, range]) -> int:
    """Render and write the samples of one scene that are not on disk yet (a family part's scene
    is made first when it is not there); returns how many samples the scene holds."""
    if isinstance(scene, tuple):
        family, seed = scene
        scene = make_part_scene(family, seed, out / PARTS_DIR / f"{family}_{seed}", config.part_texels_per_mm)
    todo = []
    for split, indices in samples.items():
        for i in indices:
            name = f"{split}_{i:05d}"
            image_path = out / split / "images" / f"{name}{image_suffix(config.supersample)}"
            mask_path = out / split / "masks" / f"{name}.png"
            if not (image_path.is_file() and mask_path.is_file()):
                todo.append((split, i, image_path, mask_path))
    if todo:
        renderer = SampleRenderer(scene, config.width_px, config.height_px, config.supersample)
        try:
            for split, i, image_path, mask_path in todo:
                ranges, stream = _SPLITS[split]
                # disjoint streams: (seed, split, index) never repeats across splits, and a sample is the
                # same whichever process renders it
                payload, mask = renderer.sample(ranges, np.random.default_rng([config.seed, stream, i]))
                image_path.write_bytes(payload)
                cv2.imwrite(str(mask_path), mask.astype(np.uint8) * 255)
        finally:
            renderer.close()
    return sum(len(indices) for indices in samples.values())


def generate_dataset(config: DatasetConfig, out: Path, progress: Callable[[str, int, int], None] | None = None,
                     workers: int = 1) -> dict:
    """Write every split; samples already on disk are kept (re-running completes a dataset).
    Sample i of a split is rendered from scene i modulo the number of scenes (the given scenes,
    then the family parts'). workers > 1 renders in that many processes (one scene per task, each
    with its own renderer and GL context); the samples are the same as with one."""
    if workers < 1:
        raise CellError(f"workers is {workers}: render in at least one process")
    progress = progress or (lambda stage, done, total: None)
    out = Path(out)
    sizes = {"train": config.n_train, "val": config.n_val, "test": config.n_test, "test_unseen": config.n_test_unseen}
    for split in sizes:
        (out / split / "images").mkdir(parents=True, exist_ok=True)
        (out / split / "masks").mkdir(parents=True, exist_ok=True)
    (out / PARTS_DIR).mkdir(exist_ok=True)
    scenes: list[Path | tuple[str, int]] = [*config.scenes, *config.family_members()]
    tasks = [(scene, _scene_samples(sizes, len(scenes), k)) for k, scene in enumerate(scenes)]
    total, done = sum(sizes.values()), 0
    if workers == 1:
        for scene, samples in tasks:
            done += _write_scene_samples(config, out, scene, samples)
            progress("samples", done, total)
    else:
        # spawned, not forked: a GL context does not survive a fork
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(_write_scene_samples, config, out, scene, samples) for scene, samples in tasks]
            for future in as_completed(futures):
                done += future.result()  # a worker's error is raised here
                progress("samples", done, total)
    card = {"config": json.loads(json.dumps(asdict(config), default=str)), "counts": sizes,
            "family_parts": [f"{family}_{seed}" for family, seed in config.family_members()],
            "randomization": {"train_val_test": asdict(TRAIN), "test_unseen": asdict(UNSEEN)},
            "layout": f"SPLIT/images/NAME{image_suffix(config.supersample)} and SPLIT/masks/NAME.png "
                      "(0 background, 255 weld)"}
    (out / "dataset.json").write_text(json.dumps(card, indent=1) + "\n")
    return card
