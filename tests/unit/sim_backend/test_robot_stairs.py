"""SimRobot walking (kinematic stand-in) onto stairs and standing there; blocked and timed-out walks."""

from __future__ import annotations

import numpy as np
import pytest

from hal.types import WalkGoal, WalkState, tilt_deg
from pedipush.config import DEFAULT_SCENE, load_config, load_scene
from pedipush.scene import Scene
from sim_backend import names
from sim_backend.clock import SimClock
from sim_backend.robot import SimRobot
from sim_backend.scene_builder import build_scene
from sim_backend.world import SimWorld

CFG = load_config()


def scene_robot(scene: Scene) -> tuple[SimRobot, SimClock]:
    built = build_scene(scene)
    world = SimWorld(built.model, built.data)
    robot = SimRobot(world, CFG.sim, 0.0, np.random.default_rng(0))
    robot.connect()
    return robot, SimClock(world)


def walk(robot: SimRobot, clock: SimClock, goal: WalkGoal) -> None:
    robot.start_walk(goal)
    assert robot.walk_status().state is WalkState.RUNNING
    while not robot.walk_status().finished:
        clock.sleep_until(clock.now_s() + 0.05)


def feet(robot: SimRobot) -> np.ndarray:
    return np.array([robot.data.site(s).xpos.copy() for s in names.FOOT_SITES])


@pytest.mark.parametrize("body_x_past_riser", [0.18, 0.48])  # hind feet on ground / on tread 1
def test_walk_onto_stairs_then_stand_30_s(body_x_past_riser: float) -> None:
    scene = load_scene(DEFAULT_SCENE).model_copy(update={"objects": []})
    robot, clock = scene_robot(scene)
    clock.sleep_until(0.5)
    ox = scene.staircase.origin[0]
    walk(robot, clock, WalkGoal(ox + body_x_past_riser, 0.0, 0.0, stairs_mode=True))
    status = robot.walk_status()
    assert status.state is WalkState.DONE, status
    f0, z0, tilt0 = feet(robot), float(robot.data.qpos[2]), tilt_deg(robot.data.qpos[3:7])
    treads = np.round((f0[:, 2] - 0.036) / scene.staircase.rise_m).astype(int)
    assert len(set(treads.tolist())) == 2 and treads.min() >= 0 and treads.max() >= 2, treads
    # feet off tread edges: each sphere centre ≥ 4 cm from the nearest riser line
    rel = (f0[:, 0] - ox) / scene.staircase.run_m
    edge_m = np.abs(rel - np.round(rel)) * scene.staircase.run_m
    assert edge_m.min() > 0.04, edge_m
    clock.sleep_until(clock.now_s() + 30.0)
    slip = float(np.linalg.norm((feet(robot) - f0)[:, :2], axis=1).max())
    dz = abs(float(robot.data.qpos[2]) - z0)
    dtilt = abs(tilt_deg(robot.data.qpos[3:7]) - tilt0)
    print(
        f"stairs (feet on treads {treads.tolist()}): slip {slip * 1e3:.2f} mm, height drift "
        f"{dz * 1e3:.2f} mm, tilt change {dtilt:.2f} deg over 30 s"
    )
    assert robot.read_state().foot_contacts == (True, True, True, True)
    assert slip < 0.01 and dz < 0.01 and dtilt < 3.0


def test_walk_is_blocked_by_an_object_and_leaves_the_robot_standing() -> None:
    scene = load_scene(DEFAULT_SCENE)  # a box on tread 1 in the climbing path
    robot, clock = scene_robot(scene)
    box0 = robot.data.body(names.object_body(0)).xpos.copy()
    walk(robot, clock, WalkGoal(scene.staircase.origin[0] + 0.6, 0.0, 0.0))
    status = robot.walk_status()
    assert status.state is WalkState.FAILED and "blocked by an obstacle" in status.reason, status
    z = float(robot.data.qpos[2])
    clock.sleep_until(clock.now_s() + 3.0)
    assert abs(float(robot.data.qpos[2]) - z) < 0.015  # the randomised plant (payload, weaker motors) sags a little
    assert np.linalg.norm(robot.data.body(names.object_body(0)).xpos - box0) < 0.01


