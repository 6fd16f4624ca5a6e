import sys; sys.path.insert(0, "/work/main")
import numpy as np
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
pol = sys.argv[1]
over = ["control.policy=learned", f"control.learned.policy_path={pol}"] if pol != "mb" else ["control.policy=model_based"]
cfg = load_config([], over)
for trial in range(3):
    for nominal in (True, False):
        sim = open_control_sim(cfg, seed=0, nominal=nominal, trial=trial)
        sim.norm_log = []
        r = run_sweep(sim, "fr")
        n = np.array(sim.norm_log)
        print(f"trial {trial} nominal {nominal}: rms {r.tracking_rms_m:.3f} flags {r.contact_flags} residual norm p50 {np.percentile(n[n>0],50) if (n>0).any() else 0:.2f} p95 {np.percentile(n[n>0],95) if (n>0).any() else 0:.2f} max {n.max():.2f}", flush=True)
