"""Scene folders and the compiled cell: the scene's MJCF with the robot, the camera tool attached."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from cell.errors import SceneError
from cell.sensors.scanner import ScannerSpec
from cell.sim.camera_tool import CAMERA_NAME, OPTICAL_SITE, CameraSpec, add_free_camera, attach_camera_tool
from cell.sim.names import id_of, names_of
from cell.sim.robot import ROBOTS_DIR, RobotDescription
from cell.sim.scanner_tool import attach_scanner_tool

SCENE_FILES = ("scene.xml", "workpiece.xml", "seam.csv", "markers.json")
ROBOT_TEXT = "cell/robot"  # <custom><text name="cell/robot" data="FOLDER"/> names the robot under robots/
WORKPIECE_PREFIX = "workpiece/"  # scene.xml attaches workpiece.xml with this prefix
WORKPIECE_BODY = "workpiece/workpiece"  # scene.xml attaches workpiece.xml's body 'workpiece' with prefix 'workpiece/'
WELD_PREFIX = "weld"  # every weld bead geom's own name starts with this


def check_scene_folder(scene_dir: Path) -> Path:
    """The scene folder, or a SceneError naming what is missing."""
    scene_dir = Path(scene_dir)
    if not scene_dir.is_dir():
        hint = " (a relative path, from the folder the command runs in: run it from the repository's root, or " \
            "give the scene's full path with --scene)" if not scene_dir.is_absolute() else ""
        raise SceneError(f"scene folder {scene_dir} does not exist{hint}")
    missing = [name for name in SCENE_FILES if not (scene_dir / name).is_file()]
    if missing:
        raise SceneError(f"scene folder {scene_dir} lacks {', '.join(missing)}; a scene folder holds "
                         f"{', '.join(SCENE_FILES)} (see DESIGN.md, on-disk contracts)")
    return scene_dir


def _robot_of(spec: mujoco.MjSpec, scene_xml: Path) -> RobotDescription:
    texts = {t.name: t.data for t in spec.texts}
    if ROBOT_TEXT not in texts:
        raise SceneError(f"{scene_xml} does not say which robot it carries: add "
                         f'<custom><text name="{ROBOT_TEXT}" data="ur5e"/></custom>')
    name = texts[ROBOT_TEXT]
    known = sorted(p.name for p in ROBOTS_DIR.iterdir() if p.is_dir())
    if name not in known:  # a name, never a path: the robot comes from robots/ and nowhere else
        raise SceneError(f"{scene_xml} names the robot {name!r}, which is no folder of {ROBOTS_DIR}; robots "
                         f"available: {', '.join(known)}")
    return RobotDescription.load(ROBOTS_DIR / name)


PATH_ATTRIBUTES = ("file", "meshdir", "texturedir", "assetdir")
ASSET_DIR_OF = {"mesh": "meshdir", "hfield": "meshdir", "skin": "meshdir", "texture": "texturedir"}


def _is_robot_model(element, robot: str | None) -> bool:
    """The scene's ``<model>`` of its robot: a file in a ``robots/ROBOT/`` folder, wherever that lay
    when the scene was made; it is loaded from this project's robots/ (see _load_spec)."""
    if element.tag != "model" or robot is None or element.get("file") is None:
        return False
    path = Path(element.get("file"))
    return len(path.parts) >= 3 and path.parts[-3] == "robots" and path.parts[-2] == robot


def _robot_name(root) -> str | None:
    text = root.find(f"custom/text[@name='{ROBOT_TEXT}']")
    return None if text is None else text.get("data")


def check_scene_paths(scene_xml: Path) -> None:
    """Every file a scene's MJCF names (meshes, textures, included and attached models) lies in the
    scene folder or in a robots/ folder: a scene folder is self-contained, and never reads elsewhere.
    The robot's own model is the project's, by its name (see _is_robot_model)."""
    import xml.etree.ElementTree as ET

    scene_dir = scene_xml.parent.resolve()
    # robots/ of the project, or the one beside the scenes/ folder of a copied tree (scenes/NAME/../../robots)
    allowed = (scene_dir, ROBOTS_DIR.resolve(), scene_dir.parent.parent / "robots")
    todo, seen = [scene_xml.resolve()], set()
    while todo:
        xml = todo.pop()
        if xml in seen or not xml.is_file():
            continue
        seen.add(xml)
        try:
            root = ET.parse(xml).getroot()
        except ET.ParseError as err:
            raise SceneError(f"{xml} is not valid XML: {err}") from err
        compiler = root.find("compiler")
        dirs = {} if compiler is None else {k: compiler.get(k) or compiler.get("assetdir") or ""
                                             for k in ("meshdir", "texturedir")}
        robot = _robot_name(root)
        for element in root.iter():
            if _is_robot_model(element, robot):
                continue
            for attribute in PATH_ATTRIBUTES:
                value = element.get(attribute)
                if value is None:
                    continue
                # as MuJoCo reads them: meshes and textures under the compiler's folders for them
                under = dirs.get(ASSET_DIR_OF.get(element.tag, ""), "") if attribute == "file" else ""
                target = (xml.parent / under / value).resolve()
                if not any(target == base or base in target.parents for base in allowed):
                    raise SceneError(f"{xml} names {value!r} ({element.tag} {attribute}), outside the scene folder "
                                     f"{scene_dir} and robots/: copy the file into the scene folder and name it "
                                     "relative to it")
                # models and includes of the scene itself are read too; the robots' own files are trusted
                if element.tag in ("include", "model") and scene_dir in target.parents:
                    todo.append(target)


