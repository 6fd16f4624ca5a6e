"""Rerun one trial; print each cycle where a tracked box's footprint grows by more than 2 cm
(stair frame): the detections of that cycle, the target before and the box after, and the truth.
usage: diag_grow.py SCENE [trial]"""
import logging, sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
from pedipush.tracking import tracker as T
import sim_backend.backend as SB
logging.basicConfig(level=logging.WARNING, stream=sys.stdout)
HANDLE = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); HANDLE["h"] = be.handle; return be
SB.open_sim_backend = _open
def truth(s):
    h = HANDLE.get("h")
    from sim_backend.truth import SceneTruth
    for ob in h.truth.objects:
        t = SceneTruth.object_pose(h.world.model, h.world.data, ob.index)
        c = s.to_stair(t[:3, 3][None])[0]
        print(f"  TRUE {ob.kind.value} {ob.index}: stair centre {np.round(c, 3).tolist()} dims {np.round(ob.dims, 3).tolist()}")
orig_update = T.Tracker.update
def update(self, detections, stamp_s, sensor_pose=None):
    s = self._stairs()
    before = {o.id: T._rect(o.predicted_box or o.box, s) for o in self.world.objects()} if s else {}
    rep = orig_update(self, detections, stamp_s, sensor_pose)
    if s is None: return rep
    grown = []
    for o in self.world.objects():
        if o.id in before:
            b, a = before[o.id], T._rect(o.box, s)
            if (a[2]-a[0]) - (b[2]-b[0]) > 0.02 or (a[3]-a[1]) - (b[3]-b[1]) > 0.02: grown.append((o.id, b, a))
    if grown:
        print(f"--- t={stamp_s:.2f} matched {rep.matched} created {rep.created}")
        for oid, b, a in grown: print(f"  GREW {oid}: {np.round(b,3).tolist()} -> {np.round(a,3).tolist()}")
        for d in detections:
            q = s.to_stair(d.points)
            print(f"  det: rect {np.round(T._rect(d.box, s), 3).tolist()} n={len(d.points)} z {q[:,2].min():.3f}..{q[:,2].max():.3f}")
            h = HANDLE["h"]; ts = h.truth.staircase
            qt = ts.to_stair(d.points)  # odom ~ world early on
            print("     x-hist", np.histogram(q[:, 0], bins=8)[0].tolist(), np.round(np.histogram(q[:, 0], bins=8)[1], 2).tolist())
            for lo, hi in ((0.80, 0.87), (0.87, 0.92), (0.92, 1.1)):
                m = (q[:, 0] >= lo) & (q[:, 0] < hi)
                if m.any(): print(f"     x {lo}-{hi}: {m.sum()} pts, z {np.round(np.percentile(q[m, 2], [5, 50, 95]), 3).tolist()}")
        print(f"  est stairs: origin {np.round(s.origin,3).tolist()} yaw {s.yaw:.3f} rise {s.rise_m:.3f} run {s.run_m:.3f}; truth origin {np.round(HANDLE['h'].truth.staircase.origin,3).tolist()} yaw {HANDLE['h'].truth.staircase.yaw:.3f} rise {HANDLE['h'].truth.staircase.rise_m:.3f} run {HANDLE['h'].truth.staircase.run_m:.3f}")
        truth(s)
    return rep
T.Tracker.update = update
scene = Path(sys.argv[1]); trial = int(sys.argv[2]) if len(sys.argv) > 2 else 0
out = Path("/tmp/diag_grow") / scene.stem; out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, trial, out_dir=out, rerun=False))
r = r if isinstance(r, dict) else r.__dict__
for o in r["objects"]:
    print("OBJ", o["kind"], o["outcome"], o["final_true_center"], o["final_tracked_center"], o["executor_reason"])
