"""Bench tick of several policy files on the same disturbed runs, interleaved (session 24).
usage: prof5.py REPS RUNS NAME=PATH...   (from the repo root, PYTHONPATH=.)"""
import sys

import numpy as np

from cli.bench.control_harness import open_control_sim, run_sweep
from pedipush.config import load_config

reps, per = int(sys.argv[1]), int(sys.argv[2])
pols = [a.split("=", 1) for a in sys.argv[3:]]
R = {}
for rep in range(reps):
    for name, path in pols:
        cfg = load_config(overrides=["control.policy=learned", f"control.learned.policy_path={path}"])
        for k in range(per):
            sim = open_control_sim(cfg, seed=k, nominal=True, trial=k)
            run_sweep(sim, ("fl", "fr")[k % 2], rng=np.random.default_rng(k))
            R.setdefault(name, []).extend(sim.tick_s)
print("| policy | ticks | p50 ms | p99 ms |\n|---|---|---|---|")
for name, v in R.items():
    a = np.array(v) * 1e3
    print(f"| {name} | {len(a)} | {np.percentile(a, 50):.3f} | {np.percentile(a, 99):.3f} |")
