import time, numpy as np, sys
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
cfg = load_config(overrides=["control.policy=learned"] + sys.argv[1:])
T = {"est": [], "build": [], "act": [], "send": []}
def timed(name, f):
    def g(*a, **k):
        t = time.perf_counter(); r = f(*a, **k); T[name].append((time.perf_counter() - t)); return r
    return g
rows = []
for k in range(4):
    sim = open_control_sim(cfg, seed=k, nominal=True, trial=k)
    sim.builder.build = timed("build", sim.builder.build)
    sim.policy.act = timed("act", sim.policy.act)
    sim.robot.send_joint_command = timed("send", sim.robot.send_joint_command)
    n0 = len(sim.tick_s)
    ests = []
    orig = sim._estimate
    run_sweep(sim, ("fl", "fr")[k % 2], rng=np.random.default_rng(k))
    rows.append(np.array(sim.tick_s))
tick = np.concatenate(rows) * 1e3
b, a, s = (np.array(T[x]) * 1e3 for x in ("build", "act", "send"))
m = min(len(tick), len(b))
tick, b, a, s = tick[:m], b[:m], a[:m], s[:m]
est = tick - b - a - s
top = tick >= np.percentile(tick, 99)
print("tick p50 %.3f p99 %.3f" % (np.percentile(tick, 50), np.percentile(tick, 99)))
for name, v in (("build", b), ("act", a), ("send", s), ("est+rest", est)):
    print(f"{name:9s} p50 {np.percentile(v,50):.3f}  mean in top1% {v[top].mean():.3f}  p99 {np.percentile(v,99):.3f}")
