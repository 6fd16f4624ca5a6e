"""Ship-format ensemble of exported policies (session 24): OUT/policy.{pt,onnx,yaml} compute the mean
action of the members (pedipush.control.training.export.FusedMeanAction), checked against the members.
usage: ensemble.py RUN OUT MEMBER.pt...   (RUN: the cpu-small run whose preset the members share)"""
import sys
from pathlib import Path

import numpy as np
import torch
import yaml

from pedipush.config import load_config
from pedipush.control.training.export import actor_from_torchscript, export_policy, make_sidecar
from pedipush.control.training.presets import TrainingPreset

run, out, members = Path(sys.argv[1]), Path(sys.argv[2]), [Path(a) for a in sys.argv[3:]]
p = TrainingPreset.model_validate(yaml.safe_load((run / "preset.yaml").read_text()))
cfg = load_config([], [])
sc = make_sidecar(p, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control)
obs_dim = int(torch.jit.load(str(members[0])).state_dict()["obs_normalizer._mean"].shape[-1])
actors = [actor_from_torchscript(m, p, obs_dim, len(sc.joint_order)) for m in members]
files = export_policy(actors, sc, out)
x = torch.from_numpy(np.random.default_rng(1).normal(size=(64, obs_dim)).astype(np.float32))
want = torch.stack([torch.jit.load(str(m))(x) for m in members]).mean(0)
got = torch.jit.load(str(files["torchscript"]))(x)
print(files, "max |ensemble - mean of members|", float((got - want).abs().max()))
