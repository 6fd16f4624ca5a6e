"""Rerun one trial; print each tracked object's box against the nearest true object (sim truth) over
time: centre error, size tracked vs true, cloud points. A line only when the box changed by > 2 cm."""
import sys, tempfile
from pathlib import Path
import numpy as np
import pedipush.eval.trial as tr
import pedipush.world.model as wm
from pedipush.eval.outcome import to_world
from pedipush.eval.runner import TrialSpec, run_trial
T = {}
orig_judge = tr.Judge.__init__
def judge(self, truth, tol):
    orig_judge(self, truth, tol); T["t"] = truth
tr.Judge.__init__ = judge
last = {}
orig_emit = wm.WorldModel._emit
def emit(self, event, obj):
    orig_emit(self, event, obj)
    truth = T.get("t")
    if truth is None or event in ("primitives", "movability"):
        return
    b = obj.box
    c = to_world(truth.odom_T_world(), b.center)
    objs = truth.true_objects()
    near = min(objs, key=lambda t: np.linalg.norm(t.box.center[:2] - c[:2]))
    key = np.r_[c, b.size]
    prev = last.get(obj.id)
    if prev is not None and np.abs(prev - key).max() < 0.02 and event not in ("added", "removed", "status"):
        return
    last[obj.id] = key
    err = c - near.box.center
    print(f"[{obj.last_seen_s:6.2f}] id{obj.id} {event:14s} {obj.status.value[:4]} near #{near.index} {near.kind:5s} "
          f"err {np.round(err,3).tolist()} size {np.round(b.size,3).tolist()} true {np.round(near.box.size,3).tolist()} "
          f"pts {len(obj.cloud)} {obj.status_reason[:60]}", flush=True)
wm.WorldModel._emit = emit

import pedipush.tracking.tracker as tk
orig_vu = tk.Tracker._visual_update
def vu(self, obj, t, target, det, how, stamp_s, rep):
    if det.box.size.max() > 1.5 * obj.box.size.max() and len(det.points) and T.get("t") is not None:
        s = self._stairs(); truth = T["t"]; ts = truth.true_staircase()
        loc = s.to_stair(det.points)
        print(f"   BIG det for id{obj.id} ({how}): size {np.round(det.box.size,3).tolist()} pts {len(det.points)}; est steps_seen {s.steps_seen} total {s.total_steps} landing {s.top_landing_m:.2f} walls {s.wall_left},{s.wall_right} "
              f"run {s.run_m:.3f} rise {s.rise_m:.3f} width {s.width_m:.3f} yc {s.y_center_m:.3f}", flush=True)
        for q in (0, 10, 50, 90, 100):
            print(f"      pct {q:3d}: stair-frame x {np.percentile(loc[:,0],q):.3f} y {np.percentile(loc[:,1],q):.3f} z {np.percentile(loc[:,2],q):.3f}", flush=True)
        print(f"      true stairs: run {ts.run_m:.3f} rise {ts.rise_m:.3f} width {ts.width_m:.3f}; est to_odom(step0) {np.round(s.to_odom([[0,0,0]])[0],3).tolist()}", flush=True)
    return orig_vu(self, obj, t, target, det, how, stamp_s, rep)
tk.Tracker._visual_update = vu
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["final_tracking_error_m"], o["executor_reason"][:90]) for o in s["objects"]])
