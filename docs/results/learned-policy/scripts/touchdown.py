"""Touch-down time after the release in each of N disturbed bench-like runs, the settle window
stretched to 8 s (session 24; after the first run the draws differ from the bench's). With
SHOW=K[,K...] in the environment, runs K also print the manipulated foot, contacts, tilt and body
every 0.25 s from 1 s before the release (and every tick of a kick).
usage: touchdown.py nominal|randomised N OUT.json [a.b=c ...]   (from the repo root, PYTHONPATH=.)"""
import json
import os
import sys

import numpy as np

import cli.bench.control_harness as ch
from pedipush.config import load_config

ch.OPAQUE_SETTLE_S = 8.0
nominal = sys.argv[1] == "nominal"
n, out = int(sys.argv[2]), sys.argv[3]
show = {int(k) for k in os.environ.get("SHOW", "").split(",") if k}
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
        _log.append((_s.time_s, request, _s.robot.foot_contacts(), _s.true_foot(leg).copy(), _s.true_tilt_deg(),
                     _s.robot.true_body_pose()[:3, 3].copy(), bool(_s.world.data.xfrc_applied.any())))
        return r

    sim.tick = tick
    r = ch.run_sweep(sim, leg, rng=rng)
    t_rel = next((t for t, q, *_ in log if q is None), None)
    td = None
    for k, (t, q, c, *_) in enumerate(log):
        if q is None and all(c) and all(all(x[2]) for x in log[k : k + 15]):
            td = t - t_rel
            break
    res.append({"j": j, "leg": leg, "fell": bool(r.fell), "td": td, "final": r.final_phase})
    print(j, leg, "td", None if td is None else round(td, 2), "fell", r.fell, flush=True)
    if j in show and t_rel is not None:
        for t, q, c, f, tilt, b, kick in log:
            if (t > t_rel - 1.0 and abs((t - t_rel) * 4 - round((t - t_rel) * 4)) < 1e-6) or kick:
                print(" t%+.2f" % (t - t_rel), "req", q, "contacts", c, "foot", np.round(f, 3), "tilt %.1f" % tilt,
                      "body", np.round(b, 3), "KICK" if kick else "")
json.dump(res, open(out, "w"))
tds = [x["td"] for x in res if x["td"] is not None]
print("n", len(res), "no touchdown", sum(x["td"] is None for x in res), "td p50/p90/max", np.percentile(tds, [50, 90, 100]))