@dataclass
class Cell:
    """A compiled cell. ``model`` is never edited after compilation; the spec stays for editing
    copies. Names of robot elements here carry the robot's prefix (``ur5e/...``).
    """

    scene_dir: Path
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    robot: RobotDescription
    camera: CameraSpec
    robot_prefix: str
    scanner: ScannerSpec | None = None
    """The laser scanner on the flange beside the camera, when the cell carries one."""
    qpos_indices: np.ndarray = field(init=False)
    dof_indices: np.ndarray = field(init=False)
    actuator_ids: np.ndarray = field(init=False)
    velocity_actuator_ids: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        joint_ids = [id_of(self.model, "joint", self.robot_prefix + j) for j in self.robot.joints]
        self.qpos_indices = self.model.jnt_qposadr[joint_ids].copy()
        self.dof_indices = self.model.jnt_dofadr[joint_ids].copy()
        self.actuator_ids = np.array([id_of(self.model, "actuator", self.robot_prefix + a)
                                      for a in self.robot.actuators])
        self.velocity_actuator_ids = np.array([id_of(self.model, "actuator", self.robot_prefix + a)
                                               for a in self.robot.velocity_actuators], dtype=int)

    @property
    def flange_site(self) -> str:
        return self.robot_prefix + self.robot.flange_site

    @property
    def camera_name(self) -> str:
        return CAMERA_NAME

    @property
    def optical_site(self) -> str:
        return OPTICAL_SITE

    @property
    def base_body(self) -> str:
        return self.robot_prefix + self.robot.base_body

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint position limits in rad, (dof,) each."""
        ids = [id_of(self.model, "joint", self.robot_prefix + j) for j in self.robot.joints]
        return self.model.jnt_range[ids, 0].copy(), self.model.jnt_range[ids, 1].copy()

    def home_key(self) -> str:
        """The scene's own 'home' key if it has one (mounting changes what home means), else the robot's."""
        keys = names_of(self.model, "key")
        return "home" if "home" in keys else self.robot_prefix + self.robot.home_key

    def make_data(self, key: str | None = None) -> mujoco.MjData:
        """Fresh data at the named keyframe (default: home), forward kinematics done."""
        data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, data, id_of(self.model, "key", key or self.home_key()))
        mujoco.mj_forward(self.model, data)
        return data

    def make_parked_data(self) -> mujoco.MjData:
        """Data with the arm out of free cameras' way: the scene's 'park' key, or home without one."""
        return self.make_data("park" if "park" in names_of(self.model, "key") else None)

    def set_joints(self, data: mujoco.MjData, q: np.ndarray) -> None:
        """Put the arm at q (rad) and hold it there: qpos and servo targets, at rest."""
        data.qpos[self.qpos_indices] = q
        data.qvel[self.dof_indices] = 0.0
        self.command(data, q, np.zeros_like(q))
        mujoco.mj_forward(self.model, data)

    def command(self, data: mujoco.MjData, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray | None = None) -> None:
        """Servo targets for one step: position q (rad), velocity qd (rad/s), and, when qdd is
        given, the inverse-dynamics feedforward a robot controller adds: M(q) qdd plus the
        Coriolis, centrifugal and joint friction forces of the current state (gravity is
        compensated by the bodies' gravcomp, so it is taken out of MuJoCo's bias force)."""
        data.ctrl[self.actuator_ids] = q
        if len(self.velocity_actuator_ids):
            data.ctrl[self.velocity_actuator_ids] = qd
        data.qfrc_applied[:] = 0.0
        if qdd is not None:
            acc = np.zeros(self.model.nv)
            acc[self.dof_indices] = qdd
            force = np.zeros(self.model.nv)
            mujoco.mj_mulM(self.model, data, force, acc)
            # the controller also knows the joints' viscous friction (qfrc_damper is its reaction)
            known = data.qfrc_bias - data.qfrc_gravcomp - data.qfrc_damper
            data.qfrc_applied[self.dof_indices] = force[self.dof_indices] + known[self.dof_indices]

    def weld_geom_ids(self) -> np.ndarray:
        ids = [i for i, name in enumerate(names_of(self.model, "geom"))
               if name.split("/")[-1].startswith(WELD_PREFIX)]
        if not ids:
            raise SceneError(f"{self.scene_dir / 'workpiece.xml'} has no weld geom: name every bead geom "
                             f"'{WELD_PREFIX}...'")
        return np.array(ids)

    def T_world_workpiece(self, data: mujoco.MjData) -> np.ndarray:
        body = data.body(self.model.body(id_of(self.model, "body", WORKPIECE_BODY)).id)
        T = np.eye(4)
        T[:3, :3] = body.xmat.reshape(3, 3)
        T[:3, 3] = body.xpos
        return T

    def _workpiece_meshes(self, data: mujoco.MjData, beads: bool) -> list[tuple[int, np.ndarray]]:
        """(mesh id, its vertices in the workpiece frame) of every visible mesh geom of the part,
        without the marker sheets and the collision proxies (group 3), and the beads where asked."""
        model = self.model
        T_wp_world = np.linalg.inv(self.T_world_workpiece(data))
        skip = ("marker",) if beads else (WELD_PREFIX, "marker")
        out = []
        for g in range(model.ngeom):
            name = model.geom(g).name
            if (not name.startswith(WORKPIECE_PREFIX) or name[len(WORKPIECE_PREFIX):].startswith(skip)
                    or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or model.geom_group[g] >= 3):
                continue
            mesh = model.geom_dataid[g]
            start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            world = model.mesh_vert[start:start + count] @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
            out.append((mesh, world @ T_wp_world[:3, :3].T + T_wp_world[:3, 3]))
        return out

    def part_surface_workpiece(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (V, 3) in the workpiece frame, faces (F, 3)) of what a camera sees of the part:
        its visual meshes and the weld beads."""
        vertices, faces, offset = [], [], 0
        for mesh, points in self._workpiece_meshes(data, beads=True):
            first, n_faces = self.model.mesh_faceadr[mesh], self.model.mesh_facenum[mesh]
            faces.append(self.model.mesh_face[first:first + n_faces] + offset)
            vertices.append(points)
            offset += len(points)
        return np.concatenate(vertices), np.concatenate(faces)

    def part_bounds_workpiece(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (m) in the workpiece frame of the part's visible meshes, without the
        weld beads: the dimensions of the parent parts as drawn."""
        stacked = np.concatenate([points for _, points in self._workpiece_meshes(data, beads=False)])
        return stacked.min(axis=0), stacked.max(axis=0)


def _load_spec(path: Path) -> mujoco.MjSpec:
    """The scene's spec with its robot's model from this project's robots/, whichever robots/ folder
    the scene named when it was made (a scene made outside the project names the robot through a
    path into the checkout of that day). Every other path is made absolute from the scene folder, as
    MuJoCo would read it, so that the spec can be parsed from the edited text."""
    import xml.etree.ElementTree as ET

    path = Path(path).resolve()
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise SceneError(f"{path} is not valid XML: {err}") from err
    robot = _robot_name(root)
    compiler = root.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(root, "compiler")
    base = compiler.get("assetdir") or ""
    for key in ("meshdir", "texturedir"):
        compiler.set(key, str(path.parent / (compiler.get(key) or base)))
    compiler.attrib.pop("assetdir", None)
    for element in root.iter():
        if element.tag not in ("model", "include") or element.get("file") is None:
            continue
        if _is_robot_model(element, robot):
            element.set("file", str(ROBOTS_DIR.resolve() / robot / Path(element.get("file")).name))
        else:
            element.set("file", str(path.parent / element.get("file")))
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as err:
        raise SceneError(f"{path} does not compile: {err}") from err


def attach_tools(spec: mujoco.MjSpec, flange_site: str, camera: CameraSpec, scanner: ScannerSpec | None,
                 where: str) -> None:
    """The flange's tools: the camera, and the laser scanner beside it when there is one. The
    cell and its Pinocchio model (the arm alone) both carry them through here."""
    attach_camera_tool(spec, flange_site, camera, where=where)
    if scanner is not None:
        attach_scanner_tool(spec, flange_site, scanner, where=where)


def load_cell(scene_dir: Path, camera: CameraSpec = CameraSpec(),
              edit: Callable[[mujoco.MjSpec], None] | None = None, scanner: ScannerSpec | None = None) -> Cell:
    """Compile the scene with its robot, the camera tool on the flange and a free world camera;
    with ``scanner``, the laser scanner tool beside the camera as well.

    edit, if given, changes the scene's spec before anything is attached (e.g. moves the
    robot's mount frame for a layout study).
    """
    scene_dir = check_scene_folder(scene_dir)
    scene_xml = scene_dir / "scene.xml"
    check_scene_paths(scene_xml)
    spec = _load_spec(scene_xml)
    if edit is not None:
        edit(spec)
    robot = _robot_of(spec, scene_xml)
    prefix = robot.name + "/"  # scene.xml attaches the robot with its name as prefix
    attach_tools(spec, prefix + robot.flange_site, camera, scanner, where=str(scene_xml))
    add_free_camera(spec, camera)
    # the offscreen buffer must hold the camera's image
    spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, camera.width_px)
    spec.visual.global_.offheight = max(spec.visual.global_.offheight, camera.height_px)
    try:
        model = spec.compile()
    except ValueError as err:
        raise SceneError(f"{scene_xml} does not compile with the camera tool attached: {err}") from err
    return Cell(scene_dir=scene_dir, spec=spec, model=model, robot=robot, camera=camera, robot_prefix=prefix,
                scanner=scanner)
