import sys; sys.path.insert(0, "/work/main")
import numpy as np, torch, yaml
from collections import defaultdict
from pathlib import Path
from pedipush.config import load_config
from pedipush.control.training.presets import TrainingPreset
from pedipush.control.training.pipeline import expert_control
from pedipush.control.training.export import make_sidecar
from pedipush.control.learned import PolicyIO
from pedipush.control.training.task import PedipulationTask
from pedipush.control.training.bc import student_fn
from pedipush.control.training.networks import make_actor
from cli.train_cmd import physics_factory
run = Path(sys.argv[1]); force = float(sys.argv[2]); steps = int(sys.argv[3]); drive = sys.argv[4] if len(sys.argv) > 4 else "student"
torch.set_num_threads(1)
p = TrainingPreset.model_validate(yaml.safe_load((run / "preset.yaml").read_text()))
cfg = load_config([], [])
phys = physics_factory(cfg)(16, force, 0.6, 555)
io = PolicyIO(make_sidecar(p, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control))
task = PedipulationTask(phys, io, p, expert_control(cfg, p), cfg.robot, seed=555)
a = make_actor(p, task.obs_dim, 12); a.load_state_dict(torch.load(run / "bc_actor.pt", weights_only=True)); a.eval()
st = student_fn(a)
err = defaultdict(list); falls = defaultdict(int)
for k in range(steps):
    x = task.obs_matrix(); y = task.expert_actions(); s = st(x)
    ph = [e.phase.value for e in task.experts]
    d = np.abs(s - y).max(axis=1) * p.action_scale
    for i in range(task.n): err[ph[i]].append(d[i])
    info = task.step(y if drive == "expert" else s)
    for i in np.flatnonzero(info.terminated): falls[ph[i]] += 1
for k, v in err.items(): print(f"{k:8s} n {len(v):6d} max|dq| mean {np.mean(v):.3f} p90 {np.percentile(v,90):.3f}")
print("falls by phase", dict(falls))
