"""Viewpoint strategies put cameras where their parameters say, looking at what they should."""

from __future__ import annotations

import numpy as np
import pytest

from cell.capture.viewpoints import Hemisphere, Orbit, SeamAware, SeamPrior
from cell.errors import CellError
from weldmap.errors import InputFileError

from ...conftest import DEFAULT_SCENE

T_WORLD_WP = np.eye(4)
T_WORLD_WP[:3, 3] = [0.1, -0.2, 0.75]


def _distance_to_ray(T_world_cam: np.ndarray, point: np.ndarray) -> float:
    origin, axis = T_world_cam[:3, 3], T_world_cam[:3, 2]
    d = point - origin
    return float(np.linalg.norm(d - (d @ axis) * axis))


def test_orbit_rings_at_their_radius_and_elevation_look_at_the_target():
    orbit = Orbit(radii_m=(0.3, 0.5), elevations_deg=(20.0, 60.0), views_per_ring=8)
    views = orbit.views(T_WORLD_WP)
    assert len(views) == orbit.n_views == 32
    target = T_WORLD_WP[:3, 3] + np.array(orbit.target_wp_m)
    for view in views:
        offset = view.T_world_cam[:3, 3] - target
        assert np.linalg.norm(offset) in (pytest.approx(0.3), pytest.approx(0.5))
        elevation = np.rad2deg(np.arcsin(offset[2] / np.linalg.norm(offset)))
        assert min(abs(elevation - 20.0), abs(elevation - 60.0)) < 1e-6
        assert _distance_to_ray(view.T_world_cam, target) < 1e-9
        assert np.allclose(view.T_world_cam[:3, :3].T @ view.T_world_cam[:3, :3], np.eye(3))


def test_orbit_jitter_is_seeded():
    orbit = Orbit(jitter_deg=5.0)
    a = orbit.views(T_WORLD_WP, np.random.default_rng(1))
    b = orbit.views(T_WORLD_WP, np.random.default_rng(1))
    c = orbit.views(T_WORLD_WP, np.random.default_rng(2))
    assert all(np.array_equal(x.T_world_cam, y.T_world_cam) for x, y in zip(a, b))
    assert not all(np.array_equal(x.T_world_cam, y.T_world_cam) for x, y in zip(a, c))


def test_hemisphere_spreads_views_evenly_above_the_minimum_elevation():
    cap = Hemisphere(n_views=40, radius_m=0.4, min_elevation_deg=20.0)
    views = cap.views(T_WORLD_WP, np.random.default_rng(0))
    target = T_WORLD_WP[:3, 3] + np.array(cap.target_wp_m)
    dirs = np.array([(v.T_world_cam[:3, 3] - target) / 0.4 for v in views])
    assert np.all(np.rad2deg(np.arcsin(dirs[:, 2])) >= 20.0 - 1e-9)
    angles = np.arccos(np.clip(dirs @ dirs.T, -1, 1))
    np.fill_diagonal(angles, np.inf)
    nearest = angles.min(axis=1)
    # even: the nearest-neighbour spacing varies little around sqrt(cap area / n)
    spacing = np.sqrt(2 * np.pi * (1 - np.sin(np.deg2rad(20.0))) / 40)
    assert nearest.min() > 0.6 * spacing and nearest.max() < 1.6 * spacing


def test_seam_aware_views_follow_the_prior_not_the_truth():
    prior = SeamPrior.from_json(DEFAULT_SCENE / "seam_prior.json")
    shifted = SeamPrior(tuple(line + [0.05, 0.0, 0.0] for line in prior.polylines_m), prior.uncertainty_m)
    for p, offset in ((prior, 0.0), (shifted, 0.05)):
        strategy = SeamAware(prior=p, context_views=0)
        views = strategy.views(np.eye(4), np.random.default_rng(0))
        assert len(views) > 5
        line = p.polylines_m[0]
        for view in views:
            # each camera looks at a point of the prior line
            d = [_distance_to_ray(view.T_world_cam, q) for q in line]
            assert min(d) < 2e-3
            assert abs(line[int(np.argmin(d)), 0] - offset) < 1e-9


def test_seam_aware_without_a_prior_says_what_it_needs(tmp_path):
    with pytest.raises(InputFileError, match="seam prior .* does not exist"):
        SeamPrior.from_json(tmp_path / "seam_prior.json")


def test_bad_strategy_parameters_are_refused():
    with pytest.raises(CellError):
        Orbit(views_per_ring=0)
    with pytest.raises(CellError):
        Hemisphere(n_views=0)



