"""LearnedPedipulator: random MLPs and the shipped policy; joint-order map, scaling, guards."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from hal.fake import default_state
from hal.types import JOINT_NAMES, BodyState, JointState, RobotState
from pedipush.config import ConfigError, load_config
from pedipush.control.learned import LearnedPedipulator, spot_joint_name
from pedipush.control.observation import ObservationBuilder
from pedipush.control.settings import LearnedSettings

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

#: Isaac Lab's Spot joint order: grouped by joint type.
ISAAC_ORDER = [f"{leg}_{j}" for j in ("hx", "hy", "kn") for leg in ("fl", "fr", "hl", "hr")]
DEFAULT_POSE_ISAAC = [0.1, -0.1, 0.1, -0.1, 0.9, 0.9, 1.1, 1.1, -1.5, -1.5, -1.5, -1.5]


def _mlp(n_in: int, n_out: int = 12) -> torch.nn.Module:
    torch.manual_seed(0)
    return torch.nn.Sequential(
        torch.nn.Linear(n_in, 256),
        torch.nn.ELU(),
        torch.nn.Linear(256, 256),
        torch.nn.ELU(),
        torch.nn.Linear(256, 256),
        torch.nn.ELU(),
        torch.nn.Linear(256, n_out),
    )


def _export(tmp_path: Path, net: torch.nn.Module, n_in: int, **side: object) -> LearnedSettings:
    path = tmp_path / "policy.pt"
    torch.jit.trace(net.eval(), torch.zeros(1, n_in)).save(str(path))
    sidecar = {
        "joint_order": ISAAC_ORDER,
        "default_pose": DEFAULT_POSE_ISAAC,
        "action_scale": 0.5,
        "observation_scales": {"base_ang_vel": 0.25, "joint_vel": 0.05},
        "kp": 60.0,
        "kd": 1.5,
        "height_scan_points": 187,
    }
    sidecar.update(side)
    path.with_suffix(".yaml").write_text(yaml.safe_dump(sidecar))
    return LearnedSettings(policy_path=path)


@pytest.fixture
def cfg():  # type: ignore[no-untyped-def]
    return load_config()


def _state() -> RobotState:
    s = default_state()
    q = np.array(s.joints.position) + 0.01 * np.arange(12)
    dq = np.arange(12, dtype=float) - 6.0
    return RobotState(
        0.5, JointState(q, dq, np.zeros(12)), BodyState([0, 0, 0.46], [1, 0, 0, 0], [0.1, 0, 0], [0, 0, 0.4])
    )


def _with_output(net: torch.nn.Module, bias: np.ndarray) -> torch.nn.Module:
    last = net[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.as_tensor(bias, dtype=torch.float32))
    return net


def test_joint_name_spellings() -> None:
    assert spot_joint_name("fl_hx") == "fl.hx"
    assert spot_joint_name("front_right_knee") == "fr.kn"
    assert spot_joint_name("hr.hy") == "hr.hy"
    with pytest.raises(ValueError):
        spot_joint_name("fl_ankle")


def test_observation_ordering_and_scaling(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    builder = ObservationBuilder(cfg.control.height_scan)
    n = builder.size
    assert n == 50 + 187
    pol = LearnedPedipulator(_export(tmp_path, _mlp(n), n), cfg.robot, 187)
    obs = builder.build(_state(), foot_target_odom=[0.6, -0.2, 0.2], leg="fr")
    x = pol.observation_vector(obs)
    assert x.shape == (n,)
    np.testing.assert_allclose(x[3:6], [0, 0, 0.1])  # yaw rate 0.4 × scale 0.25
    np.testing.assert_allclose(x[6:9], [0, 0, -1])
    # joint_pos section is in Isaac order, relative to the sidecar default pose
    q_spot = np.array(_state().joints.position)
    for k, name in enumerate(ISAAC_ORDER):
        i = JOINT_NAMES.index(spot_joint_name(name))
        assert x[9 + k] == pytest.approx(q_spot[i] - DEFAULT_POSE_ISAAC[k])
        assert x[21 + k] == pytest.approx(0.05 * (i - 6.0))
    np.testing.assert_allclose(x[33:36], [0.6, -0.2, 0.2 - 0.46])
    np.testing.assert_allclose(x[36:38], [0, 1])
    np.testing.assert_allclose(x[38:50], 0)  # last action after reset
    np.testing.assert_allclose(x[50:], 0.46 - 0.0 - 0.5)  # flat ground height scan


def test_action_mapping_isaac_to_spot_and_last_action(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    n = ObservationBuilder(cfg.control.height_scan).size
    bias = 0.1 * np.arange(12)
    pol = LearnedPedipulator(_export(tmp_path, _with_output(_mlp(n), bias), n), cfg.robot, 187)
    obs = ObservationBuilder(cfg.control.height_scan).build(_state())
    cmd = pol.act(obs)
    for k, name in enumerate(ISAAC_ORDER):
        i = JOINT_NAMES.index(spot_joint_name(name))
        expect = np.clip(DEFAULT_POSE_ISAAC[k] + 0.5 * bias[k], pol.limits.lower[i], pol.limits.upper[i])
        assert cmd.position[i] == pytest.approx(expect, abs=1e-6)
    np.testing.assert_allclose(cmd.kp, 60.0)
    np.testing.assert_allclose(pol.observation_vector(obs)[38:50], bias, atol=1e-6)
    pol.reset()
    np.testing.assert_allclose(pol.last_action, 0)


def test_nan_output_gives_safe_stand(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    n = ObservationBuilder(cfg.control.height_scan).size
    bias = np.zeros(12)
    bias[3] = np.nan
    pol = LearnedPedipulator(_export(tmp_path, _with_output(_mlp(n), bias), n), cfg.robot, 187)
    cmd = pol.act(ObservationBuilder(cfg.control.height_scan).build(_state()))
    np.testing.assert_allclose(cmd.position, cfg.robot.standing_pose.per_joint())
    assert pol.guard_trips == 1 and cmd.is_finite()


def test_output_clamped_to_joint_limits(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    n = ObservationBuilder(cfg.control.height_scan).size
    pol = LearnedPedipulator(_export(tmp_path, _with_output(_mlp(n), np.full(12, 50.0)), n), cfg.robot, 187)
    cmd = pol.act(ObservationBuilder(cfg.control.height_scan).build(_state()))
    np.testing.assert_allclose(cmd.position, pol.limits.upper)


def test_wrong_output_size_and_scan_mismatch(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    n = ObservationBuilder(cfg.control.height_scan).size
    pol = LearnedPedipulator(_export(tmp_path, _mlp(n, 11), n), cfg.robot, 187)
    cmd = pol.act(ObservationBuilder(cfg.control.height_scan).build(_state()))
    assert pol.guard_trips == 1
    np.testing.assert_allclose(cmd.position, cfg.robot.standing_pose.per_joint())
    with pytest.raises(ConfigError, match="scan points"):
        LearnedPedipulator(_export(tmp_path, _mlp(n), n, height_scan_points=100), cfg.robot, 187)
    with pytest.raises(ConfigError, match="joint_order"):
        LearnedPedipulator(_export(tmp_path, _mlp(n), n, joint_order=[*ISAAC_ORDER[:11], "fl_hx"]), cfg.robot, 187)


def test_factory_builds_both_policies(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from pedipush.control.learned import LearnedPedipulator as Learned
    from pedipush.control.model_based import ModelBasedPedipulator
    from pedipush.control.pedipulator import Pedipulator
    from pedipush.control.policies import make_pedipulator

    default = make_pedipulator(cfg)
    assert isinstance(default, ModelBasedPedipulator) and isinstance(default, Pedipulator)
    n = ObservationBuilder(cfg.control.height_scan).size
    settings = _export(tmp_path, _mlp(n), n)
    learned_cfg = load_config(
        overrides=["control.policy=learned", f"control.learned.policy_path={settings.policy_path}"]
    )
    pol = make_pedipulator(learned_cfg)
    assert isinstance(pol, Learned) and isinstance(pol, Pedipulator)
    with pytest.raises(ConfigError, match="policy_path"):
        load_config(overrides=["control.policy=learned", "control.learned.policy_path=null"])
    shipped = make_pedipulator(load_config(overrides=["control.policy=learned"]))
    assert isinstance(shipped, Learned) and shipped.sidecar.joint_order[:4] == ISAAC_ORDER[:4]
    with pytest.raises(ConfigError, match="control_rate_hz"):
        make_pedipulator(
            load_config(
                overrides=[
                    "control.policy=learned",
                    f"control.learned.policy_path={settings.policy_path}",
                    "runtime.rates_hz.control=100",
                ]
            )
        )


def _spot_order_copy(net: torch.nn.Module, p2s: np.ndarray, n_in: int) -> torch.nn.Module:
    """The same network re-indexed for Spot joint order: permute the joint sections of the
    input (joint_pos, joint_vel, last_action) and the output rows."""
    s2p = np.argsort(p2s)  # policy vector = spot vector[s2p]
    perm_in = np.arange(n_in)
    for start in (9, 21, 38):  # OBS layout: 3+3+3 | joint_pos 12 | joint_vel 12 | 3 + 2 | last_action 12
        perm_in[start : start + 12] = start + s2p
    first = torch.nn.Linear(n_in, n_in, bias=False)
    last = torch.nn.Linear(12, 12, bias=False)
    with torch.no_grad():
        first.weight.copy_(torch.eye(n_in)[perm_in])
        last.weight.copy_(torch.eye(12)[p2s])
    return torch.nn.Sequential(first, net, last)


def test_shipped_policy_isaac_order_matches_spot_order_export(cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The shipped policy is in Isaac Lab's order (grouped by joint type). The same network
    re-indexed to Spot's order with a Spot-order sidecar must command the same joints."""
    from pedipush.control.learned import load_sidecar
    from pedipush.control.settings import SHIPPED_POLICY

    side = load_sidecar(SHIPPED_POLICY.with_suffix(".yaml"))
    assert [spot_joint_name(n) for n in side.joint_order] != list(JOINT_NAMES)  # really permuted
    p2s = side.policy_to_spot()
    builder = ObservationBuilder(cfg.control.height_scan)
    n = builder.size
    isaac = LearnedPedipulator(LearnedSettings(policy_path=SHIPPED_POLICY), cfg.robot, n - 50)
    net = torch.jit.load(str(SHIPPED_POLICY.with_suffix(".pt")))  # the ONNX file's TorchScript twin
    spot_net = _spot_order_copy(net, p2s, n)
    path = tmp_path / "spot_order.pt"
    torch.jit.trace(spot_net.eval(), torch.zeros(1, n)).save(str(path))
    spot_side = side.model_dump()
    spot_side["joint_order"] = [j.replace(".", "_") for j in JOINT_NAMES]
    spot_side["default_pose"] = np.asarray(side.default_pose)[p2s].tolist()
    path.with_suffix(".yaml").write_text(yaml.safe_dump(spot_side))
    spot = LearnedPedipulator(LearnedSettings(policy_path=path), cfg.robot, n - 50)
    for k in range(3):
        obs = builder.build(_state(), foot_target_odom=[0.6, -0.2 + 0.05 * k, 0.2], leg="fr")
        a, b = isaac.act(obs), spot.act(obs)
        np.testing.assert_allclose(a.position, b.position, atol=1e-5)
        np.testing.assert_allclose(isaac.last_action[p2s], spot.last_action, atol=1e-5)
    # and it is not the identity: the Isaac-order hx group drives all four hx joints
    assert not np.allclose(isaac.last_action, isaac.last_action[p2s])


def test_shipped_onnx_policy_acts_as_its_torchscript_twin(cfg) -> None:  # type: ignore[no-untyped-def]
    """The runtime loads the shipped ONNX file; the TorchScript file shipped beside it (the
    Isaac-order test above, users' own tooling) must command the same joints."""
    from pedipush.control.settings import SHIPPED_POLICY

    assert SHIPPED_POLICY.suffix == ".onnx"
    builder = ObservationBuilder(cfg.control.height_scan)
    n = builder.size - 50
    onnx = LearnedPedipulator(LearnedSettings(policy_path=SHIPPED_POLICY), cfg.robot, n)
    ts = LearnedPedipulator(LearnedSettings(policy_path=SHIPPED_POLICY.with_suffix(".pt")), cfg.robot, n)
    for k in range(4):
        obs = builder.build(_state(), foot_target_odom=[0.6, -0.25 + 0.05 * k, 0.2], leg="fr" if k % 2 else None)
        np.testing.assert_allclose(onnx.act(obs).position, ts.act(obs).position, atol=1e-5)
        np.testing.assert_allclose(onnx.last_action, ts.last_action, atol=1e-5)
