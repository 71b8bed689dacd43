"""The laser line scanner: ray-cast profiles of known shapes match their analytic profiles."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cell.errors import CellError
from cell.sensors.scanner import ScannerSpec, scan_profile

SPEC = ScannerSpec()


def _model(bead_radius_m: float | None = None, bead_centre_z_m: float = -0.001, wall: bool = False):
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    if bead_radius_m:
        # a round bar along y, sunk into the plane: a bead-like circular segment
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[bead_radius_m, 0.2, 0],
                                pos=[0, 0, bead_centre_z_m], quat=[np.sqrt(0.5), np.sqrt(0.5), 0, 0])
    if wall:
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.005, 0.03], pos=[0, -0.025, 0.03])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _looking_down(height_m: float) -> np.ndarray:
    """Scanner above the origin, its z down, its x along world x (so its y is world -y)."""
    T = np.eye(4)
    T[:3, :3] = np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], float)
    T[2, 3] = height_m
    return T


def test_profile_of_a_plane_is_flat_at_its_distance():
    model, data = _model()
    profile = scan_profile(model, data, _looking_down(0.1), SPEC)
    assert profile.valid.all()
    assert np.allclose(profile.points_scanner_m[:, 2], 0.1, atol=1e-12)
    x = profile.points_scanner_m[:, 0]
    assert np.allclose(np.diff(x), SPEC.line_length_m / (SPEC.points_per_profile - 1), atol=1e-12)
    noisy = scan_profile(model, data, _looking_down(0.1), SPEC, rng=np.random.default_rng(0))
    assert np.std(noisy.points_scanner_m[:, 2] - 0.1) == pytest.approx(SPEC.noise_m, rel=0.1)


def test_nothing_outside_the_measuring_range():
    model, data = _model()
    assert not scan_profile(model, data, _looking_down(SPEC.far_m + 0.005), SPEC).valid.any()
    assert not scan_profile(model, data, _looking_down(SPEC.near_m - 0.005), SPEC).valid.any()


def test_profile_of_a_bead_follows_its_circular_section():
    r, zc = 0.004, -0.001
    model, data = _model(bead_radius_m=r, bead_centre_z_m=zc)
    profile = scan_profile(model, data, _looking_down(0.1), SPEC, rng=np.random.default_rng(1))
    p = profile.points_world_m[profile.valid]
    analytic = np.where(np.abs(p[:, 0]) < r, zc + np.sqrt(np.clip(r**2 - p[:, 0] ** 2, 0, None)), 0.0)
    analytic = np.maximum(analytic, 0.0)
    # the laser ray is not vertical off the middle, so compare heights at the hit's own x
    assert np.abs(p[:, 2] - analytic).max() < 5 * SPEC.noise_m
    crown = p[np.argmax(p[:, 2])]
    # near the crown the section falls by less than the noise within half a millimetre
    assert crown[2] == pytest.approx(zc + r, abs=5 * SPEC.noise_m) and abs(crown[0]) < 5e-4
    assert profile.valid.mean() > 0.95


def test_a_wall_that_hides_the_line_from_the_camera_leaves_no_points():
    model, data = _model(wall=True)
    assert not scan_profile(model, data, _looking_down(0.1), SPEC).valid.any()
    # turned round, the camera looks from the open side and sees the line again
    T = _looking_down(0.1)
    T[:3, :2] *= -1
    assert scan_profile(model, data, T, SPEC).valid.all()


@pytest.mark.parametrize("bad", [dict(standoff_m=0.02, range_m=0.05), dict(line_length_m=0.0),
                                 dict(points_per_profile=1), dict(triangulation_angle_deg=0.0)])
def test_impossible_scanner_specs_are_refused(bad):
    with pytest.raises(CellError):
        ScannerSpec(**bad)


def test_scanner_tool_frame_agrees_between_mujoco_and_pinocchio():
    from cell.motion.kinematics import ArmKinematics
    from cell.sim.scanner_tool import SCANNER_SITE
    from cell.sim.scene import load_cell

    from ...conftest import DEFAULT_SCENE

    cell = load_cell(DEFAULT_SCENE, scanner=SPEC)
    kin = ArmKinematics.from_cell(cell)
    data = cell.make_data()
    rng = np.random.default_rng(3)
    lower, upper = cell.joint_limits()
    for _ in range(5):
        q = rng.uniform(lower, upper)
        data.qpos[cell.qpos_indices] = q
        mujoco.mj_kinematics(cell.model, data)
        T = kin.forward(q, "scanner")
        site = data.site(SCANNER_SITE)
        assert np.allclose(T[:3, 3], site.xpos, atol=1e-9)
        assert np.allclose(T[:3, :3], site.xmat.reshape(3, 3), atol=1e-9)
    # the scanner looks where the flange points, its line square to the camera bracket's arm
    flange = kin.forward(q, "flange")
    assert np.allclose(T[:3, 2], flange[:3, 2], atol=1e-9) and np.allclose(T[:3, 0], flange[:3, 1], atol=1e-9)
