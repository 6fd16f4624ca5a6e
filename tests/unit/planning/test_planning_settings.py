"""The ``planning`` config section and planner selection."""

from __future__ import annotations

import pytest

from hal.robot_description import robot_description
from pedipush.config import ConfigError, load_config
from pedipush.planning.foot_path_planners import make_planner
from pedipush.planning.legs import FOOT_RADIUS_M
from pedipush.planning.ompl_planner import OmplPlanner
from pedipush.planning.voxel_planner import AStarVoxelPlanner


def test_defaults_and_overrides() -> None:
    cfg = load_config()
    assert cfg.planning.planner == "astar"
    assert cfg.planning.voxel_m == pytest.approx(0.02)
    assert isinstance(make_planner(cfg.planning), AStarVoxelPlanner)
    cfg = load_config(overrides=["planning.planner=ompl", "planning.voxel_m=0.01"])
    assert isinstance(make_planner(cfg.planning), OmplPlanner)
    assert cfg.planning.voxel_m == pytest.approx(0.01)


def test_foot_radius_is_the_robot_descriptions() -> None:
    """The planner's foot sphere is the MJCF foot geom's, read once (no setting repeats it)."""
    assert FOOT_RADIUS_M == robot_description().leg.foot_radius_m == pytest.approx(0.036)


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("planning.planner=rrt", "planning.planner"),
        ("planning.voxel_m=0.5", "planning.voxel_m"),
        ("planning.speed=1", "planning.speed"),
        # the foot radius is the robot description's (a kinematic constant), not a planning setting
        ("planning.foot_radius_m=0.04", "planning.foot_radius_m"),
    ],
)
def test_bad_values_fail_with_the_field(override: str, field: str) -> None:
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_config(overrides=[override])
