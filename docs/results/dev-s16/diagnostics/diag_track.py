"""Rerun one trial; print every tracker creation / visual update with sim time and the objects' true poses."""
import logging, sys, tempfile
from pathlib import Path
import numpy as np
import sim_backend.world as sw
from pedipush.tracking import tracker as tr
from pedipush.eval.runner import TrialSpec, run_trial
W = {}
orig_init = sw.SimWorld.__init__
def init(self, model, data, *a, **k):
    orig_init(self, model, data, *a, **k); W["w"] = self
sw.SimWorld.__init__ = init
def t():
    return W["w"].data.time if "w" in W else -1
def fmt(b):
    return f"c={np.round(b.center,3).tolist()} s={np.round(b.size,3).tolist()} yaw={b.yaw:.2f}"
orig_new = tr.Tracker._new_object
def new(self, det, stamp, rep):
    n0 = len(rep.created)
    orig_new(self, det, stamp, rep)
    if len(rep.created) > n0:
        print(f"[{t():6.2f}] NEW #{rep.created[-1]} {fmt(det.box)} npts={len(det.points)} static={det.static}", flush=True)
tr.Tracker._new_object = new
orig_vu = tr.Tracker._visual_update
def vu(self, obj, trk, target, det, how, stamp, rep):
    orig_vu(self, obj, trk, target, det, how, stamp, rep)
    if trk.push is None:
        o = self.world.get(obj.id)
        print(f"[{t():6.2f}] VU #{obj.id} {how} det {fmt(det.box)} n={len(det.points)} -> model {fmt(o.box)}", flush=True)
tr.Tracker._visual_update = vu

from pedipush.planning import executor as exm, task_plan as tp
orig_cc = tp.climb_corridor
def cc(world, *a, **k):
    r = orig_cc(world, *a, **k)
    st = world.staircase()
    print(f"[{t():6.2f}] CLIMB_CORRIDOR -> {r}; stairs y_c={st.y_center_m:.3f} w={st.width_m:.3f} walls L{st.wall_left} R{st.wall_right}", flush=True)
    for o in world.objects():
        y = st.to_stair(__import__('numpy').column_stack([o.box.footprint(), __import__('numpy').zeros(4)]))[:, 1]
        print(f"     #{o.id} {o.status.value} {o.movability.value} stair-y [{y.min():.3f},{y.max():.3f}] {fmt(o.box)}", flush=True)
    return r
exm.climb_corridor = cc

_last_w = [None]
orig_obs = tr.Tracker.observe
def observe(self, staircase, *a, **k):
    if staircase is not None:
        key = (round(staircase.width_m, 2), round(staircase.y_center_m, 2))
        if key != _last_w[0]:
            _last_w[0] = key
            ext = [(st.index, round(st.y_min_m, 3), round(st.y_max_m, 3)) for st in staircase.steps]
            print(f"[{t():6.2f}] STAIRS w={staircase.width_m:.3f} yc={staircase.y_center_m:.3f} org={np.round(staircase.origin,3).tolist()} yaw={staircase.yaw:.3f} walls L{staircase.wall_left} R{staircase.wall_right} steps {ext}", flush=True)
    return orig_obs(self, staircase, *a, **k)
tr.Tracker.observe = observe
logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
logging.getLogger("pedipush.tracking").setLevel(logging.DEBUG if "-v" in sys.argv else logging.INFO)
logging.getLogger("pedipush.planning.executor").setLevel(logging.INFO)
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["final_true_center"], o["final_tracked_center"], o["executor_reason"][:80]) for o in s["objects"]])
