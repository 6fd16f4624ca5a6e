"""Distil an ensemble file into one actor: refit_loop.py's data and weights, labels = the ensemble's actions.
usage: distil.py RUN OUT ENSEMBLE.pt EPOCHS FILE.npz[:W]..."""
import sys
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from pedipush.config import load_config
from pedipush.control.training.bc import fit
from pedipush.control.training.export import export_policy, make_sidecar
from pedipush.control.training.networks import freeze_normalizer, make_actor
from pedipush.control.training.presets import TrainingPreset

torch.set_num_threads(1); torch.manual_seed(0)
run, out, ens, epochs = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])
p = TrainingPreset.model_validate(yaml.safe_load((run / "preset.yaml").read_text()))
cfg = load_config([], [])
d = [np.load(f) for f in sorted(run.glob("bc_data_*.npz"))]
x = [a["x"] for a in d]; w = [a["w"] for a in d]
for arg in sys.argv[5:]:
    f, _, fw = arg.partition(":")
    a = np.load(f); x.append(a["x"]); w.append(a["w"] * float(fw or 3))
x, w = np.concatenate(x), np.concatenate(w)
net = torch.jit.load(ens)
with torch.inference_mode():
    y = np.concatenate([net(torch.from_numpy(x[k:k + 65536].astype(np.float32))).numpy() for k in range(0, len(x), 65536)]).astype(x.dtype)
print("samples", len(x), flush=True)
actor = make_actor(p, x.shape[1], 12)
actor.load_state_dict(torch.load(run / "bc_actor.pt", weights_only=True))
t = time.time()
print("mse", fit(actor, x, y, p.bc.model_copy(update={"epochs": epochs}), 0, w), "fit s", time.time() - t)
freeze_normalizer(actor); actor.eval()
sc = make_sidecar(p, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control)
print(export_policy(actor, sc, out))
