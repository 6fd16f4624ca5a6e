"""Rerun one trial; during pushes print (every 0.2 s) the foot (odom), the predicted box centre and
the true object TI centre in odom, in the stair frame. usage: diag_push.py SCENE TI"""
import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.tracking.tracker as TR
import sim_backend.backend as SB
from sim_backend.truth import SceneTruth
HANDLE = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); HANDLE["h"] = be.handle; return be
SB.open_sim_backend = _open
TI = int(sys.argv[2])
last = [-1.0]
def truth_odom(h):
    p = SceneTruth.object_pose(h.world.model, h.world.data, TI)[:3, 3]
    T = h.robot.odom_T_world()
    return (T @ np.append(p, 1.0))[:3]
_c = TR.Tracker.contact
def contact(self, oid, foot):
    _c(self, oid, foot)
    h = HANDLE["h"]; t = h.world.data.time
    if t - last[0] < 0.2: return
    last[0] = t
    s = self._stairs()
    st = lambda p: np.round(s.to_stair(np.asarray(p)[None, :])[0], 3).tolist()
    pred = self._tracks[oid].push.box().center
    print(f"t={t:6.2f} obj {oid} foot {st(foot)} pred {st(pred)} truth {st(truth_odom(h))}")
TR.Tracker.contact = contact
for name in ("begin_push", "end_push"):
    f = getattr(TR.Tracker, name)
    def wrap(self, oid, *a, _f=f, _n=name, **k):
        r = _f(self, oid, *a, **k); h = HANDLE["h"]; s = self._stairs()
        print(f"t={h.world.data.time:6.2f} {_n} {oid} model {np.round(s.to_stair(self.world.get(oid).box.center[None,:])[0],3).tolist()} size {np.round(self.world.get(oid).box.size,3).tolist()} truth {np.round(s.to_stair(truth_odom(h)[None,:])[0],3).tolist()}")
        return r
    setattr(TR.Tracker, name, wrap)
scene = Path(sys.argv[1])
out = Path("/tmp/dev-s26-diag") / (scene.stem + "-push"); out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
