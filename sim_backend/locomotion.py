"""Stand-in for Spot's built-in locomotion (the SDK local planner) in the sim.

Not a gait: the base is moved **kinematically** along a straight SE2 path to the goal in small
increments (one per internal tick), with Spot-like timing: a start-up delay before the first
step, then a trapezoidal speed profile (``max_speed_m_s`` capped at 0.5 m/s, 0.5 m/s²; yaw
0.6 rad/s, 1 rad/s²), then a settling time. Like Spot's local planner it stops *near* its goal:
each walk draws a stop error (uniform ± ``walk_goal_error`` m in x and y, ± deg in yaw), and the
goal is tracked in the robot's (drifting) odometry, never in the true pose. At each
increment the legs keep the standing stance: every foot is put on the terrain found below its
nominal position by ``mj_ray`` (stairs included), slid fore/aft to keep the sphere off tread
edges, the body is set at the standing height above the mean foot height and pitched with the
terrain, and the joints come from IK. A foot landing on a movable object, or the robot touching
one (a contact the walk started in, e.g. a pushed object against a leg, may be stepped out of but
not deepened), ends the walk FAILED ("blocked by an obstacle") with the robot left at its last
free pose.
At the goal the standing robot is handed back to physics and the standing controller, and the
walk is DONE after a settling time. Used only for navigation, never during manipulation.

The walker sees the robot through :class:`WalkerPlant`, a narrow interface of the sim robot.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Protocol

import mujoco
import numpy as np

from hal.types import FloatArray, WalkGoal, WalkState, WalkStatus
from sim_backend.kinematics import PlantKinematics
from sim_backend.spot_model import FOOT_RADIUS_M, STANDING_JOINTS, standing_body_height

log = logging.getLogger(__name__)

ROBOT_GEOM_GROUP = 1  # spot.xml puts every robot geom in group 1; terrain rays skip it
EDGE_MARGIN_M = 0.06  # foot centre at least this far (along the walk) from a height step
FLAT_TOL_M = 0.005
SHIFTS_M = (0.0, 0.03, -0.03, 0.06, -0.06, 0.09, -0.09, 0.12, -0.12)
#: the body pitches with the terrain up to this (34°): on 37–41° stairs (generated rises up to 0.22 m on
#: 0.25 m runs) the hind feet may stand three treads below the front ones, and a 26° cap left a hind
#: leg 8.7 cm short of its tread
MAX_PITCH_RAD = 0.6
MAX_SPEED_M_S = 0.5  # Spot's local planner's default speed cap for short moves
ACCEL_M_S2 = 0.5
YAW_ACCEL_RAD_S2 = 1.0
STARTUP_S = 0.4  # from the command to the first step
#: a contact with an object the walk started in blocks it only once this much deeper (m)
DEEPEN_TOL_M = 0.005


class WalkerPlant(Protocol):
    """What the walker may use of the sim robot: the model it places kinematically, the
    robot's own kinematics (nominal), its odometry, and the stand it hands back to."""

    model: mujoco.MjModel
    data: mujoco.MjData
    kin: PlantKinematics
    q_lower: FloatArray
    q_upper: FloatArray
    base_body_id: int
    foot_site_ids: list[int]

    def true_body_pose(self) -> FloatArray: ...

    def odom_T_world(self) -> FloatArray: ...

    def joint_positions(self) -> FloatArray: ...

    def base_height(self) -> float: ...

    def set_stance(self, centre: FloatArray, quat: FloatArray, joints: FloatArray) -> None: ...

    def home_joints(self) -> FloatArray: ...

    def set_home(self, home: FloatArray) -> None: ...

    def finish_walk(self, status: WalkStatus) -> None: ...


def trapezoid_time(length: float, speed: float, accel: float) -> float:
    """Duration of a rest-to-rest move of ``length`` with speed and acceleration caps."""
    if length <= 0:
        return 0.0
    if length <= speed * speed / accel:  # triangular: never reaches the cap
        return 2.0 * math.sqrt(length / accel)
    return length / speed + speed / accel


def trapezoid_progress(t: float, duration: float, speed: float, accel: float, length: float) -> float:
    """Fraction (0..1) of a trapezoidal rest-to-rest move of ``length`` done at time ``t``."""
    if duration <= 0 or length <= 0 or t >= duration:
        return 1.0
    if t <= 0:
        return 0.0
    t_a = min(duration / 2.0, speed / accel)
    v = accel * t_a
    if t < t_a:
        x = 0.5 * accel * t * t
    elif t <= duration - t_a:
        x = 0.5 * accel * t_a * t_a + v * (t - t_a)
    else:
        r = duration - t
        x = length - 0.5 * accel * r * r
    return float(np.clip(x / length, 0.0, 1.0))


