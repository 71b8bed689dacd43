"""The bead's middle in laser profiles of butt and fillet welds, with noise and ripples."""

from __future__ import annotations

import numpy as np
import pytest

from weldmap.seam.profiles import find_bead, refine_seam, refine_seams


def _profile(z_of_x, noise_m=1e-5, seed=0, standoff=0.1) -> np.ndarray:
    x = np.linspace(-0.025, 0.025, 1280)
    depth = standoff - z_of_x(x) + np.random.default_rng(seed).normal(0, noise_m, len(x))
    return np.column_stack([x, np.zeros_like(x), depth])


def _butt(centre_m=0.0008, crown_m=0.002, half_width_m=0.004, ripple_m=0.0):
    def z(x):
        xi = (x - centre_m) / half_width_m
        inside = np.clip(1 - xi**2, 0, None)
        # a ripple that is not symmetric about the middle moves the highest point off it
        return crown_m * inside**0.6 + ripple_m * inside * np.cos(40 * xi + 1.0) + 0.001 * x
    return z


@pytest.mark.parametrize("ripple_m", [0.0, 0.00012])
def test_butt_weld_middle_is_found_within_a_few_hundredths_of_a_millimetre(ripple_m):
    bead = find_bead(_profile(_butt(ripple_m=ripple_m)))
    assert bead is not None
    assert bead.crown_scanner_m[0] == pytest.approx(0.0008, abs=6e-5 if ripple_m else 2e-5)
    assert 0.0018 < bead.height_m < 0.0022
    assert bead.toes_x_m[0] == pytest.approx(0.0008 - 0.004, abs=3e-4)
    assert bead.toes_x_m[1] == pytest.approx(0.0008 + 0.004, abs=3e-4)


def test_fillet_face_middle_is_found_between_two_plates():
    # a 90 degree inside corner seen along its bisector: the plates are z = |x| (z towards the
    # scanner); a bead with 6 mm legs fills it, its face the chord between the toes at
    # (+-a, a), a = 6 mm / sqrt(2), bulging 0.8 mm
    a = 0.006 / np.sqrt(2)

    def z(x):
        face = np.where(np.abs(x) < a, a + 0.0008 * np.clip(1 - (x / a) ** 2, 0, None) ** 0.6, -np.inf)
        return np.maximum(np.abs(x), face)

    bead = find_bead(_profile(z, noise_m=1e-5))
    assert bead is not None and abs(bead.crown_scanner_m[0]) < 3e-5
    assert bead.crown_scanner_m[2] == pytest.approx(0.1 - a - 0.0008, abs=3e-5)


@pytest.mark.parametrize("radii_m", [(0.03, 0.055), (0.055, 0.03)])
def test_the_middle_of_a_bead_between_curved_parents_is_found(radii_m):
    """A fillet in the saddle where a branch pipe meets its header: each parent is an arc of its
    own radius (the branch's, the header's) curving away from the scanner, the inside corner opens
    to 110 degrees, the bead's face bulges 0.9 mm over the chord between its toes. Straight lines
    fitted to the arcs miss the bead or put its middle towards the tighter arc; the parents'
    curvature is read instead."""
    slope = 1 / np.tan(np.radians(110) / 2)  # each parent rises from the corner at this slope

    def parent(x):
        radius = np.where(x < 0, radii_m[0], radii_m[1])
        return slope * np.abs(x) - x**2 / (2 * radius)

    toes = np.array([-0.0045, 0.0045])
    base_z = parent(toes)  # the face's base: the straight line between the toes on the parents

    def z(x):
        inside = (x > toes[0]) & (x < toes[1])
        bulge = 0.0009 * np.clip(1 - (x / 0.0045) ** 2, 0, None) ** 0.6
        face = np.where(inside, np.interp(x, toes, base_z) + bulge, -np.inf)
        return np.maximum(parent(x), face)

    bead = find_bead(_profile(z, noise_m=1e-5))
    assert bead is not None
    assert abs(bead.crown_scanner_m[0]) < 1e-4
    crown_z = np.interp(bead.crown_scanner_m[0], toes, base_z) + 0.0009
    assert bead.crown_scanner_m[2] == pytest.approx(0.1 - crown_z, abs=1e-4)


