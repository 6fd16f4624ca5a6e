"""The robot side never reads sim truth; the sim never runs the controller; the robot's own
foot-contact flags carry no contact with a pushed object; the randomised plant differs from the
description while the controller's model does not."""

from __future__ import annotations

import ast
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hal.robot_description import robot_description
from pedipush.config import DEFAULT_SCENE, load_config, load_scene
from pedipush.control.rigid_body import RigidBodyModel
from sim_backend import names
from sim_backend.robot import SimRobot
from sim_backend.scene_builder import build_scene
from sim_backend.world import SimWorld

ROOT = Path(__file__).resolve().parents[3]
ROBOT_SIDE = ("pedipush", "hal", "drivers")
SIM_TRUTH = ("mujoco", "sim_backend")
CONTROLLER = ("pedipush.control", "pedipush.planning", "pedipush.tracking", "pedipush.perception")


def _imports(package: str) -> list[tuple[str, str]]:
    """(module file, imported name) for every import statement under ``package``."""
    out = []
    for path in sorted((ROOT / package).rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                out += [(str(path.relative_to(ROOT)), a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out.append((str(path.relative_to(ROOT)), node.module))
    return out


def _under(name: str, roots: tuple[str, ...]) -> bool:
    return any(name == r or name.startswith(r + ".") for r in roots)


@pytest.mark.parametrize("package", ROBOT_SIDE)
def test_robot_side_does_not_import_sim_truth(package: str) -> None:
    """No module under pedipush/, hal/ or drivers/ imports MuJoCo or the sim (its data, contacts,
    true poses): all it sees comes through the hal Robot / DepthCamera protocols."""
    bad = [(f, m) for f, m in _imports(package) if _under(m, SIM_TRUTH)]
    assert not bad, f"robot-side modules import sim truth: {bad}"


def test_sim_does_not_import_the_controller() -> None:
    bad = [(f, m) for f, m in _imports("sim_backend") if _under(m, CONTROLLER)]
    assert not bad, f"sim_backend imports the controller: {bad}"


def test_foot_contact_flags_are_stance_feet_only() -> None:
    """The fr foot, lifted, presses against the scene's box: MuJoCo has that contact, the robot's
    own flags do not report it (only feet loaded on the terrain are stance feet)."""
    cfg = load_config()
    built = build_scene(load_scene(DEFAULT_SCENE))
    m, d = built.model, built.data
    world = SimWorld(m, d)
    robot = SimRobot(world, cfg.sim, 0.0, np.random.default_rng(0), plant=built.plant)
    robot.connect()
    world.advance_to(1.0)  # settle on four feet
    assert robot.read_state().foot_contacts == (True, True, True, True)
    fr = names.JOINTS.index("fr_hy")
    qadr = [m.jnt_qposadr[m.joint(n).id] for n in names.JOINTS]
    d.qpos[qadr[fr]] -= 0.5  # fr foot forward and up, off the ground
    d.qpos[qadr[fr + 1]] -= 0.3
    mujoco.mj_forward(m, d)
    foot = d.site_xpos[m.site("fr_foot_site").id].copy()
    assert foot[2] > 0.1
    obj = m.body(names.object_body(0))
    jadr = m.jnt_qposadr[obj.jntadr[0]]
    half_x = float(built.truth.objects[0].dims[0]) / 2
    d.qpos[jadr : jadr + 3] = foot + np.array([half_x + 0.036 - 0.004, 0.0, 0.0])  # box face 4 mm into the foot
    d.qpos[jadr + 3 : jadr + 7] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(m, d)
    foot_geom = m.geom("fr_foot").id
    obj_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == obj.id}
    touching = [
        c for c in d.contact[: d.ncon] if {int(c.geom1), int(c.geom2)} & obj_geoms and foot_geom in (c.geom1, c.geom2)
    ]
    assert touching, "set-up: the fr foot should touch the box in MuJoCo"
    flags = robot.foot_contacts()
    assert flags == (True, False, True, True), flags
    assert robot.read_state().foot_contacts == flags


def test_randomised_plant_differs_but_the_controller_model_is_nominal() -> None:
    scene = load_scene(DEFAULT_SCENE)
    assert scene.randomize.robot is not None
    desc = robot_description()
    nominal = build_scene(scene.model_copy(update={"randomize": scene.randomize.model_copy(update={"robot": None})}))
    masses = []
    for trial in range(3):
        built = build_scene(scene, trial=trial)
        p = built.plant
        assert not p.nominal
        spec = scene.randomize.robot
        assert spec.mass_scale[0] <= p.mass_scale <= spec.mass_scale[1]
        assert spec.command_latency_s[0] <= p.command_latency_s <= spec.command_latency_s[1]
        robot_mass = float(built.model.body_subtreemass[built.model.body(names.ROBOT_ROOT_BODY).id])
        assert robot_mass == pytest.approx(desc.total_mass_kg * p.mass_scale + p.payload_kg, rel=1e-6)
        jid = built.model.joint("fr_kn").id
        assert built.model.dof_frictionloss[built.model.jnt_dofadr[jid]] == pytest.approx(p.joint_friction[5])
        masses.append(robot_mass)
        assert build_scene(scene, trial=trial).plant.summary() == p.summary()  # same seed, same plant
    assert len(set(masses)) == 3  # a new draw per trial
    assert nominal.plant.nominal
    nominal_mass = float(nominal.model.body_subtreemass[nominal.model.body(names.ROBOT_ROOT_BODY).id])
    assert nominal_mass == pytest.approx(desc.total_mass_kg)
    assert RigidBodyModel().total_mass == pytest.approx(desc.total_mass_kg)  # the controller's model


def test_joint_commands_reach_the_actuators_after_the_plant_latency() -> None:
    from hal.types import JointCommand

    cfg = load_config()
    built = build_scene(load_scene(DEFAULT_SCENE))
    latency = built.plant.command_latency_s
    assert latency > 0
    world = SimWorld(built.model, built.data)
    robot = SimRobot(world, cfg.sim, 0.0, np.random.default_rng(0), plant=built.plant)
    robot.connect()
    world.advance_to(0.5)
    robot.enter_joint_control()
    act = [built.model.actuator(n).id for n in names.ACTUATORS]
    before = built.data.ctrl[act].copy()
    q = robot.read_state().joints.position
    d = robot.description
    robot.send_joint_command(JointCommand(q + 0.05, np.zeros(12), np.zeros(12), d.kp, d.kd))
    np.testing.assert_array_equal(built.data.ctrl[act], before)  # not yet at the actuators
    world.advance_to(world.time_s + latency - world.dt)
    np.testing.assert_array_equal(built.data.ctrl[act], before)
    world.advance_to(world.time_s + 2 * world.dt)
    assert np.abs(built.data.ctrl[act] - before).max() > 1.0  # kp × 0.05 rad arrived
