"""Profiles cast through the Embree scene equal MuJoCo's: on fixed meshes, boxes and planes, with
a moving part in the way (then MuJoCo casts them), and with transparent geoms left out."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cell.sensors.ray_scene import SPHERE_TEST_STRIDE, RayScene, _fan_meets_spheres
from cell.sensors.scanner import RAY_GROUPS, ScannerSpec, scan_profile

from .test_scanner import _looking_down

SPEC = ScannerSpec()


def _cell(arm_at: tuple[float, float, float], rod: bool = False):
    """A plane, a fixed ridge mesh, a fixed box, a transparent box over everything, and a
    moving box on a slide joint (the arm) at arm_at; rod: a fixed cylinder across the fan too
    (a primitive the Embree scene does not take)."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    ridge = spec.add_mesh(name="ridge")  # a prism along y: a bead-like ridge 4 mm high
    ridge.uservert = [-0.006, -0.05, 0, 0.006, -0.05, 0, 0, -0.05, 0.004, -0.006, 0.05, 0, 0.006, 0.05, 0, 0, 0.05, 0.004]
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="ridge", pos=[0.0, 0.0, 0.0])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.004, 0.05, 0.003], pos=[0.015, 0.0, 0.003])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.001], pos=[0, 0, 0.05],
                            rgba=[1, 1, 1, 0])
    if rod:
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.002, 0.05, 0], pos=[-0.012, 0.0, 0.002],
                                quat=[0.7071068, 0.7071068, 0, 0])
    arm = spec.worldbody.add_body(pos=list(arm_at))
    arm.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    arm.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.005, 0.005, 0.005])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _poses():
    for x, tilt_deg in ((0.0, 0.0), (0.01, 15.0), (-0.008, -25.0)):
        T = _looking_down(0.1)
        c, s = np.cos(np.radians(tilt_deg)), np.sin(np.radians(tilt_deg))
        T[:3, :3] = T[:3, :3] @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        T[:3, 3] = np.array([x, 0.0, 0.0]) - 0.1 * T[:3, 2]  # the standoff point on the table
        yield T


@pytest.mark.parametrize("arm_at, rod", [((0.3, 0.3, 0.2), False), ((0.0, 0.0, 0.06), False), ((0.0, 0.0, 0.06), True)],
                         ids=["arm away", "arm in the fan", "arm and a fixed rod in the fan"])
def test_profiles_through_embree_equal_mujocos(arm_at, rod):
    """Where the arm may be in the way, Embree casts the fixed surfaces and MuJoCo the arm alone;
    where a fixed primitive Embree lacks may be, MuJoCo casts everything."""
    model, data = _cell(arm_at, rod)
    scene = RayScene(model, data, RAY_GROUPS)
    for T in _poses():
        a = scan_profile(model, data, T, SPEC)
        b = scan_profile(model, data, T, SPEC, scene=scene)
        assert a.valid.any() and (a.valid == b.valid).all()
        assert np.abs(a.points_world_m[a.valid] - b.points_world_m[a.valid]).max() < 1e-6
        assert (a.geom == b.geom).all()
        rays = SPEC.ray_directions() @ T[:3, :3].T
        reach = SPEC.far_m / np.cos(np.arctan(0.5 * SPEC.line_length_m / SPEC.standoff_m))
        assert scene.may_meet_others(data, T[:3, 3], rays, reach) == (arm_at[2] < 0.1 or rod)
        assert scene.may_meet_others(data, T[:3, 3], rays, reach, fixed_only=True) == rod
    if arm_at[2] < 0.1:  # the arm hides the middle of the line: MuJoCo cast it, with the same hole
        assert not scan_profile(model, data, next(_poses()), SPEC, scene=scene).valid[len(rays) // 2]


def test_the_sphere_test_never_misses_a_sphere_on_a_ray_it_left_out():
    origin = np.zeros(3)
    angles = np.linspace(-0.25, 0.25, 1280)
    ends = 0.13 * np.column_stack([np.sin(angles), np.zeros_like(angles), np.cos(angles)])
    untested = SPHERE_TEST_STRIDE // 2  # between two tested rays
    on_it = 0.08 * ends[untested] / 0.13 + np.array([0.0, 0.0015, 0.0])
    assert _fan_meets_spheres(origin, ends, on_it[None], np.array([0.002]))
    beside = np.array([[0.0, 0.02, 0.08]])  # 20 mm off the fan's plane
    assert not _fan_meets_spheres(origin, ends, beside, np.array([0.002]))
    assert not _fan_meets_spheres(origin, ends, np.array([[0.0, 0.0, 0.3]]), np.array([0.01]))  # past its end