def _corner_seen_off_its_bisector(left_slope, right_slope, corner_x_m, edge_x_m):
    """An inside corner seen from one side, as the laser sees a pipe standing on a plate: the plate
    rising to the left at left_slope, the wall to the right at right_slope, meeting at corner_x_m;
    a bead with 6 mm legs, its face bulging 0.8 mm over the chord of its toes; where edge_x_m is
    given the plate ends there and the line drops 12 mm to the table. Returns z(x) and the chord's
    middle along x."""
    legs = [np.array([-1.0, -left_slope]), np.array([1.0, right_slope])]
    toe_left, toe_right = (np.array([corner_x_m, 0.0]) + 0.006 * d / np.linalg.norm(d) for d in legs)

    def z(x):
        t = (x - toe_left[0]) / (toe_right[0] - toe_left[0])
        face = np.where((t > 0) & (t < 1), toe_left[1] + t * (toe_right[1] - toe_left[1]) + 0.0008 * np.sin(np.pi * t),
                        -np.inf)
        parents = np.where(x < corner_x_m, left_slope, right_slope) * (x - corner_x_m)
        surface = np.maximum(parents, face)
        return surface if edge_x_m is None else np.where(x < edge_x_m, -0.012, surface)

    return z, (toe_left[0] + toe_right[0]) / 2


@pytest.mark.parametrize("edge_x_m", [None, -0.011])
@pytest.mark.parametrize("right_slope, corner_x_m", [(1.8, 0.0), (4.0, 0.002)])
def test_a_corner_seen_from_one_side_is_no_step_and_a_plate_edge_beyond_it_does_not_move_the_middle(
        right_slope, corner_x_m, edge_x_m):
    """Corners opening 97 and 84 degrees; with the steep wall the parents meet the line's middle
    9 mm apart in depth, as a lap joint's step does, yet they are 98 degrees from parallel. Past
    the plate's edge the line runs on the table, a surface the plate's fit must not take in."""
    z, chord_middle_x_m = _corner_seen_off_its_bisector(-0.4, right_slope, corner_x_m, edge_x_m)
    bead = find_bead(_profile(z))
    assert bead is not None and not bead.on_step
    assert bead.crown_scanner_m[0] == pytest.approx(chord_middle_x_m, abs=4e-4)
    assert bead.crown_scanner_m[2] == pytest.approx(0.1 - z(np.array([bead.crown_scanner_m[0]]))[0], abs=5e-5)


def _outside_corner(meander_m: float):
    """Plates meeting in a right-angled convex edge at x = 0, seen along its bisector (z towards the
    scanner, the faces z = -|x|), and a bead over it as the scenes build one: its toes 4 mm down the
    faces, each moved by the meander (one out, the other in), the face a quadratic through the toes
    and a crown 1.8 mm above the edge. Returns z(x) and the crown's x."""
    down_left, down_right = np.array([-1.0, -1.0]) / np.sqrt(2), np.array([1.0, -1.0]) / np.sqrt(2)
    toe_left, toe_right = (0.004 + meander_m) * down_left, (0.004 - meander_m) * down_right
    chord_middle = 0.5 * (toe_left + toe_right)
    crown = np.array([chord_middle[0], 0.0018])
    f = np.linspace(0, 1, 400)[:, None]
    face = (1 - f) ** 2 * toe_left + 2 * f * (1 - f) * (2 * crown - chord_middle) + f**2 * toe_right
    outline = np.vstack([0.04 * down_left, face, 0.04 * down_right])
    return (lambda x: np.interp(x, outline[:, 0], outline[:, 1])), crown[0]


