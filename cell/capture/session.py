"""A simulated photo session: plan views, reach them, order them, move, expose, write the capture folder.

Capture folder (DESIGN.md): ``images/``, ``cameras.json``, ``poses.json`` (what the robot
reports), ``markers.json`` (the printed tag layout, which the user knows), ``seam_prior.json``
(the drawing's weld lines, where the scene or the strategy has them), ``capture.json``
(what produced it), and ``gt/`` (true poses, depth, weld masks, seam, scene placement) kept
apart for evaluation.

``capture.json`` is the completion record: it is written last, and only when the session ended.
Until then (and after a failure or an interrupt) ``capture_incomplete.json`` says what was
captured and why it stopped; a capture into such a folder starts over, a finished capture is
never written into, and a folder holding anything else is refused.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import cv2
import mujoco
import numpy as np
import trimesh

from cell.capture.config import CaptureConfig
from cell.capture.joint_log import JOINT_LOG_PERIOD_S, JointStates, write_joint_states
from cell.capture.viewpoints import View, aim_point_wp, stand_ins
from cell.errors import CellError
from cell.motion.ik import IKOptions
from cell.motion.reachability import Reach, ReachChecker
from cell.motion.tour import order_views
from cell.motion.trajectory import JointLimits, JointTrajectory, check_limits, plan_motion
from cell.sensors.camera_model import (CAMERA_PRESETS, LensWarp, apply_camera, encode, lens_warp, linear_light,
                                       required_padding_px, srgb_uint8, warp_nearest)
from cell.sensors.hand_eye import HandEyeError
from cell.sim.camera_tool import CameraSpec
from cell.sim.render import CellRenderer, Frame, T_world_cam_of
from cell.sim.scene import Cell, load_cell
from weldmap.io.camera import write_cameras_json
from weldmap.io.ground_truth import PART_SURFACE_FILE
from weldmap.io.markers import MarkerLayout
from weldmap.io.seam_prior import SEAM_PRIOR_FILE
from weldmap.io.stage_record import write_record
from weldmap.sfm.dense import DEPTH_UNIT_M, write_depth_png
from weldmap.sfm.tags import detect_tags, detector_for

CAMERA_NAME = "camera"  # the one camera of a simulated capture, as keyed in cameras.json
COMPLETION_RECORD = "capture.json"
INCOMPLETE_RECORD = "capture_incomplete.json"


@dataclass(frozen=True)
class Shot:
    """One render and the state it shows. Sub-frames of a moving camera are averaged into one
    (``linear_rgb``); the middle sub-frame's state stands for the view's."""

    frame: Frame
    linear_rgb: np.ndarray  # (H, W, 3) float, linear light: sub-frames average here, not in sRGB
    q_rad: np.ndarray
    time_s: float
    T_world_cam: np.ndarray  # the true camera pose (OpenCV axes)
    camera_speed_m_s: float  # the optical centre's speed when the frame was taken


@dataclass
class ViewRecord:
    """What happened to one planned view."""

    name: str
    status: str = "planned"  # captured | unreachable | motion_failed | failed
    reason: str = ""
    image: str = ""
    q_rad: list[float] = field(default_factory=list)
    exposure_time_s: float = 0.0
    camera_speed_m_s: float = 0.0  # speed of the optical centre at mid-exposure
    tracking_error_rad: float = 0.0
    tags_seen: int = 0


@dataclass(frozen=True)
class Leg:
    """A move to a view: the trajectory and the view it ends at (index into the records)."""

    trajectory: JointTrajectory
    view: int


class CaptureSession:
    """Runs one capture into ``out``; every stage reports through ``progress(stage, done, total)``."""

    def __init__(self, config: CaptureConfig, out: Path,
                 progress: Callable[[str, int, int], None] | None = None):
        self.config, self.out = config, Path(out)
        self.progress = progress or (lambda stage, done, total: None)
        self.camera_model = CAMERA_PRESETS[config.camera]
        if config.noise_scale != 1.0 and not self.camera_model.is_ideal:
            self.camera_model = self.camera_model.with_noise_scale(config.noise_scale)
        nominal = CameraSpec(config.width_px, config.height_px, config.hfov_deg)
        self.lens = self.camera_model.lens(nominal.intrinsics())
        pad = required_padding_px(self.lens) if not self.camera_model.is_ideal else 0
        self.warp: LensWarp = lens_warp(self.lens, pad)
        # the renderer draws a pinhole image with the same focal length on a larger canvas
        self.cell: Cell = load_cell(config.scene, nominal.padded(pad))
        self.markers = MarkerLayout.from_json(Path(config.scene) / "markers.json")
        if not self.markers.tags:
            raise CellError(f"{Path(config.scene) / 'markers.json'} lists no tags: the pipeline needs AprilTags "
                            "for scale; add a marker sheet to the scene")
        self.rng = np.random.default_rng(config.seed)
        self.aim_wp_m: np.ndarray | None = None  # where the views look: set when they are planned
        self.limits = JointLimits.of(self.cell.robot, *self.cell.joint_limits())
        self.q_home = self.cell.make_data().qpos[self.cell.qpos_indices].copy()

    # -- planning -------------------------------------------------------------------------

    def plan_views(self) -> list[View]:
        data = self.cell.make_data()
        prior = self.config.strategy.prior(self.config.scene)
        self.aim_wp_m = aim_point_wp(prior, self.cell.part_bounds_workpiece(data))
        strategy = self.config.strategy.strategy(prior, self.aim_wp_m)
        views = strategy.views(self.cell.T_world_workpiece(data), self.rng)[: self.config.strategy.n_views]
        if not views:
            raise CellError("the strategy produced no views; raise n_views")
        return views

    def reach(self, views: list[View], records: list[ViewRecord]) -> dict[int, np.ndarray]:
        """Joint angles of every reachable view, by index; stereo partners, when asked for, are
        appended to ``views`` and ``records`` as they are planned."""
        # more seeds than for a single pose: a view is only usable through a branch that is
        # collision-free and joined to the safe pose by a clear path
        checker = ReachChecker(self.cell, margin_m=self.config.clearance_m, ik=IKOptions(random_seeds=30))
        # a stereo partner keeps the view's orientation exactly, so its roll is not free
        partner_ik = IKOptions(free_roll=False, random_seeds=8)
        baseline = self.config.strategy.stereo_baseline_m
        q_home = self.q_home
        q_ref = q_home
        reached: dict[int, np.ndarray] = {}
        n_planned = len(views)

        def check(T_world_cam: np.ndarray, ik: IKOptions | None = None) -> Reach:
            return checker.check(T_world_cam, q_ref, self.rng, q_safe=q_home,
                                 path_margin_m=self.config.motion_clearance_m, ik=ik,
                                 max_arm_in_view=self.config.max_arm_in_view)

        for i in range(n_planned):
            result = check(views[i].T_world_cam)
            for stand_in in [] if result.reachable else stand_ins(views[i]):
                tried = check(stand_in.T_world_cam)
                if tried.reachable:
                    records[i].name = stand_in.name
                    records[i].reason = f"stands in for {views[i].name}: {result.reason}"
                    views[i], result = stand_in, tried
                    break
            if result.reachable:
                reached[i] = result.q
                q_ref = result.q
                if baseline > 0:
                    # the partner: the same camera moved sideways along its image x axis, to the
                    # right or, where the robot cannot take that one, to the left (stereo takes either)
                    T_view = checker.kin.forward(result.q)
                    T_partner = T_view.copy()
                    T_partner[:3, 3] += baseline * T_view[:3, 0]
                    suffix, partner = "_pair", check(T_partner, partner_ik)
                    if not partner.reachable:
                        T_left = T_view.copy()
                        T_left[:3, 3] -= baseline * T_view[:3, 0]
                        left = check(T_left, partner_ik)
                        if left.reachable:
                            suffix, T_partner, partner = "_pair_left", T_left, left
                    views.append(View(views[i].name + suffix, T_partner))
                    records.append(ViewRecord(views[-1].name))
                    if partner.reachable:
                        reached[len(views) - 1] = partner.q
                    else:
                        records[-1].status, records[-1].reason = "unreachable", partner.reason
            else:
                records[i].status, records[i].reason = "unreachable", result.reason
            self.progress("reach", i + 1, n_planned)
        if not reached:
            reasons = sorted({r.reason.split(" (")[0] for r in records})
            raise CellError(f"none of the {len(views)} views is reachable ({'; '.join(reasons)}); change the "
                            "strategy's radius or elevations, or the robot's mount")
        self._checker = checker
        return reached

    def _motion_is_clear(self, traj: JointTrajectory) -> tuple[bool, str]:
        report = check_limits(traj, self.limits)
        if not report.within():
            return False, f"limits exceeded ({report})"
        # every 5th sample: 10 ms apart, under 3 mm of flange travel at full speed
        for q in traj.q[::5]:
            distance, pair = self._checker.clearance(q)
            if distance < self.config.motion_clearance_m:
                return False, f"collision along the move: {pair} at {distance * 1000:.1f} mm"
        return True, ""

    def plan_route(self, reached: dict[int, np.ndarray], records: list[ViewRecord]) -> list[Leg]:
        q_home = self.q_home
        indices = list(reached)
        order = [indices[k] for k in order_views(q_home, np.array([reached[i] for i in indices]),
                                                 self.limits.velocity)]
        fly = self.config.mode == "fly"
        legs: list[Leg] = []
        q_now, v_now = q_home, None
        for n, i in enumerate(order):
            v_goal = None
            if fly and n + 1 < len(order):
                # pass through the view heading for the next one, at a fraction of the speed limit
                ahead = reached[order[n + 1]] - reached[i]
                # the slowest joint at the full fraction of its limit, the others in proportion
                time_needed = np.max(np.abs(ahead) / self.limits.velocity)
                if time_needed > 0:
                    v_goal = self.config.fly_speed_fraction * ahead / time_needed
            traj = plan_motion(q_now, reached[i], self.limits, v_now, v_goal)
            ok, reason = self._motion_is_clear(traj)
            if not ok:
                # retry through home, the safe pose above the part, stopping there
                via = plan_motion(q_now, q_home, self.limits, v_now, None)
                onward = plan_motion(q_home, reached[i], self.limits, None, v_goal)
                ok_via, reason_via = self._motion_is_clear(via)
                ok_on, reason_on = self._motion_is_clear(onward)
                if ok_via and ok_on:
                    traj = via.then(onward)
                    ok = True
                else:
                    reason = f"{reason}; via home: {reason_via or reason_on}"
            if ok:
                legs.append(Leg(traj, i))
                q_now, v_now = reached[i], v_goal
            else:
                records[i].status, records[i].reason = "motion_failed", reason
            self.progress("plan", n + 1, len(order))
        return legs

    # -- simulation and exposure -------------------------------------------------------------

    def _shot(self, renderer: CellRenderer, data: mujoco.MjData) -> Shot:
        """One render with the state it shows."""
        model = self.cell.model
        frame = renderer.render(data)
        twist = np.zeros(6)  # (angular, linear) in world orientation
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_CAMERA, model.camera(self.cell.camera_name).id,
                                 twist, 0)
        return Shot(frame, linear_light(frame.rgb), data.qpos[self.cell.qpos_indices].copy(), float(data.time),
                    T_world_cam_of(model, data, self.cell.camera_name), float(np.linalg.norm(twist[3:])))

    @staticmethod
    def _combine(shots: list[Shot]) -> Shot:
        """Sub-frames averaged in linear light (motion blur); the middle one stands for the pose."""
        if len(shots) == 1:  # a still exposure: nothing to average (np.mean would copy the frame twice)
            return shots[0]
        return replace(shots[len(shots) // 2], linear_rgb=np.mean([s.linear_rgb for s in shots], axis=0))

    def run(self) -> dict:
        """The whole session; writes the capture folder and returns the summary of capture.json."""
        started = time.time()
        views = self.plan_views()
        records = [ViewRecord(v.name) for v in views]
        prepare_capture_folder(self.out)
        incomplete = self.out / INCOMPLETE_RECORD
        incomplete.write_text(json.dumps({"stopped": "still running"}) + "\n")
        summary: dict = {}
        try:
            reached = self.reach(views, records)
            legs = self.plan_route(reached, records)
            summary = self._simulate(legs, records)
        except BaseException as err:
            # what was captured is described, and the folder says it is not a finished capture
            summary.update(self._describe(views, records, started))
            summary["stopped"] = f"{type(err).__name__}: {err}"
            incomplete.write_text(json.dumps(summary, indent=1) + "\n")
            raise
        summary.update(self._describe(views, records, started))
        write_record(self.out / COMPLETION_RECORD, summary)
        incomplete.unlink()
        return summary

    def _simulate(self, legs: list[Leg], records: list[ViewRecord]) -> dict:
        cell = self.cell
        data = cell.make_data()
        # the pipeline's own detector, so tags_seen counts what the reconstruction will find
        detector = detector_for(self.markers.family)
        hand_eye = HandEyeError.sample(self.rng, self.config.hand_eye_translation_m,
                                       np.deg2rad(self.config.hand_eye_rotation_deg))
        kin = self._checker.kin
        reported, truth = {}, {}
        worst_tracking = 0.0
        # the joint states as the robot's controller would log them, for recordings and replays
        log_every = max(int(round(JOINT_LOG_PERIOD_S / cell.model.opt.timestep)), 1)
        joint_log: list[np.ndarray] = []

        def log_joints() -> None:
            joint_log.append(np.concatenate([[data.time], data.qpos[cell.qpos_indices], data.qvel[cell.dof_indices]]))

        def step() -> None:
            mujoco.mj_step(cell.model, data)
            if data.time >= len(joint_log) * log_every * cell.model.opt.timestep - 1e-9:
                log_joints()

        log_joints()

        # each view's camera model, files and tag count are worked out on a second thread while
        # the arm moves on (the servo loop and the renders keep the first): one thread, so the
        # views draw their noise from self.rng in order, as one after the other would
        pending: list[tuple[ViewRecord, Shot, float, Future]] = []
        with CellRenderer(cell) as renderer, ThreadPoolExecutor(1) as writer:
            try:
                for n, leg in enumerate(legs):
                    shot, tracking = self._move_and_expose(renderer, data, leg, step)
                    pending.append((records[leg.view], shot, tracking,
                                    writer.submit(self._write_view, f"view_{n:03d}", shot, detector)))
                    self.progress("capture", n + 1, len(legs))
            finally:
                # what was captured is kept, whatever stopped the session
                for record, shot, tracking, written in pending:
                    try:
                        record.image, record.tags_seen = written.result()
                        record.status = "captured"
                    except Exception as err:  # one bad frame must not lose the others
                        record.status, record.reason = "failed", f"{type(err).__name__}: {err}"
                        continue
                    record.q_rad = [float(x) for x in shot.q_rad]
                    record.exposure_time_s = shot.time_s
                    record.camera_speed_m_s = shot.camera_speed_m_s
                    record.tracking_error_rad = tracking
                    worst_tracking = max(worst_tracking, tracking)
                    T_reported = kin.forward(shot.q_rad, "flange") @ hand_eye.T_flange_cam(kin, shot.q_rad)
                    reported[record.image] = {"T_world_cam": T_reported.round(9).tolist()}
                    truth[record.image] = {"T_world_cam": shot.T_world_cam.round(12).tolist(), "q_rad": record.q_rad}
            acquisition_time = float(data.time)
        convention = "T_world_cam maps OpenCV camera coordinates (x right, y down, z forward) to the cell's world frame, m"
        (self.out / "poses.json").write_text(json.dumps({"frame": "world", "convention": convention,
                                                         "source": "forward kinematics with hand-eye calibration",
                                                         "poses": reported}, indent=1) + "\n")
        (self.out / "gt" / "poses.json").write_text(json.dumps({"frame": "world", "convention": convention,
                                                                "poses": truth}, indent=1) + "\n")
        write_cameras_json({CAMERA_NAME: self.lens}, self.out / "cameras.json")
        n_joints = len(cell.qpos_indices)
        log = np.array(joint_log).reshape(-1, 1 + 2 * n_joints)
        write_joint_states(JointStates(tuple(cell.robot.joints), log[:, 0], log[:, 1:1 + n_joints],
                                       log[:, 1 + n_joints:]), self.out / "joint_states.csv")
        # the printed marker layout is something the user knows, as they made the sheets
        self.markers.to_json(self.out / "markers.json")
        prior = self.config.strategy.prior(self.config.scene)
        if prior is not None:  # and so are the drawing's weld lines: localize checks its seams against them
            prior.to_json(self.out / SEAM_PRIOR_FILE)
        self._write_ground_truth(data)
        return {"acquisition_time_s": acquisition_time, "max_tracking_error_rad": worst_tracking,
                "hand_eye_error": hand_eye.describe()}

    def _move_and_expose(self, renderer: CellRenderer, data: mujoco.MjData, leg: Leg, step: Callable[[], None]
                         ) -> tuple[Shot, float]:
        """The servos along the leg's trajectory to its view and the exposure there (stop: settled,
        then the shutter open while the arm waits; fly: sub-frames over the move's last exposure);
        (the shot, the largest tracking error on the way, rad)."""
        cell = self.cell
        exposure_steps = max(int(round(self.camera_model.exposure_time_s / cell.model.opt.timestep)), 1)
        fly = self.config.mode == "fly"
        n_sub = max(self.config.blur_subframes, 2) if fly else 1
        traj, tracking = leg.trajectory, 0.0
        n_steps = len(traj.t_s) - 1
        # fly: the sub-frames span the last exposure_steps of the move, ending at the view
        sub_steps = {n_steps - int(round(exposure_steps * (1 - i / (n_sub - 1)))) for i in range(n_sub)} \
            if fly else set()
        shots = []
        # the servo acts on the target of the step's start; the state after the step is
        # compared with the target of its end
        for k in range(n_steps):
            cell.command(data, traj.q[k], traj.qd[k], traj.qdd[k])
            step()
            tracking = max(tracking, float(np.abs(data.qpos[cell.qpos_indices] - traj.q[k + 1]).max()))
            if k + 1 in sub_steps:
                shots.append(self._shot(renderer, data))
        cell.command(data, traj.q[-1], traj.qd[-1])
        if not fly:
            settle_until = data.time + self.config.max_settle_s
            while (np.abs(data.qvel[cell.dof_indices]).max() > self.config.settle_tolerance_rad_s
                   and data.time < settle_until):
                step()
            shots.append(self._shot(renderer, data))
            for _ in range(exposure_steps):  # the shutter stays open while the arm waits
                step()
        return self._combine(shots), tracking

    def _write_view(self, name: str, shot: Shot, detector) -> tuple[str, int]:
        """The view's image (through the camera model) and its ground truth written; (the image's
        file name, the tags the pipeline's detector finds in it)."""
        frame = shot.frame
        if self.camera_model.is_ideal:
            p, h, w = self.warp.pad_px, self.lens.height_px, self.lens.width_px
            crop = (slice(p, p + h), slice(p, p + w))
            still = self.config.mode == "stop"
            rgb = frame.rgb[crop] if still else srgb_uint8(shot.linear_rgb)[crop]
            depth, mask = frame.depth_m[crop], frame.weld_mask[crop]
        else:
            rgb = apply_camera(self.camera_model, shot.linear_rgb, self.warp, self.rng)
            depth = warp_nearest(frame.depth_m, self.warp)
            mask = warp_nearest(frame.weld_mask.astype(np.uint8), self.warp).astype(bool)
        data, ext = encode(self.camera_model, rgb)
        image_name = name + ext
        (self.out / "images" / image_name).write_bytes(data)
        write_depth_png(depth, self.out / "gt" / "depth" / f"{name}.png")
        cv2.imwrite(str(self.out / "gt" / "masks" / f"{name}.png"), mask.astype(np.uint8) * 255)
        return image_name, len(detect_tags(self.out / "images" / image_name, detector).corners_px)

    def _write_ground_truth(self, data: mujoco.MjData) -> None:
        scene = Path(self.config.scene)
        shutil.copy(scene / "seam.csv", self.out / "gt" / "seam.csv")
        shutil.copy(scene / "markers.json", self.out / "gt" / "markers.json")
        T_world_wp = self.cell.T_world_workpiece(data)
        lo, hi = self.cell.part_bounds_workpiece(data)
        vertices, faces = self.cell.part_surface_workpiece(data)
        trimesh.Trimesh(vertices, faces, process=False).export(self.out / "gt" / PART_SURFACE_FILE)
        (self.out / "gt" / "scene.json").write_text(json.dumps({
            "T_world_workpiece": T_world_wp.round(12).tolist(),
            "part_bounds_workpiece_m": {"min": lo.round(9).tolist(), "max": hi.round(9).tolist()},
            "depth_unit_m": DEPTH_UNIT_M, "seam_frame": "workpiece", "markers_frame": "workpiece"}, indent=1) + "\n")

    def _describe(self, views: list[View], records: list[ViewRecord], started: float) -> dict:
        captured = [r for r in records if r.status == "captured"]
        with_scale = sum(r.tags_seen >= 4 for r in captured)
        config = asdict(self.config)
        return {
            "scene": str(self.config.scene), "strategy": self.config.strategy.name, "mode": self.config.mode,
            "camera": self.config.camera, "seed": self.config.seed, "config": json.loads(json.dumps(config, default=str)),
            "aim_wp_m": None if self.aim_wp_m is None else self.aim_wp_m.round(6).tolist(),
            "n_views_planned": len(views), "n_views_reachable": sum(r.status not in ("unreachable",) for r in records),
            "n_views_captured": len(captured), "n_views_with_4_tags": with_scale,
            "wall_time_s": time.time() - started,
            "views": [asdict(r) for r in records],
        }


def prepare_capture_folder(out: Path) -> None:
    """Make ``out`` ready for a capture: new or empty, or an interrupted capture (cleared to start
    over); refuse a finished capture and a folder holding anything else."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise CellError(f"{out} is a file: give a folder for the capture")
    if (out / COMPLETION_RECORD).is_file():
        raise CellError(f"{out} already holds a finished capture ({COMPLETION_RECORD}): choose a new --out, or "
                        "delete the folder to capture again")
    if out.is_dir() and any(out.iterdir()):
        if not (out / INCOMPLETE_RECORD).is_file():
            raise CellError(f"{out} is not empty and holds no capture: choose a new or empty --out")
        for sub in ("images", "gt"):
            shutil.rmtree(out / sub, ignore_errors=True)
    for sub in ("images", "gt/depth", "gt/masks"):
        (out / sub).mkdir(parents=True, exist_ok=True)


def capture(config: CaptureConfig, out: Path, progress: Callable[[str, int, int], None] | None = None) -> dict:
    """Run one capture into ``out`` and return its summary (also written to capture.json)."""
    return CaptureSession(config, out, progress).run()
