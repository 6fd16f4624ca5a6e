"""Touch-down time after the release in each of N disturbed bench-like runs, the settle window
stretched to 8 s (session 24; the draws differ from the bench after the first run).
usage: touchdown.py nominal|randomised N OUT.json [a.b=c ...]   (from the repo root, PYTHONPATH=.)"""
import sys, json, numpy as np
from pedipush.config import load_config
import cli.bench.control_harness as ch
ch.OPAQUE_SETTLE_S = 8.0
nominal = sys.argv[1] == "nominal"; n = int(sys.argv[2]); out = sys.argv[3]
cfg = load_config((), ["control.policy=learned"] + sys.argv[4:])
rng = np.random.default_rng(0)
res = []
for j in range(n):
    sim = ch.open_control_sim(cfg, seed=1 + j, nominal=nominal, trial=2 + j)
    leg = ("fl", "fr")[j % 2]
    log = []
    orig = sim.tick
    def tick(target, request, _o=orig, _s=sim, _log=log):
        r = _o(target, request)
        _log.append((_s.time_s, request, all(_s.robot.foot_contacts()), float(_s.true_foot(leg)[2])))
        return r
    sim.tick = tick
    r = ch.run_sweep(sim, leg, rng=rng)
    t_rel = next((t for t, q, _, _ in log if q is None), None)
    td = None
    for k, (t, q, c, z) in enumerate(log):
        if q is None and c and all(x[2] for x in log[k:k + 15]):
            td = t - t_rel; break
    res.append({"j": j, "leg": leg, "fell": bool(r.fell), "td": td, "final": r.final_phase})
    print(j, leg, "td", None if td is None else round(td, 2), "fell", r.fell, flush=True)
json.dump(res, open(out, "w"))
tds = [x["td"] for x in res if x["td"] is not None]
print("n", len(res), "no touchdown", sum(x["td"] is None for x in res), "td p50/p90/max", np.percentile(tds, [50, 90, 100]))
