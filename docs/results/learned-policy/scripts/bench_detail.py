import sys; sys.path.insert(0, "/work/main")
import numpy as np
from pedipush.config import load_config
from cli.bench.control_harness import open_control_sim, run_sweep
pol = sys.argv[1]; nominal = sys.argv[2] == "nominal"; runs = int(sys.argv[3])
cfg = load_config([], ["control.policy=learned", f"control.learned.policy_path={pol}"])
rng = np.random.default_rng(0)
for k in range(runs):
    sim = open_control_sim(cfg, seed=1 + k, nominal=nominal, trial=2 + k)
    r = run_sweep(sim, ("fl", "fr")[k % 2], rng=rng)
    contacts = sim.robot.foot_contacts()
    zs = []
    for _ in range(100):
        sim.tick(None, None)
        zs.append(''.join('x' if c else '.' for c in sim.robot.foot_contacts()))
    print("   after +2 s:", zs[24], zs[49], zs[99], "foot z", round(float(sim.true_foot(r.leg)[2]), 4))
    print(k, r.leg, "fell" if r.fell else "ok", r.final_phase, f"max tilt {r.max_tilt_deg:.1f} final tilt {sim.true_tilt_deg():.1f}", "contacts", ''.join('x' if c else '.' for c in contacts), "trunk", sim.trunk_contact(), flush=True)