@pytest.mark.parametrize("meander_m", [0.0, 0.0003])
def test_a_bead_on_an_outside_corner_is_centred_where_its_meander_moves_it(meander_m):
    """Heights above the part's surface, not above both faces carried past the edge: that wedge is
    anchored to the edge, its middle follows the meander by a third (0.15 mm off at 0.3 mm); the
    whole cap's lopsided by the toes' heights, 0.07 mm. With a hole in one flank the wedge's reading
    is the fallback."""
    z, crown_x = _outside_corner(meander_m)
    profile = _profile(z)
    bead = find_bead(profile)
    assert bead is not None and not bead.on_step
    assert bead.crown_scanner_m[0] == pytest.approx(crown_x, abs=1e-4)
    assert bead.toes_x_m[1] - bead.toes_x_m[0] > 0.005  # toe to toe down both faces
    holed = profile.copy()
    holed[(profile[:, 0] > -0.0026) & (profile[:, 0] < -0.0018)] = np.nan  # 0.8 mm of the left flank
    fallback = find_bead(holed)
    assert fallback is not None and abs(fallback.crown_scanner_m[0]) < 1e-4  # anchored to the edge
    assert fallback.crown_scanner_m[0] == pytest.approx(crown_x, abs=2e-4)


def _lap(x):
    """A lap joint seen from above: the lower plate (z = 0), the upper plate's 6 mm edge at x = 2 mm,
    a fillet with 5 mm legs in the corner, its face bulging 0.5 mm over the chord of its toes."""
    t = np.clip((x + 0.003) / 0.005, 0, 1)  # along the face, from the lower toe to the upper one
    face = 0.005 * t + 0.0005 * np.sin(np.pi * t)
    return np.where(x < -0.003, 0.0, np.where(x < 0.002, face, 0.006))


def test_the_bead_of_a_lap_joint_is_found_on_the_step():
    bead = find_bead(_profile(_lap))
    assert bead is not None and bead.on_step
    # halfway along the face between the toes (-3, 0) and (2, 6) mm: about (-0.3, 3.1) mm
    assert bead.crown_scanner_m[0] == pytest.approx(-0.0003, abs=5e-4)
    assert 0.1 - bead.crown_scanner_m[2] == pytest.approx(0.0031, abs=5e-4)


def test_a_lap_joints_seam_is_on_the_corners_bisector_where_the_laser_sees_the_bare_edge_above_the_bead():
    """The upper plate (6 mm thick, its edge at x = 2 mm) on the lower one (z = 0), a bead with
    legs of 6 mm on the lower plate and 4 mm up the edge, bulging 0.8 mm along the corner's
    bisector from the middle of its toes' chord; the scanner turned 25 deg towards the lower side
    sees the edge's bare 2 mm above the bead, which belongs to neither plate nor to the bead."""
    lower_toe, edge_toe = np.array([-0.004, 0.0]), np.array([0.002, 0.004])
    bisector = np.array([-1.0, 1.0]) / np.sqrt(2)
    crown = 0.5 * (lower_toe + edge_toe) + 0.0008 * bisector
    f = np.linspace(0, 1, 400)[:, None]
    face = (1 - f) ** 2 * lower_toe + 2 * f * (1 - f) * (2 * crown - 0.5 * (lower_toe + edge_toe)) + f**2 * edge_toe
    outline = np.vstack([[-0.04, 0.0], face, [0.002, 0.006], [0.04, 0.006]])  # (x, z), z towards the scanner
    turn = np.radians(25)
    rotation = np.array([[np.cos(turn), np.sin(turn)], [-np.sin(turn), np.cos(turn)]])
    seen = outline @ rotation.T
    bead = find_bead(_profile(lambda x: np.interp(x, seen[:, 0], seen[:, 1])))
    assert bead is not None and bead.on_step
    expected = rotation @ crown
    # the toes are read where the bead stands toe_height_m above the plates, which moves the
    # chord's middle by under 0.1 mm; the middle of the chord up to the edge's corner lies 0.75 mm off
    assert bead.crown_scanner_m[0] == pytest.approx(expected[0], abs=1e-4)
    assert 0.1 - bead.crown_scanner_m[2] == pytest.approx(expected[1], abs=1e-4)


