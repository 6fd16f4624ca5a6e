"""Refit on a run's BC data + loop-DAgger data: refit_loop.py RUN OUT LOOP_WEIGHT EPOCHS LOOP.npz[:WEIGHT]...
(a file's own :WEIGHT, session 23, replaces LOOP_WEIGHT for it). With LABELS=POLICY.pt in the
environment (session 24) the labels are that policy's actions instead of the expert's: a
distillation of it onto the same inputs."""
import os
import sys, time
from pathlib import Path
import numpy as np, torch, yaml
from pedipush.config import load_config
from pedipush.control.training.presets import TrainingPreset
from pedipush.control.training.export import export_policy, make_sidecar
from pedipush.control.training.networks import make_actor, freeze_normalizer
from pedipush.control.training.bc import fit
torch.set_num_threads(1); torch.manual_seed(0)
run = Path(sys.argv[1]); out = Path(sys.argv[2]); lw = float(sys.argv[3]); epochs = int(sys.argv[4])
p = TrainingPreset.model_validate(yaml.safe_load((run / "preset.yaml").read_text()))
cfg = load_config([], [])
d = [np.load(f) for f in sorted(run.glob("bc_data_*.npz"))]
x = [a["x"] for a in d]; y = [a["y"] for a in d]; w = [a["w"] for a in d]
nl = 0
for arg in sys.argv[5:]:
    f, _, fw = arg.partition(":")
    a = np.load(f); x.append(a["x"]); y.append(a["y"]); w.append(a["w"] * (float(fw) if fw else lw)); nl += len(a["x"])
x, y, w = np.concatenate(x), np.concatenate(y), np.concatenate(w)
if os.environ.get("LABELS"):
    net = torch.jit.load(os.environ["LABELS"])
    with torch.inference_mode():
        y = np.concatenate([net(torch.from_numpy(x[k : k + 65536])).numpy() for k in range(0, len(x), 65536)])
print("samples", len(x), "loop", nl, flush=True)
actor = make_actor(p, x.shape[1], 12)
actor.load_state_dict(torch.load(run / "bc_actor.pt", weights_only=True))
t = time.time()
print("mse", fit(actor, x, y, p.bc.model_copy(update={"epochs": epochs}), 0, w), "fit s", time.time() - t)
freeze_normalizer(actor); actor.eval()
sc = make_sidecar(p, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control)
print(export_policy(actor, sc, out))
