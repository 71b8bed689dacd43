"""Whether the arm can take the camera to a view: IK, joint limits, clearance from everything
else, and a view the arm itself does not hide."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cell.motion.ik import IKOptions, distinct_converged, solve_ik_all
from cell.motion.kinematics import ArmKinematics
from cell.sensors.scanner import RAY_GROUPS
from cell.sim.camera_tool import OPTICAL_SITE
from cell.sim.scene import Cell

TOOL_BODY_PREFIXES = ("camera_tool/", "scanner_tool/")  # the tools on the flange move with the arm


@dataclass(frozen=True)
class Reach:
    """Outcome for one view. q: joint angles (rad) when reachable; reason: why not, else ''."""

    reachable: bool
    q: np.ndarray | None
    reason: str = ""
    clearance_m: float = np.inf


VIEW_RAY_GRID = (9, 16)
"""Rows and columns of the lines of sight, evenly over the image, that arm_in_view casts."""
VIEW_RAY_CUTOFF_M = 5.0
"""Lines of sight end this far from the camera (MuJoCo culls geoms beyond it)."""
PATH_HORIZON_M = 0.10
"""How far path_clearance measures the distance to the cell: its steps grow with it."""
PROBE_WITHIN = 4.0
"""path_clearance looks ahead where the clearance falls within this many times the one asked for."""
FAR_MOVE_SHARE = 0.5
"""From a sample at least FAR_WITHIN times the clearance asked from the cell, the next lies where
no point of the arm can have moved more than this share of its clearance (a quarter nearer): the
bound between the two then stays above half that clearance (the arm's speed bound changing little
over a step), twice the one asked. The ci capture's lines from the safe pose took 15 477 -> 10 550
queries, with the same verdicts, captured poses and scan trajectory byte for byte."""
FAR_WITHIN = 4.0


class ReachChecker:
    """IK plus a clearance check between the arm and tool geoms and the rest of the cell.

    Clearance is measured with ``mj_geomDistance`` between collision geoms, so the safety
    margin does not alter the simulated contacts.
    """

    def __init__(self, cell: Cell, margin_m: float = 0.01, ik: IKOptions = IKOptions()):
        self.cell, self.margin_m, self.ik = cell, margin_m, ik
        self.kin = ArmKinematics.from_cell(cell)
        self.lower, self.upper = cell.joint_limits()
        self.data = mujoco.MjData(cell.model)
        model = cell.model
        # moving parts of the arm and tool; the base is welded to the world and never moves
        own = {i for i in range(model.nbody) if model.body(i).name.startswith((cell.robot_prefix, *TOOL_BODY_PREFIXES))
               and model.body_weldid[i] != 0}
        collides = [i for i in range(model.ngeom) if model.geom_contype[i] or model.geom_conaffinity[i]]
        excluded = {frozenset((int(s >> 16), int(s & 0xFFFF))) for s in model.exclude_signature}
        self._pairs = []
        for i, a in enumerate(collides):
            for b in collides[i + 1:]:
                ba, bb = model.geom_bodyid[a], model.geom_bodyid[b]
                if (ba in own or bb in own) and self._mujoco_would_collide(a, b, excluded):
                    self._pairs.append((a, b))
        self._pair_names = [" - ".join(model.geom(g).name or model.body(model.geom_bodyid[g]).name for g in pair)
                            for pair in self._pairs]
        # for the bounding-box test that leaves out pairs farther apart than a query's horizon
        self._pair_geoms = np.array(self._pairs, dtype=int).reshape(-1, 2)
        self._box_geoms, self._pair_boxes = np.unique(self._pair_geoms, return_inverse=True)
        self._pair_boxes = self._pair_boxes.reshape(-1, 2)
        self._box_local = model.geom_aabb.reshape(-1, 6)[self._box_geoms]
        # a plane has no box of finite size: its pairs are always measured
        plane = model.geom_type[self._pair_geoms] == mujoco.mjtGeom.mjGEOM_PLANE
        self._always = plane.any(axis=1)
        # for arm_in_view: the bodies that count as the arm, and the camera's own (rays start inside it)
        self._own_bodies = np.array(sorted(own))
        self._camera_body = int(model.site_bodyid[model.site(OPTICAL_SITE).id])
        self._camera_rays = _image_rays(cell) if cell.camera is not None else None
        # for the bound on how fast the arm's geoms move: each arm joint and the geoms it carries
        self._joints = np.array([int(np.flatnonzero(model.jnt_qposadr == adr)[0]) for adr in cell.qpos_indices])
        self._moving = np.array(sorted({g for pair in self._pairs for g in pair if model.geom_bodyid[g] in own}))

        def carried_by(joint: int, geom: int) -> bool:
            body, joint_body = int(model.geom_bodyid[geom]), int(model.jnt_bodyid[joint])
            while body != 0 and body != joint_body:
                body = int(model.body_parentid[body])
            return body == joint_body

        self._carried = np.array([[carried_by(j, g) for g in self._moving] for j in self._joints])
        self._moving_rbound = model.geom_rbound[self._moving]

    def _mujoco_would_collide(self, a: int, b: int, excluded: set) -> bool:
        """MuJoCo's own pair filter: contype/conaffinity bits, welded bodies, parent-child, excludes."""
        m = self.cell.model
        if not (m.geom_contype[a] & m.geom_conaffinity[b] or m.geom_contype[b] & m.geom_conaffinity[a]):
            return False
        wa, wb = m.body_weldid[m.geom_bodyid[a]], m.body_weldid[m.geom_bodyid[b]]
        if wa == wb:
            return False
        pa, pb = m.body_weldid[m.body_parentid[wa]], m.body_weldid[m.body_parentid[wb]]
        if (pa == wb and wb != 0) or (pb == wa and wa != 0):
            return False
        return frozenset((int(m.geom_bodyid[a]), int(m.geom_bodyid[b]))) not in excluded

    def clearance(self, q: np.ndarray, horizon_m: float | None = None) -> tuple[float, str]:
        """Smallest distance (m) from the arm and tool to the cell or to themselves, and the pair;
        distances beyond horizon_m (default: the margin) count as horizon_m. Only pairs whose
        world-aligned bounding boxes lie closer than that are measured (``mj_geomDistance``): the
        boxes' gap is a lower bound on the geoms' distance, so the result is the smallest
        distance over all pairs (the ci capture's queries measured an eighth of the pairs, in
        less than half the time)."""
        if not self._pairs:
            return np.inf, ""
        model, data = self.cell.model, self.data
        data.qpos[self.cell.qpos_indices] = q
        mujoco.mj_kinematics(model, data)
        horizon = self.margin_m if horizon_m is None else horizon_m
        gap = self._box_gaps_m()
        near = np.flatnonzero((gap < horizon) | self._always)
        best, best_pair = horizon, int(near[0]) if len(near) else int(np.argmin(gap))
        fromto = np.zeros(6)
        for k in near.tolist():
            a, b = self._pairs[k]
            d = mujoco.mj_geomDistance(model, data, a, b, horizon, fromto)
            if d < best:
                best, best_pair = d, k
        return best, self._pair_names[best_pair]

    def _box_gaps_m(self) -> np.ndarray:
        """Per pair, the gap between the world-aligned boxes round the two geoms' own bounding
        boxes, at the configuration last put in ``self.data`` (0 where they overlap)."""
        data = self.data
        R = data.geom_xmat[self._box_geoms].reshape(-1, 3, 3)
        centre = data.geom_xpos[self._box_geoms] + np.einsum("gij,gj->gi", R, self._box_local[:, :3])
        half = np.einsum("gij,gj->gi", np.abs(R), self._box_local[:, 3:])
        a, b = self._pair_boxes[:, 0], self._pair_boxes[:, 1]
        apart = np.maximum(np.abs(centre[a] - centre[b]) - half[a] - half[b], 0.0)
        return np.sqrt(np.einsum("pk,pk->p", apart, apart))

    def arm_in_view(self, q: np.ndarray) -> float:
        """The share of the camera's image in which the arm or a tool is the nearest surface:
        a branch can reach a view with the forearm between the camera and the part."""
        model, data = self.cell.model, self.data
        data.qpos[self.cell.qpos_indices] = q
        mujoco.mj_kinematics(model, data)
        site = data.site(OPTICAL_SITE)
        rays_world = self._camera_rays @ site.xmat.reshape(3, 3).T
        n = len(rays_world)
        geom, dist = np.full(n, -1, np.int32), np.full(n, -1.0)
        mujoco.mj_multiRay(model, data, site.xpos.copy(), rays_world.ravel(), RAY_GROUPS, 1, self._camera_body, geom,
                           dist, None, n, VIEW_RAY_CUTOFF_M)
        hit = geom >= 0
        return float(np.isin(model.geom_bodyid[geom[hit]], self._own_bodies).sum() / n)

    def _sweep_speed_m(self, dq: np.ndarray) -> float:
        """A bound on how far any point of the arm's and tools' collision geoms moves per unit of
        the line parameter along joint direction dq, at the configuration last put in
        ``self.data``: the sum over joints of |dq_j| times the farthest reach of the geoms joint j
        carries (their bounding spheres) from its axis."""
        data = self.data
        anchor, axis = data.xanchor[self._joints], data.xaxis[self._joints]
        r = data.geom_xpos[self._moving][None, :, :] - anchor[:, None, :]
        perpendicular = r - np.einsum("jgk,jk->jg", r, axis)[..., None] * axis[:, None, :]
        reach = np.where(self._carried, np.linalg.norm(perpendicular, axis=2) + self._moving_rbound, 0.0)
        return float(np.abs(dq) @ reach.max(axis=1))

    def path_clearance(self, q_from: np.ndarray, q_to: np.ndarray, max_step_rad: float = 0.03,
                       stop_below_m: float = 0.0) -> tuple[float, str]:
        """A lower bound on the clearance along the straight joint-space line between two
        configurations; once the bound falls below stop_below_m the search ends there (a caller
        that only asks whether the line keeps that clearance has its answer), as it does where
        a configuration on the line is found closer than that (its clearance is returned then,
        see PROBE_WITHIN). Samples lie at most max_step_rad apart on every joint, and closer near
        the cell: from a sample with clearance d the next lies where no point of the arm can have
        moved more than d / 4 (d / 2 far from the cell, FAR_MOVE_SHARE; :meth:`_sweep_speed_m`).
        Between two samples the clearance falls from each by at most that move, so it stays above
        the point where the two slopes meet: half the sum of the two clearances less the move. Sampling alone at 0.02 rad let a planned motion pass 2.4 mm into
        the table between two samples 5 mm clear of it. Where a sample is less than a third beyond
        stop_below_m, the next lies closer still (the arm moving at most what it has over
        stop_below_m, and at least a thousandth of its clearance), so that a line leaving a
        configuration just beyond stop_below_m can be shown to keep it where it moves away from
        the cell: bounded from each sample alone, with a twentieth as the least move, a line
        leaving a configuration 3.04 mm from the cell (the end of a pass, on a T-joint's scan)
        kept 2.9 mm at best whatever the line, and no motion from there was found."""
        dq = q_to - q_from
        span = float(np.abs(dq).max())
        # a clearance known beyond the margin is what lets the samples spread out away from the cell
        horizon = max(self.margin_m, PATH_HORIZON_M)
        d_a, pair_a = self.clearance(q_from, horizon)
        if span == 0.0:
            return d_a, pair_a
        speed_a = self._sweep_speed_m(dq)
        worst, worst_pair = d_a, pair_a
        s = probed = 0.0
        while s < 1.0:
            if d_a <= 1e-4:  # touching: no bound below this matters to any caller
                return d_a, pair_a
            share = FAR_MOVE_SHARE if stop_below_m > 0 and d_a >= FAR_WITHIN * stop_below_m else 0.25
            move = max(min(share * d_a, d_a - stop_below_m), 0.001 * d_a)
            step = min(max_step_rad / span, move / speed_a if speed_a > 0 else np.inf, 1.0 - s)
            d_b, pair_b = self.clearance(q_from + min(s + step, 1.0) * dq, horizon)
            if stop_below_m > 0 and d_b < d_a and d_b < PROBE_WITHIN * stop_below_m:
                # closing in on stop_below_m, where the steps shrink to a thousandth of the
                # clearance: a look ahead to where the clearance, falling as it does, would be
                # half of it; a configuration there that is that close ends the search (the
                # bounds would have come down to it step by step: three quarters of the capture's
                # samples did), one that is not leaves the search as it was
                ahead = s + step + (d_b - 0.5 * stop_below_m) * step / (d_a - d_b)
                if probed < ahead < 1.0:
                    probed = ahead
                    d_ahead, pair_ahead = self.clearance(q_from + ahead * dq, horizon)
                    if d_ahead < stop_below_m:
                        return d_ahead, pair_ahead
            speed_b = self._sweep_speed_m(dq)
            sweep = max(speed_a, speed_b) * step
            bound = min(0.5 * (d_a + d_b - sweep), d_a, d_b)
            if bound < worst:
                worst, worst_pair = bound, (pair_a if d_a <= d_b else pair_b)
                if worst < stop_below_m:
                    return worst, worst_pair
            s, d_a, pair_a, speed_a = s + step, d_b, pair_b, speed_b
        return worst, worst_pair

    def check(self, T_world_cam: np.ndarray, q_reference: np.ndarray, rng: np.random.Generator,
              q_safe: np.ndarray | None = None, path_margin_m: float = 0.005, ik: IKOptions | None = None,
              max_arm_in_view: float = 1.0) -> Reach:
        """The reachable, collision-free solution nearest q_reference, or why there is none.

        With q_safe, a solution also needs a clear straight joint-space path from q_safe (the
        rest-to-rest moves are straight lines in joint space), so that any view can be reached
        through the safe pose when a direct move between two views collides. A solution whose
        arm hides more than max_arm_in_view of the camera's image (arm_in_view) is passed over.
        ik overrides the checker's IK options for this view.
        """
        solutions = solve_ik_all(self.kin, T_world_cam, q_reference, self.lower, self.upper, rng, ik or self.ik)
        if q_safe is not None and solutions[0].success:
            # a joint can often turn either way to the same angle: the way nearest the safe pose is
            # the one whose path from it is shortest
            solutions = distinct_converged(solutions + solve_ik_all(self.kin, T_world_cam, q_safe, self.lower,
                                                                    self.upper, rng, ik or self.ik), q_reference)
        if not solutions[0].success:
            return Reach(False, None, f"out of reach (IK residual {solutions[0].position_error_m * 1000:.1f} mm)")
        problems = []
        for solution in solutions:
            distance, pair = self.clearance(solution.q)
            if distance < self.margin_m:
                problems.append((distance, f"collision: {pair} at {distance * 1000:.1f} mm "
                                           f"(margin {self.margin_m * 1000:.0f} mm)"))
                continue
            if max_arm_in_view < 1.0:
                hidden = self.arm_in_view(solution.q)
                if hidden > max_arm_in_view:
                    problems.append((distance, f"the arm would hide {hidden:.0%} of the image (at most "
                                               f"{max_arm_in_view:.0%} allowed)"))
                    continue
            if q_safe is not None:
                path, path_pair = self.path_clearance(q_safe, solution.q, stop_below_m=path_margin_m)
                if path < path_margin_m:
                    problems.append((path, f"collision on the way from the safe pose: {path_pair} at "
                                           f"{path * 1000:.1f} mm"))
                    continue
            return Reach(True, solution.q, "", distance)
        distance, reason = max(problems)
        return Reach(False, None, reason, distance)


def _image_rays(cell: Cell) -> np.ndarray:
    """Unit lines of sight (n, 3) in the camera's optical frame through VIEW_RAY_GRID pixels."""
    camera = cell.camera.intrinsics()
    rows, cols = VIEW_RAY_GRID
    v, u = np.meshgrid((np.arange(rows) + 0.5) * camera.height_px / rows - 0.5,
                       (np.arange(cols) + 0.5) * camera.width_px / cols - 0.5, indexing="ij")
    rays = np.stack([(u - camera.cx_px) / camera.fx_px, (v - camera.cy_px) / camera.fy_px, np.ones_like(u)], -1)
    rays = rays.reshape(-1, 3)
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)