def _pipe_on_a_plate(plate_reach_m: float) -> np.ndarray:
    """A pipe's wall standing on a plate that reaches plate_reach_m beyond it (9.4 mm thick, on the
    table), a fillet with 8 mm legs bulging 0.8 mm along the corner's bisector, seen along that
    bisector (the line's x = (r - h) / sqrt 2, z = (r + h) / sqrt 2 towards the scanner, with r
    out from the wall and h up from the plate's top)."""
    wall_toe, plate_toe = np.array([0.0, 0.008]), np.array([0.008, 0.0])
    chord_middle = 0.5 * (wall_toe + plate_toe)
    control = 2 * (chord_middle + 0.0008 * np.array([1.0, 1.0]) / np.sqrt(2)) - chord_middle
    f = np.linspace(0, 1, 400)[:, None]
    face = (1 - f) ** 2 * wall_toe + 2 * f * (1 - f) * control + f**2 * plate_toe
    outline = np.vstack([[0.0, 0.04], face, [plate_reach_m, 0.0], [plate_reach_m, -0.0094], [0.06, -0.0094]])
    seen = np.column_stack([outline[:, 0] - outline[:, 1], outline[:, 0] + outline[:, 1]]) / np.sqrt(2)
    return _profile(lambda x: np.interp(x, seen[:, 0], seen[:, 1]))


def test_a_fillet_next_to_a_plates_edge_reads_as_a_step_and_as_the_corner_it_is():
    """The plate reaching 10 mm beyond the pipe shows 2 mm of its top beyond the fillet: the surface
    fitted on that side is the plate's edge face, parallel to the wall and 14 mm from it in depth,
    as a lap joint's plates are. Read as the corner's, the bead's middle is the face's crown on the
    bisector; in a scan whose other profiles see a wide plate, those profiles are kept."""
    crown_z = 0.008 / np.sqrt(2) + 0.0008
    small = find_bead(_pipe_on_a_plate(0.010))
    assert small is not None and small.on_step and small.as_corner is not None
    assert small.as_corner.crown_scanner_m[0] == pytest.approx(0.0, abs=1e-4)
    assert 0.1 - small.as_corner.crown_scanner_m[2] == pytest.approx(crown_z, abs=1e-4)
    wide = find_bead(_pipe_on_a_plate(0.05))
    assert wide is not None and not wide.on_step
    T = np.eye(4)
    seam = refine_seam([(_pipe_on_a_plate(0.010), T)] * 4 + [(_pipe_on_a_plate(0.05), T)] * 6)
    assert len(seam) == 10 and np.allclose(seam[:4], small.as_corner.crown_scanner_m)


def test_a_fillet_is_centred_wherever_the_plates_edge_lies_beyond_it():
    """Plates reaching 10-20 mm beyond the pipe put the plate's edge 0-8 mm beyond side_m along the
    line: the side's fit must stay on the plate's top (or, with none of it beyond side_m, read the
    step's bead as the corner's) and not bend into the edge face."""
    crown_z = 0.008 / np.sqrt(2) + 0.0008
    for reach_m in np.arange(0.010, 0.0201, 0.001):
        bead = find_bead(_pipe_on_a_plate(reach_m))
        bead = bead.as_corner if bead is not None and bead.on_step else bead
        assert bead is not None, reach_m
        assert bead.crown_scanner_m[0] == pytest.approx(0.0, abs=5e-5), reach_m
        assert 0.1 - bead.crown_scanner_m[2] == pytest.approx(crown_z, abs=5e-5), reach_m


def test_a_bead_far_from_where_the_plan_put_the_seam_along_the_laser_is_left_out():
    """The plan puts the seam at the standoff (0.1 m here): a bead 6 mm nearer is something else."""
    T = np.eye(4)
    at_seam = [(_profile(_butt(), seed=k), T) for k in range(8)]
    nearer = [(_profile(_butt(), seed=k, standoff=0.094), T) for k in range(3)]
    assert len(refine_seam(at_seam + nearer, standoff_m=0.1)) == 8
    assert len(refine_seam(at_seam + nearer)) == 11  # no standoff given: nothing to tell them by


