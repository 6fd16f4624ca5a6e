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


class _BatchedLinear(torch.nn.Module):
    """K linear layers of the same shape applied to K stacked inputs: (K, B, i) → (K, B, o)."""

    def __init__(self, weight: torch.Tensor, bias: torch.Tensor) -> None:
        super().__init__()
        self.weight_t = torch.nn.Parameter(weight.transpose(1, 2).contiguous(), requires_grad=False)  # (K, i, o)
        self.bias = torch.nn.Parameter(bias.unsqueeze(1).contiguous(), requires_grad=False)  # (K, 1, o)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        return torch.nn.functional.elu(torch.bmm(h, self.weight_t) + self.bias)


class FusedMeanAction(torch.nn.Module):
    """The mean action of K actors (rsl-rl MLPModel: observation normaliser + ELU MLP), as one
    network of the same function: each member's normalisation (x − μ)/(σ + ε) folded into its
    first layer, the K first layers stacked into one matrix, the hidden layers run as batched
    matrix products, the K output layers and the mean as one matrix. A bagged ensemble of refits
    averages out each member's own fixed points. Fused, it is a handful of graph nodes instead of
    about 8·K (one ONNX Runtime call ~10 % faster than K separate networks averaged)."""

    def __init__(self, actors: list[Any]) -> None:
        super().__init__()
        firsts, hidden, lasts = [], [], []
        for a in actors:
            layers = list(a.mlp)
            linear = [m for m in layers if isinstance(m, torch.nn.Linear)]
            if not all(isinstance(m, torch.nn.ELU) for m in layers if not isinstance(m, torch.nn.Linear)):
                raise ValueError("FusedMeanAction needs ELU MLP actors")
            norm = a.obs_normalizer
            scale = 1.0 / (norm.std + norm.eps)
            w = linear[0].weight * scale
            firsts.append((w, linear[0].bias - w @ norm.mean))
            hidden.append(linear[1:-1])
            lasts.append(linear[-1])
        k = len(actors)
        self.k = k
        self.h1 = int(firsts[0][0].shape[0])
        with torch.no_grad():
            self.w_in_t = torch.nn.Parameter(torch.cat([w for w, _ in firsts]).T.contiguous(), requires_grad=False)
            self.b_in = torch.nn.Parameter(torch.cat([b for _, b in firsts]), requires_grad=False)
            self.hidden = torch.nn.ModuleList(
                _BatchedLinear(torch.stack([h[j].weight for h in hidden]), torch.stack([h[j].bias for h in hidden]))
                for j in range(len(hidden[0]))
            )
            w_out = torch.cat([m.weight for m in lasts], dim=1) / k  # (A, K·h_last)
            self.w_out_t = torch.nn.Parameter(w_out.T.contiguous(), requires_grad=False)
            self.b_out = torch.nn.Parameter(torch.stack([m.bias for m in lasts]).mean(0), requires_grad=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = torch.nn.functional.elu(x @ self.w_in_t + self.b_in)  # (B, K·h1)
        h = h.reshape(-1, self.k, self.h1).transpose(0, 1)  # (K, B, h1)
        for layer in self.hidden:
            h = layer(h)
        h = h.transpose(0, 1).reshape(h.shape[1], -1)  # (B, K·h_last)
        return h @ self.w_out_t + self.b_out


def export_policy(actor: Any, sidecar: PolicySidecar, out_dir: Path, stem: str = "policy") -> dict[str, Path]:
    """Write ``stem.pt`` (TorchScript), ``stem.onnx`` and their sidecar ``stem.yaml``; check they agree.

    ``actor`` is an rsl-rl MLPModel (observation normaliser + MLP + deterministic output), or a
    list of them: the files then compute their mean action (``FusedMeanAction``), checked
    against the members' own exports."""
    out_dir.mkdir(parents=True, exist_ok=True)
    actors = list(actor) if isinstance(actor, list | tuple) else [actor]
    n_in = int(actors[0].obs_dim)
    if len(actors) == 1:
        jit_module: torch.nn.Module = actors[0].as_jit()
        onnx_module: torch.nn.Module = actors[0].as_onnx()
    else:
        jit_module = onnx_module = FusedMeanAction(actors)
        x = torch.from_numpy(np.random.default_rng(0).normal(size=(16, n_in)).astype(np.float32))
        with torch.inference_mode():
            want = torch.stack([a.as_jit().eval()(x) for a in actors]).mean(0)
            err = float((onnx_module(x) - want).abs().max())
        if err > 1e-4:
            raise RuntimeError(f"fused ensemble differs from its members' mean action by {err:.2e}")
    jit_module = jit_module.to("cpu").eval()
    onnx_module = onnx_module.to("cpu").eval()
    pt = out_dir / f"{stem}.pt"
    torch.jit.script(jit_module).save(str(pt))
    onnx_path = out_dir / f"{stem}.onnx"
    torch.onnx.export(onnx_module, (torch.zeros(1, n_in),), str(onnx_path), export_params=True,
                      opset_version=18, input_names=["obs"], output_names=["actions"], dynamo=False,
                      dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}})  # fmt: skip
    write_sidecar(sidecar, pt.with_suffix(".yaml"))  # one sidecar for both (format from the suffix)
    _check_agree(pt, onnx_path, n_in)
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
