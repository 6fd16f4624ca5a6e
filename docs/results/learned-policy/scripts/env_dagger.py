"""DAgger in the training env with a shipped-format student (session 23): the student drives each
env step w.p. 1 - BETA, the model-based expert labels every step (bc.collect, the BC rounds' code).
usage: env_dagger.py STUDENT.pt BETA STEPS_PER_ENV FORCE_N SEED OUT.npz
(run from the repo root with PYTHONPATH=.; OUT.npz holds x, y, w as the BC rounds' data files)"""
import sys, time
from pathlib import Path
import numpy as np, torch
from cli.train_cmd import physics_factory
from pedipush.config import load_config
from pedipush.control.learned import PolicyIO
from pedipush.control.training.bc import collect
from pedipush.control.training.export import make_sidecar
from pedipush.control.training.pipeline import expert_control
from pedipush.control.training.presets import PRESETS
from pedipush.control.training.task import PedipulationTask

student_path, beta, steps, force, seed, out = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5]), Path(sys.argv[6])
torch.set_num_threads(1)
p = PRESETS["cpu-small"]
cfg = load_config()
io = PolicyIO(make_sidecar(p, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control))
task = PedipulationTask(physics_factory(cfg)(p.env, force, seed), io, p, expert_control(cfg, p), cfg.robot, seed=seed)
net = torch.jit.load(student_path, map_location="cpu")

def student(x):
    with torch.inference_mode():
        return net(torch.from_numpy(x.astype(np.float32))).numpy().astype(np.float64)

t0 = time.time()
x, y, w, st = collect(task, student, beta, steps, np.random.default_rng(seed), p.bc.dart_noise if beta >= 1 else 0.0,
                      None, p.bc.phase_weights)
np.savez_compressed(out, x=x, y=y, w=w)
print(f"{out.name}: {st} wall {time.time() - t0:.0f} s", flush=True)
