"""The pedipulation observation (the method's table) and the one builder every policy uses."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hal.types import NUM_JOINTS, FloatArray, RobotState, quat_yaw
from pedipush.control.settings import HeightScanSettings
from pedipush.world.geometry import rot2
from pedipush.world.staircase import Staircase

log = logging.getLogger(__name__)

#: Observation terms in the method's order; sizes of all but the height scan are fixed.
OBS_TERMS: tuple[str, ...] = (
    "base_lin_vel", "base_ang_vel", "projected_gravity", "joint_pos", "joint_vel",
    "foot_pos_command", "leg_flags", "last_action", "height_scan",
)  # fmt: skip
TERM_SIZES: dict[str, int] = {
    "base_lin_vel": 3, "base_ang_vel": 3, "projected_gravity": 3, "joint_pos": NUM_JOINTS,
    "joint_vel": NUM_JOINTS, "foot_pos_command": 3, "leg_flags": 2, "last_action": NUM_JOINTS,
}  # fmt: skip
#: Manipulating leg → flags [a_L, a_R]; None = stand on four legs.
LEG_FLAGS: dict[str | None, tuple[float, float]] = {None: (0.0, 0.0), "fl": (1.0, 0.0), "fr": (0.0, 1.0)}

#: Terrain heights: (N, 2) odom xy → (N,) odom z.
TerrainHeight = Callable[[FloatArray], FloatArray]


def flat_terrain(ground_z: float = 0.0) -> TerrainHeight:
    def height(xy: FloatArray) -> FloatArray:
        return np.full(len(xy), ground_z)

    return height


def staircase_terrain(staircases: Sequence[Staircase], ground_z: float = 0.0) -> TerrainHeight:
    """Heights of the known staircases' treads (ground elsewhere), from the world model.

    It runs in every control tick (the height scan), so each staircase's frame is folded into
    constants once here and a lookup is a 2×2 product and a few element-wise operations."""
    stairs = []
    for s in staircases:
        n_steps = s.total_steps if s.total_steps is not None else s.steps_seen
        stairs.append(
            (np.asarray(s.origin[:2], dtype=np.float64), rot2(s.yaw), s.y_center_m, s.width_m / 2,
             1.0 / s.run_m, float(max(n_steps, 1)), float(s.origin[2]), s.rise_m)
        )  # fmt: skip

    def height(xy: FloatArray) -> FloatArray:
        z = np.full(len(xy), ground_z)
        for origin, rot, y_center, half_width, per_run, top, z0, rise in stairs:
            local = (xy - origin) @ rot  # stair-frame x, y
            inside = (local[:, 0] >= 0) & (np.abs(local[:, 1] - y_center) <= half_width)
            idx = np.minimum(np.maximum(np.floor(local[:, 0] * per_run) + 1, 0.0), top)
            z = np.where(inside, np.maximum(z, z0 + idx * rise), z)
        return z

    return height


@dataclass(frozen=True)
class Observation:
    """One observation. Joint arrays are absolute and in Spot order; policies map them.

    ``foot_target_odom`` is the commanded foot position in odom (None when standing);
    ``foot_pos_command`` is the same point in the measured body frame.
    """

    state: RobotState
    base_lin_vel: FloatArray
    base_ang_vel: FloatArray
    projected_gravity: FloatArray
    joint_pos: FloatArray
    joint_vel: FloatArray
    foot_pos_command: FloatArray
    leg_flags: FloatArray
    last_action: FloatArray
    height_scan: FloatArray
    foot_target_odom: FloatArray | None = None

    @property
    def manipulating_leg(self) -> str | None:
        """ "fl", "fr" or None (both flags 0: stand on four legs)."""
        a_l, a_r = (float(v) for v in self.leg_flags)
        if a_l > 0.5 and a_r > 0.5:
            raise ValueError("both manipulation-leg flags are set")
        if a_l > 0.5:
            return "fl"
        if a_r > 0.5:
            return "fr"
        return None

    def term(self, name: str) -> FloatArray:
        if name not in OBS_TERMS:
            raise KeyError(f"unknown observation term {name!r}; known: {list(OBS_TERMS)}")
        value: FloatArray = getattr(self, name)
        return value

    def vector(self, terms: Sequence[str] = OBS_TERMS) -> FloatArray:
        """Flat vector of ``terms`` in order (no scaling, Spot joint order)."""
        return np.concatenate([self.term(t) for t in terms])


class ObservationBuilder:
    """Builds an :class:`Observation` from a RobotState, a foot command and the terrain."""

    def __init__(self, scan: HeightScanSettings, terrain: TerrainHeight | None = None) -> None:
        self.scan = scan
        self.terrain = terrain if terrain is not None else flat_terrain()
        self._grid = scan.grid_xy()

    @property
    def size(self) -> int:
        return sum(TERM_SIZES.values()) + self.scan.num_points

    def set_terrain(self, terrain: TerrainHeight) -> None:
        self.terrain = terrain

    def build(
        self,
        state: RobotState,
        foot_target_odom: npt.ArrayLike | None = None,
        leg: str | None = None,
        last_action: npt.ArrayLike | None = None,
    ) -> Observation:
        """Observation for ``leg`` ("fl", "fr" or None) reaching ``foot_target_odom``."""
        if leg not in LEG_FLAGS:
            raise ValueError(f"leg must be one of {[k for k in LEG_FLAGS if k]} or None, got {leg!r}")
        body = state.body
        r = body.rotation()
        p = body.position
        if foot_target_odom is None or leg is None:
            target = None
            cmd = np.zeros(3)
        else:
            target = np.asarray(foot_target_odom, dtype=np.float64).reshape(3)
            cmd = r.T @ (target - p)
        action = np.zeros(NUM_JOINTS) if last_action is None else np.asarray(last_action, float)
        if action.shape != (NUM_JOINTS,):
            raise ValueError(f"last_action must have shape ({NUM_JOINTS},), got {action.shape}")
        return Observation(
            state=state,
            base_lin_vel=r.T @ body.linear_velocity,
            base_ang_vel=r.T @ body.angular_velocity,
            projected_gravity=r.T @ np.array([0.0, 0.0, -1.0]),
            joint_pos=np.array(state.joints.position),
            joint_vel=np.array(state.joints.velocity),
            foot_pos_command=cmd,
            leg_flags=np.array(LEG_FLAGS[leg]),
            last_action=action.copy(),
            height_scan=self.height_scan(state),
            foot_target_odom=target,
        )

    def height_scan(self, state: RobotState) -> FloatArray:
        """body_z − terrain_z − offset at the yaw-aligned grid around the body, clipped."""
        yaw = quat_yaw(state.body.quaternion)
        c, s = math.cos(yaw), math.sin(yaw)
        xy = self._grid @ np.array([[c, s], [-s, c]])  # the grid turned by the body's yaw
        xy += state.body.position[:2]
        z = np.asarray(self.terrain(xy), dtype=np.float64)
        if z.shape != (len(xy),):
            raise ValueError(f"terrain returned shape {z.shape}, expected ({len(xy)},)")
        h = state.body.position[2] - z - self.scan.offset_m
        return np.minimum(np.maximum(h, -self.scan.clip_m, out=h), self.scan.clip_m, out=h)