def test_each_seam_is_refined_against_its_own_typical_bead():
    """Two welds of one part: butt beads 6 mm wide, and 11 mm wide (wider than the scan's median
    by more than half of it). Together the wide ones are read as the line crossing something else;
    refined seam by seam, every profile stands."""
    T = np.eye(4)
    narrow = [(_profile(_butt(half_width_m=0.003), seed=k), T) for k in range(8)]
    wide = [(_profile(_butt(half_width_m=0.0055), seed=k), T) for k in range(4)]
    assert len(refine_seam(narrow + wide)) == 8
    assert len(refine_seams(narrow + wide, [0] * 8 + [1] * 4)) == 12
    with pytest.raises(ValueError, match="one per profile"):
        refine_seams(narrow, [0] * 7)


def test_a_few_step_profiles_in_a_scan_of_another_joint_are_left_out():
    T = np.eye(4)
    butt = [(_profile(_butt(), seed=k), T) for k in range(8)]
    assert len(refine_seam(butt + [(_profile(_lap, seed=9), T)] * 2)) == len(refine_seam(butt)) == 8
    assert len(refine_seam([(_profile(_lap, seed=k), T) for k in range(6)])) == 6


def test_flat_steel_and_one_sided_profiles_have_no_bead():
    assert find_bead(_profile(lambda x: 0.001 * x)) is None
    half = _profile(_butt())
    half[half[:, 0] > 0.005] = np.nan  # the line runs off an edge on one side
    assert find_bead(half) is None


def test_refined_seam_is_in_the_marker_frame():
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    (point,) = refine_seam([(_profile(_butt(), noise_m=0.0), T)])
    assert np.allclose(point, [0.1 + 0.0008, 0.2, 0.3 + 0.1 - 0.002 - 0.001 * 0.0008], atol=2e-5)


def test_a_profile_whose_bead_is_far_wider_than_the_others_is_left_out():
    T = np.eye(4)
    normal = [(_profile(_butt(half_width_m=0.003), seed=k), T) for k in range(5)]  # 6 mm toe to toe
    odd = (_profile(_butt(half_width_m=0.005, centre_m=0.0), seed=9), T)  # 10 mm
    refined = refine_seam(normal + [odd])
    assert len(refined) == 5 and np.allclose(refined[:, 0], 0.0008, atol=3e-5)


def test_a_bead_with_a_flank_in_shadow_is_not_read():
    profile = _profile(_butt())
    # the far flank hidden from the scanner's camera: 1.5 mm of it missing
    profile[(profile[:, 0] > 0.0015) & (profile[:, 0] < 0.003)] = np.nan
    assert find_bead(_profile(_butt())) is not None
    assert find_bead(profile) is None


@pytest.mark.parametrize("cliff_x_m", [0.0022, 0.0046])
def test_a_bead_whose_foot_drops_out_of_sight_is_not_read(cliff_x_m):
    """Beyond the cliff the line sees a surface 1.5 mm deeper (the table by a lying tube): the far
    flank's foot is hidden though the samples follow each other closely across the profile, and
    what is left of the bead (its middle leaning away from the cliff) is no seam point."""
    bead = _butt()
    profile = _profile(lambda x: np.where(x < cliff_x_m, bead(x), 0.001 * x - 0.0015))
    assert find_bead(_profile(bead)) is not None
    assert find_bead(profile) is None


def test_a_profile_whose_bead_is_far_lower_than_the_others_is_left_out():
    T = np.eye(4)
    normal = [(_profile(_butt(crown_m=0.002 + 0.0001 * (k - 2)), seed=k), T) for k in range(5)]  # +-10 %
    cut = (_profile(_butt(crown_m=0.0011, centre_m=0.0003), seed=9), T)  # half hidden: 1.1 mm of 2 mm
    refined = refine_seam(normal + [cut])
    assert len(refined) == 5 and np.allclose(refined[:, 0], 0.0008, atol=3e-5)