def test_a_walk_may_step_out_of_a_contact_it_started_in_but_not_deepen_it() -> None:
    """An object pushed against a leg (touching the robot when a walk starts) does not block a
    walk while the contact stays as deep as it began; pressing ~1 cm further into it does."""
    import mujoco

    scene = load_scene(DEFAULT_SCENE)
    robot, clock = scene_robot(scene)
    walk(robot, clock, WalkGoal(scene.staircase.origin[0] + 0.6, 0.0, 0.0))  # stops just before the box
    assert robot.walk_status().state is WalkState.FAILED
    m, d, walker = robot.model, robot.data, robot.walker
    adr = m.jnt_qposadr[m.body(names.object_body(0)).jntadr[0]]

    def slide(dx: float) -> None:
        d.qpos[adr] += dx
        mujoco.mj_forward(m, d)

    for _ in range(40):  # slide the box back until it touches the robot
        if walker._object_contacts():
            break
        slide(-0.005)
    assert walker._object_contacts(), "the box never reached the robot"
    assert walker._touching_object() == names.object_body(0)  # a contact the walk did not start in
    robot.start_walk(WalkGoal(float(d.qpos[0]) - 0.4, float(d.qpos[1]), 0.0))
    assert walker._touching_object() == ""  # the walk started in it: not blocking as it is
    slide(-0.02)  # the thigh meets the box obliquely: ~1 cm deeper
    assert walker._touching_object() == names.object_body(0)  # deeper: blocked


def test_walk_times_out() -> None:
    scene = load_scene(DEFAULT_SCENE).model_copy(update={"objects": []})
    robot, clock = scene_robot(scene)
    walk(robot, clock, WalkGoal(-3.0, 0.0, 0.0, timeout_s=1.0))
    status = robot.walk_status()
    assert status.state is WalkState.FAILED and "timeout" in status.reason
    assert status.distance_to_goal_m > 2.0


@pytest.mark.parametrize(
    "rise_m, run_m, steps, yaw", [(None, None, None, 0.0), (0.21, 0.279, 9, -0.03), (0.21, 0.279, 9, 0.03)]
)
def test_walk_up_the_whole_staircase_to_the_landing(
    rise_m: float | None, run_m: float | None, steps: int | None, yaw: float
) -> None:
    """Up to the landing: the default staircase, and a 37° one of 9 steps walked 2° off its axis
    (gen-200-0025): the hind feet land on the ground and on tread 1, the front ones three treads
    higher, and with the body's pitch capped at 26° (0.45 rad) a hind leg could not reach (8.7 cm
    short; 4 of the 5 development layouts steeper than 37° failed their climb so)."""
    scene = load_scene(DEFAULT_SCENE).model_copy(update={"objects": []})
    if rise_m is not None:
        stairs = scene.staircase.model_copy(update={"rise_m": rise_m, "run_m": run_m, "steps": steps})
        scene = scene.model_copy(update={"staircase": stairs})
    robot, clock = scene_robot(scene)
    st = scene.staircase
    walk(robot, clock, WalkGoal(st.origin[0] + st.steps * st.run_m + 0.4, 0.0, yaw, timeout_s=60.0))
    assert robot.walk_status().state is WalkState.DONE, robot.walk_status()
    z0 = float(robot.data.qpos[2])
    clock.sleep_until(clock.now_s() + 5.0)
    landing_z = st.steps * st.rise_m
    assert np.allclose(feet(robot)[:, 2], landing_z + 0.036, atol=0.005)
    assert abs(float(robot.data.qpos[2]) - z0) < 0.005 and tilt_deg(robot.data.qpos[3:7]) < 1.0