def test_the_orbit_takes_its_wall_rings_where_the_seam_runs_down_walls():
    """A lying pipe's girth seam runs down the pipe's sides over half its length; a plate's seam
    over none of it: only the first is photographed from the lower rings."""
    from cell.capture.config import StrategyConfig

    a = np.linspace(0.0, 2 * np.pi, 361)
    girth = SeamPrior((np.column_stack([np.zeros_like(a), 0.046 * np.sin(a), 0.046 * (1 + np.cos(a))]),), 0.01)
    plate = SeamPrior((np.array([[-0.1, 0.0, 0.01], [0.0, 0.02, 0.01], [0.1, 0.0, 0.012]]),), 0.01)
    assert girth.steep_share() == pytest.approx(0.5, abs=0.01)
    assert plate.steep_share() == 0.0 and SeamPrior((np.zeros((1, 3)),), 0.01).steep_share() == 0.0
    config = StrategyConfig(n_views=4, elevations_deg=(35.0, 60.0), wall_elevations_deg=(25.0, 55.0))
    assert config.ring_elevations_deg(girth) == (25.0, 55.0)
    assert config.ring_elevations_deg(plate) == config.ring_elevations_deg(None) == (35.0, 60.0)
    assert StrategyConfig(elevations_deg=(35.0,)).ring_elevations_deg(girth) == (35.0,)  # no wall rings asked
    orbit = config.strategy(girth, np.array([0.0, 0.0, 0.046]))
    assert orbit.elevations_deg == (25.0, 55.0) and orbit.n_views == 4
    with pytest.raises(CellError, match="wall_elevations_deg"):
        StrategyConfig(wall_elevations_deg=(0.0, 55.0))
    with pytest.raises(CellError, match="wall_elevations_deg"):
        StrategyConfig(wall_elevations_deg=())

def test_views_aim_at_the_seam_prior_else_the_part_else_a_plate_weld_height(tmp_path):
    from cell.capture.config import StrategyConfig
    from cell.capture.viewpoints import DEFAULT_AIM_WP_M, aim_point_wp

    tall = SeamPrior((np.array([[0.0, -0.05, 0.30], [0.0, 0.05, 0.30]]), np.array([[0.02, 0.0, 0.10]])), 0.01)
    assert np.allclose(aim_point_wp(tall, None), [0.01, 0.0, 0.20])
    bounds = (np.array([-0.1, -0.05, 0.0]), np.array([0.1, 0.05, 0.4]))
    assert np.allclose(aim_point_wp(tall, bounds), [0.01, 0.0, 0.20])  # the prior wins: it is where the welds are
    assert np.allclose(aim_point_wp(None, bounds), [0.0, 0.0, 0.2])
    assert np.allclose(aim_point_wp(None, None), DEFAULT_AIM_WP_M)
    # a scene without a prior: orbit and hemisphere do without it, seam_aware cannot
    assert StrategyConfig(name="orbit").prior(tmp_path) is None
    with pytest.raises(CellError, match="seam_aware needs one"):
        StrategyConfig(name="seam_aware").prior(tmp_path)
    aim = aim_point_wp(tall, bounds)
    for name in ("orbit", "hemisphere"):
        strategy = StrategyConfig(name=name, n_views=12).strategy(None, aim)
        for view in strategy.views(T_WORLD_WP):
            assert _distance_to_ray(view.T_world_cam, T_WORLD_WP[:3, 3] + aim) < 1e-9


def test_a_branch_whose_forearm_hides_the_view_is_passed_over_for_one_that_does_not():
    """Two branches to one camera pose (orbit view at 60 deg, azimuth 0 of the ci capture): the
    first puts the forearm between the camera and the part (about a quarter of the image), the
    other sees the part; the checker takes the clear one when the share is bounded."""
    from cell.motion.reachability import ReachChecker
    from cell.sim.camera_tool import CameraSpec
    from cell.sim.scene import load_cell

    cell = load_cell(DEFAULT_SCENE, CameraSpec(960, 540, 66.0))
    checker = ReachChecker(cell)
    hiding = np.array([2.5, -1.64, 2.339, 0.431, -1.876, 2.137])
    assert checker.arm_in_view(hiding) > 0.15
    T_world_cam = checker.kin.forward(hiding)
    rng = np.random.default_rng(0)
    anyway = checker.check(T_world_cam, hiding, rng)
    assert anyway.reachable and np.abs(anyway.q - hiding).max() < 1e-6  # unbounded: the nearest branch
    clear = checker.check(T_world_cam, hiding, rng, max_arm_in_view=0.05)
    assert clear.reachable and checker.arm_in_view(clear.q) <= 0.05
    T_clear = checker.kin.forward(clear.q)  # the same camera centre and optical axis; the roll is free
    assert np.abs(T_clear[:3, [2, 3]] - T_world_cam[:3, [2, 3]]).max() < 1e-4
    with pytest.raises(CellError, match="max_arm_in_view"):
        from cell.capture.config import CaptureConfig

        CaptureConfig(max_arm_in_view=1.5)


