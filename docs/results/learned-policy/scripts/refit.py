"""Refit a fresh actor on rounds [0, K] of a run's saved data: python refit.py RUN K OUT"""
import sys; sys.path.insert(0, "/work/main")
from pathlib import Path
import numpy as np, torch, yaml
from pedipush.config import load_config
from pedipush.control.training.presets import TrainingPreset
from pedipush.control.training.export import export_policy, make_sidecar
from pedipush.control.training.networks import make_actor
from pedipush.control.training.bc import fit
torch.set_num_threads(1); torch.manual_seed(0)
run = Path(sys.argv[1]); K = int(sys.argv[2]); out = Path(sys.argv[3])
p = TrainingPreset.model_validate(yaml.safe_load((run / "preset.yaml").read_text()))
cfg = load_config([], [])
d = [np.load(run / f"bc_data_{k}.npz") for k in range(K + 1)]
x = np.concatenate([a["x"] for a in d]); y = np.concatenate([a["y"] for a in d])
w = np.concatenate([a["w"] for a in d]) if "w" in d[0] else None
a = make_actor(p, x.shape[1], 12)
print("mse", fit(a, x, y, p.bc, 0, w))
sc = make_sidecar(p, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control)
print(export_policy(a, sc, out))
