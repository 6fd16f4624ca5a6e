"""The MuJoCo training physics: standing holds, stairs match their height function, termination."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pedipush.config import load_config
from sim_backend.spot_model import FOOT_RADIUS_M
from sim_backend.training_env import PedipulationTrainingEnv, TrainingEnvSettings


@pytest.fixture(scope="module")
def cfg():  # type: ignore[no-untyped-def]
    return load_config()


def test_stand_command_holds_and_stairs_match_heights(cfg) -> None:  # type: ignore[no-untyped-def]
    env = PedipulationTrainingEnv(TrainingEnvSettings.from_sim(cfg.sim, num_envs=3, stairs_fraction=1.0,
                                                               foot_force_max_n=0.0), cfg.robot, seed=0)  # fmt: skip
    kp = np.array(cfg.robot.kp.per_joint()) * 2
    kd = np.array(cfg.robot.kd.per_joint()) * 4
    q0 = np.array(cfg.robot.standing_pose.per_joint())
    for _ in range(50):  # 1 s of plain PD at the standing pose
        res = env.step(np.tile(q0, (3, 1)), np.zeros((3, 12)), np.zeros((3, 12)), kp, kd)
        assert not res.terminated.any()
    for i in range(3):
        st = env.state(i)
        assert 0.3 < st.body.position[2] < 0.6
        terrain = env.terrain(i)
        assert terrain.stairs
        ep = env.episodes[i]
        for x in (terrain.x0_m + 0.05, terrain.x0_m + terrain.run_m + 0.05):
            geomid = np.array([-1], dtype=np.int32)
            dist = mujoco.mj_ray(ep.model, ep.data, np.array([x, 0.0, 2.0]), np.array([0.0, 0.0, -1.0]),
                                 None, 1, -1, geomid)  # fmt: skip
            assert 2.0 - dist == pytest.approx(terrain.heights(np.array([[x, 0.0]]))[0], abs=1e-6)


def test_on_stairs_starts_stand_on_the_treads_pitched_and_hold(cfg) -> None:  # type: ignore[no-untyped-def]
    n = 6
    env = PedipulationTrainingEnv(TrainingEnvSettings.from_sim(cfg.sim, num_envs=n, stairs_fraction=1.0,
                                                               on_stairs_fraction=1.0, foot_force_max_n=0.0),
                                  cfg.robot, seed=3)  # fmt: skip
    pitched = 0
    for i in range(n):
        feet, terrain = env.foot_positions(i), env.terrain(i)
        ground = terrain.heights(feet[:, :2])
        # every foot sphere rests on the terrain below it (the stance is the nominal model's: the
        # randomised plant's links differ by millimetres)
        assert np.allclose(feet[:, 2] - ground, FOOT_RADIUS_M, atol=4e-3)
        if ground[:2].mean() > ground[2:].mean() + 0.1:
            pitched += 1
            assert env.state(i).body.rotation()[2, 0] > 0.2  # nose up: the body pitched with the treads
    assert pitched >= n // 2
    kp = np.array(cfg.robot.kp.per_joint()) * 2  # stiff plain PD, as above (no gravity feed-forward)
    kd = np.array(cfg.robot.kd.per_joint()) * 4
    q0 = np.stack([env.state(i).joints.position for i in range(n)])
    before = np.stack([env.foot_positions(i) for i in range(n)])
    for _ in range(50):  # 1 s of PD at the start pose: the stance holds (flat starts slide ~1.5 cm)
        res = env.step(q0, np.zeros((n, 12)), np.zeros((n, 12)), kp, kd)
        assert not res.terminated.any()
    moved = np.linalg.norm(np.stack([env.foot_positions(i) for i in range(n)]) - before, axis=2)
    assert moved.max() < 0.03, moved
    assert res.tilt_deg.max() < 5.0  # the tilt that terminates is from the start attitude, not from vertical


def test_tilt_and_trunk_contact_terminate_and_reset_restores(cfg) -> None:  # type: ignore[no-untyped-def]
    env = PedipulationTrainingEnv(TrainingEnvSettings.from_sim(cfg.sim, num_envs=2), cfg.robot, seed=1)
    q0 = np.tile(np.array(cfg.robot.standing_pose.per_joint()), (2, 1))
    kp, kd = np.array(cfg.robot.kp.per_joint()), np.array(cfg.robot.kd.per_joint())
    zero = np.zeros((2, 12))
    d0, d1 = env.episodes[0].data, env.episodes[1].data
    d0.qpos[3:7] = [np.cos(0.35), np.sin(0.35), 0.0, 0.0]  # rolled 40°
    d1.qpos[2] = 0.08  # trunk on the ground
    res = env.step(q0, zero, zero, kp, kd)
    assert res.terminated.all()
    assert res.tilt_deg[0] > 30 and res.trunk_contact[1]
    env.reset(0)
    assert env.time_s(0) == 0.0 and env.state(0).body.position[2] > 0.4
    assert not env.step(q0, zero, zero, kp, kd).terminated[0]


def test_foot_force_disturbs_only_the_flagged_leg(cfg) -> None:  # type: ignore[no-untyped-def]
    """The force acts on the flagged leg's foot only, and goes on foot_force_release_s after the
    command clears (a disturbance during the put-down), then stops."""
    s = TrainingEnvSettings.from_sim(cfg.sim, num_envs=1, foot_force_zero_prob=0.0, foot_force_release_s=(0.05, 0.05))
    env = PedipulationTrainingEnv(s, cfg.robot, seed=2)
    q0 = np.tile(np.array(cfg.robot.standing_pose.per_joint()), (1, 1))
    kp, kd = np.array(cfg.robot.kp.per_joint()), np.array(cfg.robot.kd.per_joint())
    env.set_disturbed_leg(0, "fr")
    env.step(q0, np.zeros((1, 12)), np.zeros((1, 12)), kp, kd)
    ep = env.episodes[0]
    f = ep.data.xfrc_applied[ep.model.body("fr_lleg").id, :3].copy()
    assert np.linalg.norm(f) > 0 and np.abs(f).max() <= 50.0
    assert np.count_nonzero(ep.data.xfrc_applied) == np.count_nonzero(ep.data.xfrc_applied[ep.model.body("fr_lleg").id])
    env.set_disturbed_leg(0, None)  # at t = 0.02 s: the force goes on to 0.07 s
    for _ in range(3):
        env.step(q0, np.zeros((1, 12)), np.zeros((1, 12)), kp, kd)
        assert np.array_equal(ep.data.xfrc_applied[ep.model.body("fr_lleg").id, :3], f)
        env.set_disturbed_leg(0, None)
    env.step(q0, np.zeros((1, 12)), np.zeros((1, 12)), kp, kd)
    assert not ep.data.xfrc_applied.any()
    env.set_disturbed_leg(0, None)
    env.step(q0, np.zeros((1, 12)), np.zeros((1, 12)), kp, kd)
    assert not ep.data.xfrc_applied.any() and ep.disturbed_leg is None


def test_plant_randomisation_latency_and_sensing_noise(cfg) -> None:  # type: ignore[no-untyped-def]
    """Joint damping / friction drawn per episode; a new command reaches the actuators only after
    the episode's latency (the previous one acts until then); the body state carries IMU noise."""
    s = TrainingEnvSettings.from_sim(cfg.sim, num_envs=2, command_latency_s=(0.01, 0.01))
    assert s.imu_attitude_bias_deg == cfg.sim.imu_attitude_bias_deg  # the plant's sensor model
    env = PedipulationTrainingEnv(s, cfg.robot, seed=3)
    ep = env.episodes[0]
    dof = ep.model.jnt_dofadr[1:]  # the 12 leg joints after the free joint
    assert (ep.model.dof_frictionloss[dof] > 0).all() and (ep.model.dof_frictionloss[dof] <= 0.5).all()
    assert ep.latency_steps == 5  # 10 ms at the 2 ms timestep
    q0 = np.tile(np.array(cfg.robot.standing_pose.per_joint()), (2, 1))
    kp, kd = np.array(cfg.robot.kp.per_joint()), np.array(cfg.robot.kd.per_joint())
    zero = np.zeros((2, 12))
    env.step(q0, zero, zero, kp, kd)
    seen: list[float] = []
    real_step = mujoco.mj_step

    def spy(m, d, nstep=1):  # type: ignore[no-untyped-def]
        if m is ep.model:
            seen.append(float(d.ctrl[0]))
        real_step(m, d, nstep=nstep)

    bent = q0.copy()
    bent[:, 0] += 0.2
    mujoco.mj_step = spy
    try:
        env.step(bent, zero, zero, kp, kd)
    finally:
        mujoco.mj_step = real_step
    assert seen == pytest.approx([kp[0] * q0[0, 0], kp[0] * bent[0, 0]])  # old command first, then the new
    quats = np.array([env.state(0).body.quaternion for _ in range(20)])
    assert quats.std(axis=0).max() > 0  # white attitude noise per reading
    assert np.degrees(2 * np.arccos(np.clip(np.abs(quats @ ep.data.qpos[3:7]), 0, 1))).max() < 1.0
