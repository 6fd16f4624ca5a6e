"""The sim's ground truth in the form evaluation consumes (pedipush.eval.outcome.GroundTruth)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pedipush.eval.outcome import TrueObject
from pedipush.scene import ObjectKind
from pedipush.world.geometry import FloatArray, OrientedBox
from pedipush.world.staircase import Staircase
from sim_backend.robot import SimRobot
from sim_backend.truth import SceneTruth
from sim_backend.world import SimWorld


class TruthSource(Protocol):
    """What the ground truth reads: a ``SimHandle`` (a protocol, so sim_backend.backend can build one)."""

    world: SimWorld
    truth: SceneTruth
    robot: SimRobot


class SimGroundTruth:
    """Live true object boxes (world frame), the true staircase and the odometry error."""

    def __init__(self, handle: TruthSource) -> None:
        self.h = handle

    def true_staircase(self) -> Staircase:
        return self.h.truth.staircase

    def odom_T_world(self) -> FloatArray:
        return np.asarray(self.h.robot.odom_T_world())

    def true_objects(self) -> list[TrueObject]:
        m, d = self.h.world.model, self.h.world.data
        out = []
        for o in self.h.truth.objects:
            pose = SceneTruth.object_pose(m, d, o.index)
            yaw = SceneTruth.object_yaw(d, m, o.index)
            box = OrientedBox(pose[:3, 3], np.array(o.dims), yaw)
            expected = "marked_static" if o.kind is ObjectKind.ROCK else "cleared"
            start = np.asarray(o.center0, dtype=np.float64)
            out.append(TrueObject(o.index, o.kind.value, o.mass_kg, box, o.step, expected, start, float(o.yaw0)))
        return out
