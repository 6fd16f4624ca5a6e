"""Tick of the shipped policy: TorchScript as loaded before (unfrozen), frozen (now), ONNX; interleaved."""
import time, numpy as np, sys, torch
import pedipush.control.learned as L
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
now = L._load_network
def unfrozen(path, fmt, threads):
    torch.set_num_threads(threads)
    m = torch.jit.load(str(path), map_location="cpu").eval()
    def run(x):
        with torch.inference_mode():
            return np.asarray(m(torch.from_numpy(x.astype(np.float32)).unsqueeze(0)).squeeze(0).numpy(), dtype=np.float64)
    return run
R = {}
reps, per = int(sys.argv[1]), int(sys.argv[2])
for rep in range(reps):
  for name, ov, patch in (("torchscript unfrozen", [], unfrozen), ("torchscript frozen", [], now), ("onnx", ["control.learned.policy_path=configs/policies/pedipulation.onnx"], now)):
    L._load_network = patch
    cfg = load_config(overrides=["control.policy=learned"] + ov)
    for k in range(per):
        sim = open_control_sim(cfg, seed=k, nominal=True, trial=k)
        run_sweep(sim, ("fl", "fr")[k % 2], rng=np.random.default_rng(k))
        R.setdefault(name, []).extend(sim.tick_s)
for name, v in R.items():
    a = np.array(v) * 1e3
    print(f"| {name} | {len(a)} | {np.percentile(a,50):.3f} | {np.percentile(a,99):.3f} |")
