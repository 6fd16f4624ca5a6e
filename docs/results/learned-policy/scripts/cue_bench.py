"""Experiment: the bench's disturbed runs with a put-down cue (flag kept set, target back above the
rest foot and down onto it) before the release. usage: cue_bench.py nominal|randomised N [a.b=c ...]"""
import sys, numpy as np
from pedipush.config import load_config
import cli.bench.control_harness as ch
orig = ch.sweep_path
def sweep_path(sim, leg, rest=None, **kw):
    knots, ts = orig(sim, leg, rest=rest, **kw)
    t, p = knots[-1]
    back = np.array([rest[0], rest[1], p[2]])
    lift = rest + np.array([0, 0, 0.06])
    down = rest + np.array([0, 0, -0.005])
    for q, v in ((back, 0.25), (lift, 0.25)):
        t += float(np.linalg.norm(q - knots[-1][1])) / v
        knots.append((t, q))
    t += 0.5; knots.append((t, down))
    t += 0.4; knots.append((t, down))
    return knots, ts
ch.sweep_path = sweep_path
nominal = sys.argv[1] == "nominal"; n = int(sys.argv[2])
cfg = load_config((), ["control.policy=learned"] + sys.argv[3:])
rng = np.random.default_rng(0); bad = 0
for k in range(n):
    sim = ch.open_control_sim(cfg, seed=1 + k, nominal=nominal, trial=2 + k)
    r = ch.run_sweep(sim, ("fl", "fr")[k % 2], rng=rng)
    if r.fell:
        bad += 1
        print(k, r.leg, "tilt_end %.1f" % sim.true_tilt_deg(), "max_tilt %.1f" % r.max_tilt_deg, "trunk", sim.trunk_contact(), "feet", sim.robot.foot_contacts(), flush=True)
print("not standing", bad, "/", n)
