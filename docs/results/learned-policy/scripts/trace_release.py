"""touchdown.py's schedule (settle window 8 s), runs 0..max(SHOW); for the runs in SHOW the manipulated
foot, contacts, tilt and body every 0.25 s around the release (session 24).
usage: trace_release.py SHOW[,SHOW...] [a.b=c ...]"""
import sys, numpy as np
from pedipush.config import load_config
import cli.bench.control_harness as ch
ch.OPAQUE_SETTLE_S = 8.0
show = [int(s) for s in sys.argv[1].split(",")]
cfg = load_config((), ["control.policy=learned"] + sys.argv[2:])
rng = np.random.default_rng(0)
for j in range(max(show) + 1):
    sim = ch.open_control_sim(cfg, seed=1 + j, nominal=False, trial=2 + j)
    leg = ("fl", "fr")[j % 2]
    log = []
    orig = sim.tick
    def tick(target, request, _o=orig, _s=sim, _log=log):
        r = _o(target, request)
        _log.append((_s.time_s, request, _s.robot.foot_contacts(), _s.true_foot(leg).copy(), _s.true_tilt_deg(),
                     _s.robot.true_body_pose()[:3, 3].copy(), _s.world.data.xfrc_applied.any()))
        return r
    sim.tick = tick
    r = ch.run_sweep(sim, leg, rng=rng)
    if j not in show:
        continue
    t_rel = next(t for t, q, *_ in log if q is None)
    print("run", j, leg, "tread_x0 %.3f tread_z %.3f" % (sim.tread_x0, sim.tread_z))
    for t, q, c, f, tilt, b, kick in log:
        if t > t_rel - 1.0 and abs(((t - t_rel) * 4) - round((t - t_rel) * 4)) < 1e-6 or kick:
            print(" t%+.2f" % (t - t_rel), "req", q, "contacts", c, "foot", np.round(f, 3), "tilt %.1f" % tilt, "body", np.round(b, 3), "KICK" if kick else "")
