import time, numpy as np, sys
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
pol = sys.argv[1] if len(sys.argv) > 1 else "learned"
cfg = load_config(overrides=[f"control.policy={pol}"] + sys.argv[2:])  # prof_tick.py [POLICY [a.b=c ...]]
sim = open_control_sim(cfg, seed=0, nominal=True, trial=0)
T = {"est": [], "build": [], "act": [], "send": []}
est_upd = sim.estimator.update
def timed(name, f):
    def g(*a, **k):
        t = time.perf_counter(); r = f(*a, **k); T[name].append(time.perf_counter() - t); return r
    return g
sim.estimator.update = timed("est", est_upd)
sim.builder.build = timed("build", sim.builder.build)
sim.policy.act = timed("act", sim.policy.act)
sim.robot.send_joint_command = timed("send", sim.robot.send_joint_command)
for leg in ("fl", "fr"):
    run_sweep(sim, leg)
for k, v in T.items():
    a = np.array(v) * 1e3
    print(f"{k:6s} n={len(a)} p50={np.percentile(a,50):.3f} p99={np.percentile(a,99):.3f} max={a.max():.3f} ms")
t = np.array(sim.tick_s) * 1e3
print("tick p50 %.3f p99 %.3f" % (np.percentile(t, 50), np.percentile(t, 99)))
