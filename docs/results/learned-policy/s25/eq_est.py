# old vs new ResidualContactEstimator on one recorded state stream (a disturbed sweep)
import sys, numpy as np, pickle
root = sys.argv[1]; sys.path.insert(0, root)
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
cfg = load_config(overrides=["control.policy=learned"])
sim = open_control_sim(cfg, seed=3, nominal=False, trial=3)
out = []
orig = sim.estimator.update
def upd(st):
    r = orig(st); out.append((r.in_contact, r.residual_norm_nm)); return r
sim.estimator.update = upd
run_sweep(sim, "fl", rng=np.random.default_rng(3))
pickle.dump(out, open(sys.argv[2], "wb"))
print(root, len(out), sum(c for c, _ in out))