def _quat_yaw_pitch(yaw: float, pitch: float) -> FloatArray:
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch); pitch > 0 lowers the nose (Spot convention)."""
    qz = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])
    qy = np.array([np.cos(pitch / 2), 0, np.sin(pitch / 2), 0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qz, qy)
    return out


#: a foot whose IK misses its terrain spot by more than this cannot stand there
IK_REACH_TOL_M = 0.01


def level_foot_spot(
    height: Callable[[float, float, bool], float], x: float, y: float, ux: float, uy: float
) -> FloatArray:
    """Foot sphere centre near (x, y): the first of :data:`SHIFTS_M` along (ux, uy) whose terrain
    is flat (within :data:`FLAT_TOL_M`) for :data:`EDGE_MARGIN_M` either way, else (x, y).

    ``height(px, py, spot)`` is the terrain z at (px, py); ``spot`` says whether the point is a
    candidate foot spot (the walker refuses one on an object) or an edge probe."""
    for shift in SHIFTS_M:
        px, py = x + shift * ux, y + shift * uy
        h = height(px, py, True)
        hs = [height(px + s * ux, py + s * uy, False) for s in (-EDGE_MARGIN_M, EDGE_MARGIN_M)]
        if max(abs(hs[0] - h), abs(hs[1] - h)) < FLAT_TOL_M:
            return np.array([px, py, h + FOOT_RADIUS_M])
    return np.array([x, y, height(x, y, False) + FOOT_RADIUS_M])


def stance_on_feet(
    kin: PlantKinematics,
    xy: tuple[float, float],
    yaw: float,
    feet: FloatArray,
    nominal_feet: FloatArray,
    joints0: FloatArray,
    q_lower: FloatArray,
    q_upper: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(body centre, quaternion, joints, per-leg IK error m) of the four-foot stance on the foot
    centres ``feet`` (4, 3, world) with the body at ``xy``, yawed: the body sits at the standing
    height above the mean foot height, pitched with the front/hind height difference (capped at
    :data:`MAX_PITCH_RAD`); the joints (IK from ``joints0``) are clipped to the limits."""
    front, hind = feet[:2, 2].mean(), feet[2:, 2].mean()
    span = float(nominal_feet[:2, 0].mean() - nominal_feet[2:, 0].mean())
    pitch = float(np.clip(-np.arctan2(front - hind, span), -MAX_PITCH_RAD, MAX_PITCH_RAD))
    quat = _quat_yaw_pitch(yaw, pitch)
    rot9 = np.zeros(9)
    mujoco.mju_quat2Mat(rot9, quat)
    rot = rot9.reshape(3, 3)
    centre = np.array([xy[0], xy[1], feet[:, 2].mean() - FOOT_RADIUS_M + standing_body_height()])
    joints = np.array(joints0, dtype=np.float64)
    err = np.zeros(4)
    for leg in range(4):
        sol, err[leg] = kin.leg_ik(leg, rot.T @ (feet[leg] - centre), joints)
        joints[3 * leg : 3 * leg + 3] = np.clip(sol, q_lower[3 * leg : 3 * leg + 3], q_upper[3 * leg : 3 * leg + 3])
    return centre, quat, joints, err


class Blocked(Exception):
    """The path is blocked (object under a foot or touching the robot, foot out of reach)."""