def test_a_parent_curving_tightly_beyond_the_bead_is_followed_as_a_curve():
    """A parent rising steeply from the bead and curving as it goes (the wall of a branch pipe that
    the line cuts obliquely: a 30 mm arc, its slope 1 at 7 mm from the middle, 0.3 at 20 mm): lines
    fitted outwards from 7 mm leave it within 8 mm, the span a parabola needs, and a line carried to
    the bead's toe misses the surface there by a millimetre; the parabola followed from the first
    stretch on, its samples judged square to the fit (the wall is steep), keeps within 0.3 mm of it
    2 mm short of where the fit begins."""
    from weldmap.seam.profiles import MIN_CURVE_SPAN_M, _side_surface

    x = np.linspace(0.0, 0.02, 520)

    def wall(x):
        return np.sqrt(0.03**2 - (0.028 - x) ** 2) - np.sqrt(0.03**2 - 0.028**2)

    depth = 0.1 - wall(x) + np.random.default_rng(0).normal(0.0, 1e-5, len(x))
    surface = _side_surface(x, depth, 0.007, 1)
    assert len(surface) == 3 and 0.02 - 0.007 > MIN_CURVE_SPAN_M  # a parabola
    assert abs((0.1 - np.polyval(surface, 0.005)) - wall(0.005)) < 0.0003


def _fillet(opening_deg: float, leg_m: float = 0.006, bulge_m: float = 0.0008):
    """A fillet with legs of leg_m in an inside corner opening opening_deg, seen along its bisector,
    its face bulging bulge_m over the chord between its toes."""
    rise = np.radians(90.0 - opening_deg / 2)  # each face's from the line
    toe_x, toe_z = leg_m * np.cos(rise), leg_m * np.sin(rise)

    def z(x):
        face = np.where(np.abs(x) < toe_x, toe_z + bulge_m * np.clip(1 - (x / toe_x) ** 2, 0, None), -np.inf)
        return np.maximum(np.tan(rise) * np.abs(x), face)
    return z


def test_a_fillet_whose_corner_closes_along_the_seam_is_compared_by_its_legs():
    """A saddle's fillet, its corner opening 140 deg along most of the seam and 45 deg along the rest,
    the legs 6 mm throughout: toe to toe 10.6 and 4.3 mm, under half the seam's median where the
    corner is acute; the widths compared as legs, every profile stands."""
    wide, acute = _tilted_pass(n=36, surface=_fillet(140.0)), _tilted_pass(n=12, start_m=0.02, surface=_fillet(45.0))
    toes = [find_bead(points).toes_x_m for points, _ in (wide[0], acute[0])]
    assert toes[1][1] - toes[1][0] < 0.5 * (toes[0][1] - toes[0][0])
    refined = refine_seam(wide + acute)
    assert len(refined) == 48 and np.abs(refined[:, 0]).max() < 3e-5


def test_bead_points_off_the_seam_are_dropped_and_the_rest_kept():
    from weldmap.seam.profiles import drop_off_curve

    angle = np.linspace(0.0, np.pi, 120)  # a 52 mm radius half circle, 1.4 mm apart, two passes
    arc = np.column_stack([np.zeros_like(angle), 0.052 * np.cos(angle), 0.052 * np.sin(angle)])
    second = arc[:40] + [0.0, 0.0, -0.2]  # a second pass far away: its own run
    points = np.vstack([arc, second])
    noisy = points + np.random.default_rng(0).normal(0, 2e-5, points.shape)
    noisy[[10, 77]] += [0.0008, 0.0, 0.0]  # two profiles that caught something else, 0.8 mm off
    kept = drop_off_curve(noisy)
    assert len(kept) == len(points) - 2
    assert not any((np.linalg.norm(kept - noisy[i], axis=1) < 1e-12).any() for i in (10, 77))


