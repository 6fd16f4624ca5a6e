import numpy as np, time
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
cfg = load_config(overrides=["control.policy=learned"])
print("contact rate", cfg.control.contact.rate_hz, "control rate", cfg.control.rate_hz if hasattr(cfg.control,'rate_hz') else '?')
T = {"build": [], "act": [], "send": []}
def timed(name, f):
    def g(*a, **k):
        t = time.perf_counter(); r = f(*a, **k); T[name].append(time.perf_counter() - t); return r
    return g
ticks = []
for k in range(6):
    sim = open_control_sim(cfg, seed=k, nominal=True, trial=k)
    sim.builder.build = timed("build", sim.builder.build)
    sim.policy.act = timed("act", sim.policy.act)
    sim.robot.send_joint_command = timed("send", sim.robot.send_joint_command)
    n0 = len(T["build"])
    run_sweep(sim, ("fl", "fr")[k % 2], rng=np.random.default_rng(k))
    ticks.append(np.array(sim.tick_s))
t = np.concatenate(ticks) * 1e3
parts = {k: np.array(v[:len(t)]) * 1e3 for k, v in T.items() if v}
print("pcts", np.percentile(t, [10, 50, 90, 95, 98, 99, 99.5, 99.9]).round(3))
top = np.argsort(t)[-40:]
for i in sorted(top)[:40:2]:
    print(i, "%.3f" % t[i], " ".join("%s %.3f" % (k, v[i]) for k, v in parts.items()))
est = t - sum(parts.values())
parts["est"] = est
hi = t >= np.percentile(t, 99)
for k, v in parts.items():
    print(k, "p50 %.3f p90 %.3f mean-top1%% %.3f" % (np.percentile(v, 50), np.percentile(v, 90), v[hi].mean()))
