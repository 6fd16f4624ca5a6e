import cProfile, pstats, numpy as np
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
cfg = load_config(overrides=["control.policy=learned"])
sim = open_control_sim(cfg, seed=0, nominal=True, trial=0)
st = sim.robot.read_state()
obs = sim.builder.build(st, np.array([1.3, 0.1, 0.25]), "fl")
pr = cProfile.Profile(); pr.enable()
for _ in range(3000):
    o = sim.builder.build(st, np.array([1.3, 0.1, 0.25]), "fl")
    c = sim.policy.act(o)
    sim.robot.send_joint_command(c)
pr.disable()
pstats.Stats(pr).sort_stats("tottime").print_stats(18)
