"""Rerun one trial; at every tracker cycle that creates an object print every detection's and
target's stair-frame rect (and sim truth of each object). usage: diag_new.py SCENE [trial]"""
import logging, sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
from pedipush.tracking import tracker as T
logging.basicConfig(level=logging.WARNING, stream=sys.stdout)
orig_update = T.Tracker.update
def update(self, detections, stamp_s, sensor_pose=None):
    s = self._stairs()
    before = {o.id: (o.predicted_box or o.box) for o in self.world.objects()}
    rep = orig_update(self, detections, stamp_s, sensor_pose)
    if rep.created and before:
        print(f"--- t={stamp_s:.2f} created {rep.created} matched {rep.matched}")
        for oid, b in before.items():
            print(f"  target {oid}: rect {np.round(T._rect(b, s), 3).tolist()} size {np.round(b.size, 3).tolist()}")
        for d in detections:
            print(f"  det: rect {np.round(T._rect(d.box, s), 3).tolist()} size {np.round(d.box.size, 3).tolist()} n={len(d.points)}")
        truth_rects(s)
        for o in self.world.objects():
            print(f"  after {o.id} {o.status.value}: rect {np.round(T._rect(o.box, s), 3).tolist()}")
    return rep
T.Tracker.update = update
import sim_backend.backend as SB
HANDLE = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); HANDLE["h"] = be.handle; return be
SB.open_sim_backend = _open
def truth_rects(s):
    h = HANDLE.get("h")
    if h is None: return
    from sim_backend.truth import SceneTruth
    for ob in h.truth.objects:
        t = SceneTruth.object_pose(h.world.model, h.world.data, ob.index)
        c = s.to_stair(t[:3, 3][None])[0]
        yaw = float(np.arctan2(t[1, 0], t[0, 0]))
        tilt = float(np.degrees(np.arccos(np.clip(t[2, 2], -1, 1))))
        print(f"  TRUE {ob.kind.value} {ob.index}: stair centre {np.round(c, 3).tolist()} dims {np.round(ob.dims, 3)} yaw {yaw:.2f} tilt {tilt:.1f} deg")
scene = Path(sys.argv[1]); trial = int(sys.argv[2]) if len(sys.argv) > 2 else 0
out = Path("/tmp/diag_new") / scene.stem; out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, trial, out_dir=out, rerun=False))
r = r if isinstance(r, dict) else r.__dict__
for o in r["objects"]:
    print("OBJ", o["kind"], o["outcome"], o["final_true_center"], o["final_tracked_center"], o["executor_reason"])