class KinematicWalker:
    """Moves the SimRobot's base along the SE2 path; see the module docstring."""

    def __init__(
        self,
        robot: WalkerPlant,
        yaw_rate_rad_s: float = 0.6,
        settle_s: float = 1.0,
        goal_error: tuple[float, float] = (0.0, 0.0),
        rng: np.random.Generator | None = None,
    ) -> None:
        self.robot = robot
        self.model, self.data = robot.model, robot.data
        self.yaw_rate, self.settle_s = yaw_rate_rad_s, settle_s
        self.goal_error_m, self.goal_error_rad = float(goal_error[0]), math.radians(goal_error[1])
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._stop_error = np.zeros(3)
        m = self.model
        base = robot.base_body_id
        self._robot_bodies = {b for b in range(m.nbody) if int(m.body_rootid[b]) == base}
        self._geomgroup = np.ones(6, dtype=np.uint8)
        self._geomgroup[ROBOT_GEOM_GROUP] = 0
        self._nominal_feet = robot.kin.foot_positions_body(STANDING_JOINTS)  # (4, 3) body frame
        self._foot_sites = list(robot.foot_site_ids)
        self._status = WalkStatus(WalkState.IDLE)
        self._goal: WalkGoal | None = None
        self._phase = "idle"
        self._joints = STANDING_JOINTS.copy()
        self._start_contacts: dict[tuple[int, int], float] = {}

    # ------------------------------------------------------------------ public
    def status(self) -> WalkStatus:
        return self._status

    def start(self, goal: WalkGoal, t: float) -> None:
        r = self.robot
        self._goal = goal
        # where this walk will really stop, relative to the goal (odom axes; drawn per walk)
        self._stop_error = np.array(
            [
                *self.rng.uniform(-self.goal_error_m, self.goal_error_m, 2),
                self.rng.uniform(-self.goal_error_rad, self.goal_error_rad),
            ]
        )
        gx, gy = self._goal_in_world()
        pose = r.true_body_pose()
        self._from = np.array([pose[0, 3], pose[1, 3], np.arctan2(pose[1, 0], pose[0, 0])])
        dyaw = (self._goal_yaw_in_world() - self._from[2] + np.pi) % (2 * np.pi) - np.pi
        self._to = np.array([gx, gy, self._from[2] + dyaw])
        dist = float(np.hypot(*(self._to[:2] - self._from[:2])))
        self._speed = max(1e-3, min(goal.max_speed_m_s, MAX_SPEED_M_S))
        self._length, self._yaw_length = dist, abs(dyaw)
        t_lin = trapezoid_time(dist, self._speed, ACCEL_M_S2)
        t_yaw = trapezoid_time(abs(dyaw), self.yaw_rate, YAW_ACCEL_RAD_S2)
        self._by_yaw = t_yaw > t_lin
        self._duration = max(t_lin, t_yaw, 1e-6)
        self._t0, self._goal, self._phase = t + STARTUP_S, goal, "move"
        self._joints = r.joint_positions()
        self._start_contacts = self._object_contacts()
        self._status = WalkStatus(WalkState.RUNNING, distance_to_goal_m=dist)
        log.info("walk to (%.2f, %.2f, %.2f) odom: %.2f m in %.1f s", goal.x, goal.y, goal.yaw, dist, self._duration)

    def cancel(self, reason: str) -> None:
        if self._status.state is WalkState.RUNNING:
            self._finish(WalkState.FAILED, reason)

    def tick(self, t: float) -> None:
        if self._goal is None or self._status.state is not WalkState.RUNNING:
            return
        if t - self._t0 + STARTUP_S > self._goal.timeout_s:
            self._finish(WalkState.FAILED, f"timeout after {self._goal.timeout_s:.1f} s")
            return
        if self._phase == "move":
            if t < self._t0:
                return  # the gait is starting
            if self._by_yaw:
                s = trapezoid_progress(t - self._t0, self._duration, self.yaw_rate, YAW_ACCEL_RAD_S2, self._yaw_length)
            else:
                s = trapezoid_progress(t - self._t0, self._duration, self._speed, ACCEL_M_S2, self._length)
            self._to[:2] = self._goal_in_world()  # the planner tracks the goal in (drifting) odom
            x, y, yaw = self._from + s * (self._to - self._from)
            try:
                self.place(float(x), float(y), float(yaw))
            except Blocked as e:
                self._finish(WalkState.FAILED, f"blocked by an obstacle: {e}")
                return
            self._status = WalkStatus(WalkState.RUNNING, distance_to_goal_m=self._distance())
            if s >= 1.0:
                self._phase, self._settle_t0 = "settle", t
        elif self._phase == "settle" and t - self._settle_t0 >= self.settle_s:
            self._finish(WalkState.DONE)

    # ------------------------------------------------------------------ placement
    def terrain_height(self, x: float, y: float, z_top: float) -> tuple[float, int]:
        """(height, geom id) of the first non-robot surface below (x, y) from ``z_top``."""
        geomid = np.array([-1], dtype=np.int32)
        d = mujoco.mj_ray(
            self.model, self.data, np.array([x, y, z_top]), np.array([0.0, 0.0, -1.0]), self._geomgroup, 1, -1, geomid
        )
        if d < 0:
            raise Blocked(f"no ground below ({x:.2f}, {y:.2f})")
        return z_top - float(d), int(geomid[0])

    def _is_terrain(self, geom: int) -> bool:
        return int(self.model.body_weldid[self.model.geom_bodyid[geom]]) == 0

    def _foot_spot(
        self, x: float, y: float, ux: float, uy: float, z_top: float, allow_objects: bool = False
    ) -> FloatArray:
        """Foot sphere centre near (x, y), shifted along (ux, uy) off height steps."""

        def height(px: float, py: float, spot: bool) -> float:
            h, g = self.terrain_height(px, py, z_top)
            if spot and not allow_objects and not self._is_terrain(g):
                raise Blocked(f"foot target on {mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g)}")
            return h

        return level_foot_spot(height, x, y, ux, uy)

    def stance(
        self, x: float, y: float, yaw: float, feet_xy: FloatArray | None = None, allow_objects: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(body centre, quaternion, joints) of a four-foot stance at (x, y, yaw).

        Feet go below their nominal standing spots (or ``feet_xy``), on the terrain and off tread
        edges; the body sits at the standing height above the mean foot height, pitched with the
        terrain. Raises Blocked when a foot lands on an object or cannot reach."""
        r = self.robot
        c, s = np.cos(yaw), np.sin(yaw)
        rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        z_top = r.base_height() + 1.5
        feet = np.empty((4, 3))
        for leg, p in enumerate(self._nominal_feet):
            if feet_xy is None:
                fx, fy = (np.array([x, y, 0.0]) + rz @ p)[:2]
            else:
                fx, fy = feet_xy[leg]
            feet[leg] = self._foot_spot(float(fx), float(fy), c, s, z_top, allow_objects)
        centre, quat, joints, err = stance_on_feet(
            r.kin, (x, y), yaw, feet, self._nominal_feet, self._joints, r.q_lower, r.q_upper
        )
        for leg in range(4):
            if err[leg] > IK_REACH_TOL_M:
                raise Blocked(f"leg {leg} cannot reach the terrain (IK error {err[leg]:.3f} m)")
        return centre, quat, joints

    def home_from_feet(self) -> FloatArray:
        """Standing joints consistent with where the feet are now (body re-centred over them).

        Used by stand / safe stop after joint control: holding stale joint angles with moved feet
        makes the four-leg stance teeter like a table with one short leg."""
        r = self.robot
        pose = r.true_body_pose()
        yaw = float(np.arctan2(pose[1, 0], pose[0, 0]))
        feet_xy = np.array([self.data.site_xpos[i][:2] for i in self._foot_sites])
        c, s = np.cos(yaw), np.sin(yaw)
        offset = np.array([[c, -s], [s, c]]) @ self._nominal_feet[:, :2].mean(axis=0)
        x, y = feet_xy.mean(axis=0) - offset
        self._joints = r.joint_positions()
        try:
            return self.stance(float(x), float(y), yaw, feet_xy, allow_objects=True)[2]
        except Blocked as e:
            log.warning("no consistent stance from the current feet (%s); keeping the last pose", e)
            return r.home_joints()

    def place(self, x: float, y: float, yaw: float) -> None:
        """Put the standing robot at (x, y, yaw) with its feet on the terrain (raises Blocked)."""
        r = self.robot
        centre, quat, joints = self.stance(x, y, yaw)
        saved = self.data.qpos.copy()
        r.set_stance(centre, quat, joints)
        hit = self._touching_object()
        if hit:
            self.data.qpos[:] = saved
            mujoco.mj_forward(self.model, self.data)
            raise Blocked(f"robot touches {hit}")
        self._joints = joints
        r.set_home(joints)

    def _object_contacts(self) -> dict[tuple[int, int], float]:
        """(robot body, movable body) pairs in contact → their deepest contact distance (m, < 0)."""
        m, d = self.model, self.data
        out: dict[tuple[int, int], float] = {}
        for i in range(d.ncon):
            b1, b2 = (int(m.geom_bodyid[g]) for g in d.contact.geom[i])
            for a, b in ((b1, b2), (b2, b1)):
                if a in self._robot_bodies and b not in self._robot_bodies and m.body_weldid[b] != 0:
                    out[(a, b)] = min(out.get((a, b), 0.0), float(d.contact.dist[i]))
        return out

    def _touching_object(self) -> str:
        """Name of a movable (non-terrain, non-robot) body the robot touches, or ''. A contact the
        walk started in (an object pushed against a leg) may be left, never deepened."""
        for (a, b), depth in self._object_contacts().items():
            start = self._start_contacts.get((a, b))
            if start is None or depth < start - DEEPEN_TOL_M:
                return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body {b}"
        return ""

    def _goal_in_world(self) -> FloatArray:
        """Where the walk stops (goal + this walk's stop error, in odom), in the world."""
        assert self._goal is not None
        world_T_odom = np.linalg.inv(self.robot.odom_T_world())
        stop = np.array([self._goal.x + self._stop_error[0], self._goal.y + self._stop_error[1], 0.0, 1.0])
        return (world_T_odom @ stop)[:2]

    def _goal_yaw_in_world(self) -> float:
        assert self._goal is not None
        ow = self.robot.odom_T_world()
        return float(self._goal.yaw + self._stop_error[2] - math.atan2(ow[1, 0], ow[0, 0]))

    # ------------------------------------------------------------------ end
    def _distance(self) -> float:
        if self._goal is None:
            return float("nan")
        pose = self.robot.odom_T_world() @ self.robot.true_body_pose()
        return float(np.hypot(pose[0, 3] - self._goal.x, pose[1, 3] - self._goal.y))

    def _finish(self, state: WalkState, reason: str = "") -> None:
        self._status = WalkStatus(state, reason, self._distance())
        self._phase = "idle"
        if state is WalkState.FAILED:
            log.warning("walk failed: %s", reason)
        self.robot.finish_walk(self._status)
