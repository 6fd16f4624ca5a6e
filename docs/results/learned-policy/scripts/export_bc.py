"""Export a run's BC/DAgger actor (before PPO): python export_bc.py RUN_DIR"""
import sys, json, yaml; sys.path.insert(0, "/work/main")
from pathlib import Path
import torch
from pedipush.config import load_config
from pedipush.control.training.presets import TrainingPreset
from pedipush.control.training.export import export_policy, make_sidecar
from pedipush.control.training.networks import freeze_normalizer, make_actor
run = Path(sys.argv[1]); cfg = load_config()
preset = TrainingPreset.model_validate(yaml.safe_load((run / "preset.yaml").read_text()))
obs_dim = json.loads((run / "metrics.json").read_text())["obs_dim"]
sidecar = make_sidecar(preset, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control)
actor = make_actor(preset, obs_dim, 12)
actor.load_state_dict(torch.load(run / "bc_actor.pt", weights_only=True))
freeze_normalizer(actor); actor.eval()
print(export_policy(actor, sidecar, run / "export_bc"))
