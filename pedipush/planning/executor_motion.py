"""The executor's motion helpers: walk routes, stance-change routes, re-observation and retreat paths."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hal.types import WalkGoal, WalkState, WalkStatus
from pedipush.planning.executor_ports import ControlFeedback, ControlMode, ControlRequest, FootTrajectory
from pedipush.planning.stance import straight_walk_clear
from pedipush.world.geometry import SE2, FloatArray, OrientedBox
from pedipush.world.staircase import Staircase

#: stance changes with a smaller lateral offset than this walk straight (m; the body's
#: sideways sweep is then narrower than an object's clearance)
STRAIGHT_WALK_LATERAL_M = 0.10
#: fallback retreat: back off along the push this far (m, clear of the face it pushed), lift
#: this high above the higher of the rest foothold and the foot (m, over a tread nose), and move
#: at this speed (m/s, the planner's foot speed) with each of its segments taking at least
#: FALLBACK_MIN_SEGMENT_S (s, so short moves are not jerks)
FALLBACK_BACKOFF_M = 0.06
FALLBACK_LIFT_M = 0.08
FALLBACK_SPEED_M_S = 0.15
FALLBACK_MIN_SEGMENT_S = 0.2


class WalkRoute:
    """A walk through a list of SE2 goals, each leg one straight walk of the robot's locomotion.

    ``start`` returns the control request for the first leg; ``status(feedback)`` reports RUNNING
    until the last leg is done, and returns the request for the next leg when one is due.
    """

    def __init__(self) -> None:
        self.walk_id = 0
        self.route: list[SE2] = []
        self.timeout_s = 0.0

    def start(self, route: list[SE2], timeout_s: float) -> ControlRequest:
        self.route = list(route[1:])
        return self.leg(route[0], timeout_s)

    def leg(self, goal: SE2, timeout_s: float) -> ControlRequest:
        self.walk_id += 1
        self.timeout_s = timeout_s
        wg = WalkGoal(goal.x, goal.y, goal.yaw, stairs_mode=True, timeout_s=timeout_s)
        return ControlRequest(ControlMode.WALK, walk_goal=wg, walk_id=self.walk_id)

    def status(self, feedback: ControlFeedback) -> tuple[WalkStatus, ControlRequest | None]:
        """(status of the route, the next leg's request when the current leg has just finished)."""
        if feedback.walk_id != self.walk_id:
            return WalkStatus(WalkState.RUNNING, "starting"), None
        status = feedback.walk_status
        if status.state is WalkState.DONE and self.route:
            return WalkStatus(WalkState.RUNNING, "next leg"), self.leg(self.route.pop(0), self.timeout_s)
        return status, None


def approach_route(
    stairs: Staircase | None,
    pose: SE2 | None,
    goal: SE2,
    line_m: float,
    boxes: Sequence[OrientedBox] = (),
    ground_z: float = 0.0,
) -> list[SE2]:
    """Moving between stances near the stairs: back off to the line ``line_m`` in front of the
    first riser, move sideways there, then step in (a straight walk would sweep the body through
    objects on the lower treads). A small sideways change walks straight, unless that walk's
    body or feet would meet one of ``boxes`` (the objects known now): the step in along the
    stairs is what the stance was checked for (a foot came down on a can pushed to the side of
    tread 1 on a 7 cm sideways walk between stances, gen-100-0017)."""
    if stairs is None or pose is None:
        return [goal]
    line = -line_m
    here, there = stairs.to_stair([[pose.x, pose.y, 0.0], [goal.x, goal.y, 0.0]])[:, :2]
    if here[0] <= line and there[0] <= line:
        return [goal]
    if abs(here[1] - there[1]) < STRAIGHT_WALK_LATERAL_M and straight_walk_clear(
        boxes, stairs, (pose.x, pose.y, pose.yaw), (goal.x, goal.y, goal.yaw), ground_z
    ):
        return [goal]
    a, b = stairs.to_odom([[min(here[0], line), here[1], 0.0], [min(there[0], line), there[1], 0.0]])
    route = [SE2(float(p[0]), float(p[1]), stairs.yaw) for p in (a, b)]
    return [*route, goal]


def step_back_pose(pose: SE2 | None, stairs: Staircase | None, distance_m: float) -> SE2 | None:
    """Fallback re-observation pose: back off along the stairs (the push stance is often too
    close for the camera to see the tread it pushed on)."""
    if pose is None or stairs is None:
        return None
    return SE2(pose.x - distance_m * math.cos(stairs.yaw), pose.y - distance_m * math.sin(stairs.yaw), stairs.yaw)


def fallback_retreat(foot: FloatArray, rest: FloatArray, push_dir: FloatArray) -> FootTrajectory:
    """Return path when the foot is not where the planned one starts (held back by an immovable
    object, or slipped): back off along the push, lift, go back level at the higher of the two
    heights (above the rest foothold and the tread the foot was on, so it never sweeps down across
    a tread nose), then come down vertically onto the rest foothold."""
    up = np.array([0.0, 0.0, FALLBACK_LIFT_M])
    back = foot - push_dir * FALLBACK_BACKOFF_M
    z_safe = max(float(back[2]), float(rest[2])) + up[2]
    high_back = np.array([back[0], back[1], z_safe])
    high_rest = np.array([rest[0], rest[1], z_safe])
    return _timed(np.array([foot, back, high_back, high_rest, rest]), FALLBACK_MIN_SEGMENT_S)


def retrace(traj: FootTrajectory, until_s: float, foot: FloatArray | None) -> FootTrajectory:
    """The way back along ``traj`` from where it was stopped at ``until_s`` (from the measured
    ``foot`` when known) to its start, at the fallback speed: the path the foot came by was free
    up to there, where a new one may press a caught link on (a shin on a tread nose, dragged
    sideways or down by the fallback path, tipped a tripod on the dev seeds)."""
    keep = traj.times_s < until_s
    pts = np.vstack([traj.at(until_s)[None] if foot is None else np.asarray(foot)[None], traj.points[keep][::-1]])
    return _timed(pts, 1e-3)


def _timed(pts: FloatArray, min_segment_s: float) -> FootTrajectory:
    """``pts`` at FALLBACK_SPEED_M_S, each segment taking at least ``min_segment_s``."""
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    times = np.concatenate([[0.0], np.cumsum(np.maximum(seg_len / FALLBACK_SPEED_M_S, min_segment_s))])
    return FootTrajectory(times, pts)
