"""Rerun one trial; print every world-model update of object OID (box in the stair frame) next to
the truth object TRUTH_INDEX's pose. usage: diag_box.py SCENE OID TRUTH_INDEX"""
import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.world.model as WM
import sim_backend.backend as SB
HANDLE = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); HANDLE["h"] = be.handle; return be
SB.open_sim_backend = _open
OID, TI = int(sys.argv[2]), int(sys.argv[3])
_upd = WM.WorldModel.update_object
def upd(self, oid, source, **kw):
    r = _upd(self, oid, source, **kw)
    if oid == OID and "box" in kw and kw["box"] is not None:
        h = HANDLE.get("h"); s = self.staircase()
        b = kw["box"]
        from sim_backend.truth import SceneTruth
        p = SceneTruth.object_pose(h.world.model, h.world.data, TI)[:3, 3]
        # truth is in the world frame; the box in odom: report both in the (odom) stair frame, plus
        # the robot's odom-vs-true offset
        bt = s.to_stair([b.center])[0]
        print(f"t={h.world.data.time:6.2f} {source:14s} box stair {np.round(bt,3).tolist()} size {np.round(b.size,3).tolist()} | truth(world) in stair {np.round(s.to_stair([p])[0],3).tolist()}")
    return r
WM.WorldModel.update_object = upd
scene = Path(sys.argv[1])
out = Path("/tmp/s25/diag") / (scene.stem + "-box"); out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
