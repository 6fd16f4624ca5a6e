"""Export a trained actor as TorchScript and ONNX with the YAML sidecar LearnedPedipulator reads."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from hal.types import LEG_NAMES
from pedipush.config import RobotConfig
from pedipush.control.learned import PolicySidecar
from pedipush.control.observation import OBS_TERMS
from pedipush.control.training.networks import freeze_normalizer, make_actor
from pedipush.control.training.presets import TrainingPreset

log = logging.getLogger(__name__)

#: Isaac Lab's joint order for Spot: grouped by joint type, legs fl, fr, hl, hr within a group.
ISAAC_JOINT_ORDER: tuple[str, ...] = tuple(f"{leg}_{j}" for j in ("hx", "hy", "kn") for leg in LEG_NAMES)
#: Observation scales (Isaac Lab practice) applied before the network's own normalisation.
OBSERVATION_SCALES: dict[str, float] = {"base_ang_vel": 0.25, "joint_vel": 0.05}


def make_sidecar(preset: TrainingPreset, robot: RobotConfig, height_scan_points: int,
                 control_rate_hz: float) -> PolicySidecar:  # fmt: skip
    """The sidecar of a policy trained with ``preset``: Isaac Lab joint order, standing default."""
    standing = dict(zip((n.replace(".", "_") for n in robot.joint_names), robot.standing_pose.per_joint(),
                        strict=True))  # fmt: skip
    return PolicySidecar(
        format=None,
        observation_terms=list(OBS_TERMS),
        observation_scales=dict(OBSERVATION_SCALES),
        height_scan_points=height_scan_points,
        joint_order=list(ISAAC_JOINT_ORDER),
        default_pose=[float(standing[n]) for n in ISAAC_JOINT_ORDER],
        action_scale=preset.action_scale,
        kp=preset.kp,
        kd=preset.kd,
        control_rate_hz=control_rate_hz,
    )


def write_sidecar(sidecar: PolicySidecar, path: Path) -> None:
    data = sidecar.model_dump(exclude={"format"})
    path.write_text(yaml.safe_dump(data, sort_keys=False))


class MeanAction(torch.nn.Module):
    """The mean action of several exported actors (a bagged ensemble of refits: each member's
    own fixed points and biases average out). Scriptable and traceable for ONNX."""

    def __init__(self, members: list[torch.nn.Module], num_actions: int) -> None:
        super().__init__()
        self.members = torch.nn.ModuleList(members)
        self.num_actions = num_actions

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = torch.zeros(x.shape[0], self.num_actions, dtype=x.dtype)
        for m in self.members:
            out = out + m(x)
        return out / len(self.members)


def export_policy(actor: Any, sidecar: PolicySidecar, out_dir: Path, stem: str = "policy") -> dict[str, Path]:
    """Write ``stem.pt`` (TorchScript), ``stem.onnx`` and their sidecar ``stem.yaml``; check they agree.

    ``actor`` is an rsl-rl MLPModel (observation normaliser + MLP + deterministic output), or a
    list of them: the files then compute their mean action (``MeanAction``)."""
    actors = list(actor) if isinstance(actor, list | tuple) else [actor]
    n_act = len(sidecar.joint_order)

    def one(ms: list[Any]) -> torch.nn.Module:
        m = ms[0] if len(ms) == 1 else MeanAction(ms, n_act)
        return m.to("cpu").eval()

    out_dir.mkdir(parents=True, exist_ok=True)
    jit_module = one([a.as_jit() for a in actors])
    pt = out_dir / f"{stem}.pt"
    torch.jit.script(jit_module).save(str(pt))
    onnx_members = [a.as_onnx() for a in actors]
    first = onnx_members[0]
    onnx_module = one(onnx_members)
    onnx_path = out_dir / f"{stem}.onnx"
    torch.onnx.export(onnx_module, first.get_dummy_inputs(), str(onnx_path), export_params=True,
                      opset_version=18, input_names=first.input_names,
                      output_names=first.output_names, dynamo=False,
                      dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}})  # fmt: skip
    write_sidecar(sidecar, pt.with_suffix(".yaml"))  # one sidecar for both (format from the suffix)
    _check_agree(pt, onnx_path, first.input_size)
    return {"torchscript": pt, "onnx": onnx_path}


def actor_from_torchscript(path: Path, preset: TrainingPreset, obs_dim: int, num_actions: int) -> Any:
    """An rsl-rl MLPModel with the weights and observation statistics of an exported TorchScript
    policy (as ``export_policy`` writes it), e.g. to build an ensemble from shipped files."""
    actor = make_actor(preset, obs_dim, num_actions)
    state = torch.jit.load(str(path), map_location="cpu").state_dict()
    missing, unexpected = actor.load_state_dict(state, strict=False)
    if unexpected or any(not k.startswith("distribution") for k in missing):
        raise ValueError(f"{path}: not an exported actor of this layout (missing {missing}, unexpected {unexpected})")
    freeze_normalizer(actor)
    return actor.eval()


def _check_agree(pt: Path, onnx_path: Path, n_in: int) -> None:
    import onnxruntime as ort

    x = np.random.default_rng(0).normal(size=(4, n_in)).astype(np.float32)
    y_pt = torch.jit.load(str(pt))(torch.from_numpy(x)).detach().numpy()
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    y_onnx = sess.run(None, {sess.get_inputs()[0].name: x})[0]
    err = float(np.abs(y_pt - y_onnx).max())
    if err > 1e-4:
        raise RuntimeError(f"TorchScript and ONNX exports disagree by {err:.2e}")
    log.info("exported %s and %s (max disagreement %.1e)", pt, onnx_path, err)