def _tilted_pass(lead_deg: float = 0.0, side_deg: float = 0.0, n: int = 60, spacing_m: float = 0.0002,
                 start_m: float = 0.0, surface=None, skew_deg: float = 0.0):
    """Profiles of a weld along world y (a butt weld on the plane z = 0, or the surface z(x) given)
    from y = start_m, the laser leading lead_deg along the seam or leaning side_deg to one flank
    (turned about the seam), its line turned skew_deg from square to the seam (about the laser):
    (points_scanner, T_marker_scanner) pairs in scanning order."""
    lead, side, skew = np.radians(lead_deg), np.radians(side_deg), np.radians(skew_deg)
    z_axis = np.array([np.sin(side) * np.cos(lead), np.sin(lead), -np.cos(side) * np.cos(lead)])
    square = np.array([np.cos(side), 0.0, np.sin(side)])  # the line square to the seam
    x_axis = np.cos(skew) * square + np.sin(skew) * np.cross(z_axis, square)
    R = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    x = np.linspace(-0.025, 0.025, 1280)
    h = (surface or _butt())(x)
    out = []
    for k in range(n):
        seam_y = start_m + k * spacing_m
        origin = np.array([0.0, seam_y, 0.0]) - 0.1 * z_axis
        # surface points (x, y, h(x)) in the laser's plane, whose normal is the scanner's y axis
        y_axis = R[:, 1]
        y = origin[1] - (y_axis[0] * (x - origin[0]) + y_axis[2] * (h - origin[2])) / y_axis[1]
        world = np.column_stack([x, y, h])
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, origin
        out.append(((world - origin) @ R, T))
    return out


def _incidence(profiles):
    from weldmap.seam.profiles import laser_incidence_deg

    beads = [(find_bead(p), T) for p, T in profiles]
    crowns = np.array([T[:3, :3] @ b.crown_scanner_m + T[:3, 3] for b, T in beads])
    across = np.array([T[:3, :3] @ b.across_scanner for b, T in beads])
    return laser_incidence_deg(crowns, across, np.array([T[:3, 2] for _, T in profiles]))


@pytest.mark.parametrize("lead_deg, side_deg", [(0.0, 0.0), (30.0, 0.0), (55.0, 0.0), (65.0, 0.0), (0.0, 35.0),
                                                (0.0, 50.0), (20.0, 45.0)])
def test_the_laser_incidence_is_read_from_the_profiles_and_oblique_ones_are_left_out(lead_deg, side_deg):
    profiles = _tilted_pass(lead_deg, side_deg)
    incidence = _incidence(profiles)
    side, lead = incidence.side_deg, incidence.lead_deg
    # the parent surface slopes 1 mm per metre across the seam: 0.06 deg
    known = np.isfinite(side)
    assert known.mean() > 0.9 and np.array_equal(known, np.isfinite(lead))
    assert np.all(np.abs(side[known] - side_deg) < 0.5) and np.all(np.abs(lead[known] - lead_deg) < 0.5)
    # leading and leaning at once, the laser's plane meets the surface along a line turned from square
    trace_deg = np.degrees(np.arctan(np.tan(np.radians(lead_deg)) * np.sin(np.radians(side_deg))))
    assert np.all(np.abs(incidence.skew_deg[known] - trace_deg) < 0.5)
    # leaning to a flank shades the other; leading along the seam cuts the whole bead, up to 60 deg
    refined = refine_seam(profiles)
    assert len(refined) == (0 if side_deg > 40 or lead_deg > 60 else len(profiles))


def test_profiles_taken_while_the_scanner_turns_in_place_borrow_the_seam_direction_of_the_pass():
    # a square pass, then the scanner leaning 50 deg to a flank over its last seam point without moving on
    profiles = _tilted_pass() + _tilted_pass(side_deg=50.0, n=15, spacing_m=0.0, start_m=59 * 0.0002)
    incidence = _incidence(profiles)
    np.testing.assert_allclose(incidence.side_deg[60:], 50.0, atol=0.5)
    np.testing.assert_allclose(incidence.lead_deg[60:], 0.0, atol=0.5)
    assert len(refine_seam(profiles)) == 60


@pytest.mark.parametrize("skew_deg", [8.0, 30.0])
def test_profiles_whose_line_turned_from_square_to_the_seam_are_left_out(skew_deg):
    # a square pass, then the scanner turning its line about the laser over the pass's last seam point
    from weldmap.seam.profiles import MAX_SKEW_DEG

    profiles = _tilted_pass() + _tilted_pass(skew_deg=skew_deg, n=15, spacing_m=0.0, start_m=59 * 0.0002)
    np.testing.assert_allclose(_incidence(profiles).skew_deg[60:], skew_deg, atol=0.5)
    assert len(refine_seam(profiles)) == (60 if skew_deg > MAX_SKEW_DEG else 75)


