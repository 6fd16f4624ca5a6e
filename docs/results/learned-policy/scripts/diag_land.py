"""Disturbed bench run K (randomised plant, the bench's draws), then 6 s more with no request:
the fl foot's height and the feet in contact every 0.5 s (session 23).
usage: diag_land.py K [a.b=c ...]   (from the repo root, PYTHONPATH=.)"""
import sys, numpy as np
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
cfg = load_config((), ["control.policy=learned"] + sys.argv[2:])
k = int(sys.argv[1])
rng = np.random.default_rng(0)
for j in range(k + 1):
    sim = open_control_sim(cfg, seed=1 + j, nominal=False, trial=2 + j)
    if j < k:
        # consume rng the same way: run it
        run_sweep(sim, ("fl", "fr")[j % 2], rng=rng); continue
    r = run_sweep(sim, ("fl", "fr")[j % 2], rng=rng)
    print("fell", r.fell)
    for i in range(300):
        sim.tick(None, None)
        if i % 25 == 0:
            f = sim.true_foot("fl")
            print("t+%.2f" % (i * sim.dt), "fl foot z %.3f" % f[2], sim.robot.foot_contacts(), flush=True)
