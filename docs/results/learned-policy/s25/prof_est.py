import cProfile, pstats, numpy as np, time
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim
cfg = load_config(overrides=["control.policy=learned"])
print(cfg.control.contact.method, cfg.control.contact.mismatch_compensation)
sim = open_control_sim(cfg, seed=0, nominal=True, trial=0)
st = sim.robot.read_state()
from dataclasses import replace
est = sim.estimator
est.set_leg("fl")
states = []
for i in range(2000):
    states.append(replace(st, stamp_s=st.stamp_s + 0.004 * (i + 1)))
t0 = time.perf_counter()
for s in states[:1000]: est.update(s)
print("per update us", (time.perf_counter() - t0) * 1e3)
pr = cProfile.Profile(); pr.enable()
for s in states[1000:]: est.update(s)
pr.disable()
pstats.Stats(pr).sort_stats("tottime").print_stats(16)