def test_a_bead_seen_leading_along_the_seam_is_measured_as_high_as_seen_square_to_it():
    # a square pass, then the laser leading 50 deg on along the seam (it meets the 2 mm crown
    # tan(50 deg) x 2 mm behind where it meets the plane, so that pass starts that much further):
    # the oblique cut sees the bead 1 / cos(50 deg) = 1.56 times higher, its own height is the same
    square = _tilted_pass(n=60)
    leading = _tilted_pass(50.0, n=30, start_m=60 * 0.0002 + np.tan(np.radians(50.0)) * 0.002)
    seen = [find_bead(p).height_m for p, _ in (square[0], leading[0])]
    assert seen[1] / seen[0] == pytest.approx(1 / np.cos(np.radians(50.0)), rel=0.02)
    refined = refine_seam(square + leading)
    assert len(refined) == 90
    assert np.abs(refined[60:, [0, 2]] - np.median(refined[:60, [0, 2]], axis=0)).max() < 2e-5  # its crown line


@pytest.mark.parametrize("side_deg", [20.0, -35.0])
def test_a_lap_joints_profiles_leaning_past_the_step_limit_are_left_out(side_deg):
    from weldmap.seam.profiles import MAX_STEP_INCIDENCE_DEG

    profiles = _tilted_pass(side_deg=side_deg, surface=_lap)
    assert all(find_bead(p).on_step for p, _ in profiles)
    assert len(refine_seam(profiles)) == (0 if abs(side_deg) > MAX_STEP_INCIDENCE_DEG else len(profiles))


def _lap_bulging(bulge_m: float):
    """_lap's step, its face bulging bulge_m over its toes' chord (negative: lying behind it)."""
    def z(x):
        t = np.clip((x + 0.003) / 0.005, 0, 1)
        face = 0.005 * t + bulge_m * np.sin(np.pi * t)
        return np.where(x < -0.003, 0.0, np.where(x < 0.002, face, 0.006))
    return z


def test_a_lap_joints_profiles_without_the_beads_bulge_are_left_out():
    """Past the bead's end the laser sees the bare step, a crater fills the corner only in part:
    as high as a bead (the step's height is the step's), but lying behind the toes' chord."""
    bead = find_bead(_profile(_lap))
    hollow = find_bead(_profile(_lap_bulging(-0.0008)))
    assert bead.on_step and hollow.on_step and bead.bulge_m > 0.00015 and hollow.bulge_m < 0
    # leaning 20 deg, as the step's profiles that are kept do (see the step limit above)
    profiles = _tilted_pass(side_deg=20.0, n=40, surface=_lap) + _tilted_pass(
        side_deg=20.0, n=10, start_m=40 * 0.0002, surface=_lap_bulging(-0.0008))
    refined = refine_seam(profiles)
    assert len(refined) == 40 and refined[:, 1].max() < 40 * 0.0002


@pytest.mark.parametrize("degree", [1, 2])
def test_a_parent_surface_fit_recovers_the_surface_through_outliers(degree):
    """The robust fit of a side's surface (in metres, far from x = 0, as a profile's side lies)
    gives the polynomial in x itself, whatever points a bead or the table put off it."""
    from weldmap.seam.profiles import _robust_fit

    rng = np.random.default_rng(3)
    x = np.linspace(0.007, 0.025, 400)
    true = np.array([0.8, -0.03, 0.1])[-(degree + 1):]  # highest power first
    z = np.polyval(true, x) + rng.normal(0.0, 1e-6, len(x))
    z[rng.choice(len(x), 40, replace=False)] += 0.002  # a tenth of the samples 2 mm off
    coef = _robust_fit(x, z, degree)
    assert len(coef) == degree + 1
    assert np.abs(np.polyval(coef, x) - np.polyval(true, x)).max() < 1e-6


def test_beads_given_for_other_profiles_than_the_seams_are_refused():
    profiles = [(_profile(_butt(), seed=k), np.eye(4)) for k in range(3)]
    with pytest.raises(ValueError, match="2 beads given for 3 profiles"):
        refine_seam(profiles, beads=[None, None])