def test_stand_ins_keep_target_distance_and_up_and_step_as_documented():
    from cell.capture.viewpoints import MIN_STAND_IN_ELEVATION_DEG, STAND_IN_STEPS_DEG, View, stand_ins

    (view,) = Orbit(radii_m=(0.4,), elevations_deg=(60.0,), views_per_ring=1, azimuth_offset_deg=30.0).views(T_WORLD_WP)
    target = T_WORLD_WP[:3, 3] + np.array(Orbit().target_wp_m)
    assert np.allclose(view.target_world_m, target)
    others = stand_ins(view)
    assert len(others) == len(STAND_IN_STEPS_DEG)
    for other, (d_azimuth, d_elevation) in zip(others, STAND_IN_STEPS_DEG):
        offset = other.T_world_cam[:3, 3] - target
        assert np.linalg.norm(offset) == pytest.approx(0.4) and _distance_to_ray(other.T_world_cam, target) < 1e-9
        assert np.degrees(np.arcsin(offset[2] / 0.4)) == pytest.approx(60.0 + d_elevation)
        assert np.degrees(np.arctan2(offset[1], offset[0])) == pytest.approx(30.0 + d_azimuth)
        assert other.T_world_cam[:3, 1] @ [0, 0, 1] < 0  # the image's +y points down the world, as the view's
    low_ring = Orbit(radii_m=(0.4,), elevations_deg=(MIN_STAND_IN_ELEVATION_DEG + 5.0,), views_per_ring=1)
    (low,) = low_ring.views(T_WORLD_WP)
    assert len(stand_ins(low)) == len(STAND_IN_STEPS_DEG) - 1  # none below the floor
    assert stand_ins(View("given", view.T_world_cam)) == []  # a pose not aimed at a point has none


@pytest.mark.slow
def test_a_view_the_robot_cannot_take_is_taken_by_a_stand_in(tmp_path, monkeypatch):
    """The first view of a four-view orbit refused by the checker: a stand-in is reached in its
    place, its record says for which view and why, and the other views are as planned."""
    from dataclasses import replace

    from cell.capture.config import CAPTURE_PRESETS, StrategyConfig
    from cell.capture.session import CaptureSession, ViewRecord
    from cell.motion.reachability import Reach, ReachChecker

    config = replace(CAPTURE_PRESETS["ci"], strategy=StrategyConfig(n_views=4, elevations_deg=(50.0,)),
                     scene=DEFAULT_SCENE)
    session = CaptureSession(config, tmp_path / "out")
    views = session.plan_views()
    planned = [v.T_world_cam.copy() for v in views]
    refused = planned[0]
    check = ReachChecker.check

    def refusing(self, T_world_cam, *args, **kwargs):
        if np.allclose(T_world_cam, refused):
            return Reach(False, None, "out of reach (test)")
        return check(self, T_world_cam, *args, **kwargs)

    monkeypatch.setattr(ReachChecker, "check", refusing)
    records = [ViewRecord(v.name) for v in views]
    reached = session.reach(views, records)
    assert 0 in reached and records[0].name.startswith(views[0].name.split("_stand_in")[0] + "_stand_in")
    assert "stands in for" in records[0].reason and "out of reach (test)" in records[0].reason
    assert not np.allclose(views[0].T_world_cam, refused)
    assert all(np.allclose(views[i].T_world_cam, planned[i]) for i in range(1, 4))


@pytest.mark.slow
def test_a_stereo_partner_the_robot_cannot_take_on_the_right_is_taken_on_the_left(tmp_path, monkeypatch):
    from dataclasses import replace

    from cell.capture.config import CAPTURE_PRESETS, StrategyConfig
    from cell.capture.session import CaptureSession, ViewRecord
    from cell.motion.reachability import Reach, ReachChecker

    config = replace(CAPTURE_PRESETS["ci"], strategy=StrategyConfig(n_views=3, elevations_deg=(50.0,),
                                                                    stereo_baseline_m=0.04), scene=DEFAULT_SCENE)
    session = CaptureSession(config, tmp_path / "out")
    views = session.plan_views()
    check = ReachChecker.check
    partner_tries = []

    def refusing_the_right(self, T_world_cam, *args, **kwargs):
        if kwargs.get("ik") is None:  # a planned view (a partner's keeps its orientation)
            partner_tries.clear()
            return check(self, T_world_cam, *args, **kwargs)
        partner_tries.append(T_world_cam)
        if len(partner_tries) == 1:
            return Reach(False, None, "out of reach (test)")
        return check(self, T_world_cam, *args, **kwargs)

    monkeypatch.setattr(ReachChecker, "check", refusing_the_right)
    records = [ViewRecord(v.name) for v in views]
    reached = session.reach(views, records)
    partners = list(range(3, len(views)))
    assert len(partners) == 3 and all(records[k].name.endswith("_pair_left") for k in partners)
    for k in partners:
        if k in reached:
            T_view = session._checker.kin.forward(reached[k - 3])
            assert np.allclose(views[k].T_world_cam[:3, 3], T_view[:3, 3] - 0.04 * T_view[:3, 0], atol=1e-9)
    assert any(k in reached for k in partners)
