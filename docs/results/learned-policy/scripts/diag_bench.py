"""The bench's disturbed runs (cli/bench/control_harness.py, same seeds and draws) with each failing
run classified: trunk contact, final / max tilt, feet in contact (session 23).
usage: diag_bench.py RUNS nominal|randomised [a.b=c ...]   (from the repo root, PYTHONPATH=.)"""
import sys, numpy as np
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
import cli.bench.control_harness as ch
cfg = load_config((), ["control.policy=learned"] + sys.argv[3:])
runs, nominal = int(sys.argv[1]), sys.argv[2] == "nominal"
seed = 0
rng = np.random.default_rng(seed)
for k in range(runs):
    sim = open_control_sim(cfg, seed=seed + 1 + k, nominal=nominal, trial=seed + 2 + k)
    r = run_sweep(sim, ("fl", "fr")[k % 2], rng=rng)
    if r.fell:
        fc = sim.robot.foot_contacts()
        print(k, r.leg, "tilt_end %.1f" % sim.true_tilt_deg(), "max_tilt %.1f" % r.max_tilt_deg, "trunk", sim.trunk_contact(), "feet", fc, "imp", r.impulses, "t %.1f" % sim.time_s, flush=True)
print("done")
