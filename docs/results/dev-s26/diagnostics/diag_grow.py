"""Rerun one trial; at each visual update of tracked object OID print the view box, its seen depth,
the model box before and after (stair frame). usage: diag_grow.py SCENE OID"""
import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.tracking.tracker as TR
import sim_backend.backend as SB
from pedipush.perception.boxes import seen_depth
HANDLE = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); HANDLE["h"] = be.handle; return be
SB.open_sim_backend = _open
OID = int(sys.argv[2])
_vu = TR.Tracker._visual_update
def vu(self, obj, t, target, det, how, stamp_s, rep):
    if obj.id != OID:
        return _vu(self, obj, t, target, det, how, stamp_s, rep)
    s = self._stairs()
    def r(b):
        c = s.to_stair([b.center])[0]
        return f"c {np.round(c,3).tolist()} sz {np.round(b.size,3).tolist()}"
    shown, top = seen_depth(det.points, s) if len(det.points) else (0, False)
    px = s.to_stair(det.points)[:, 0] if len(det.points) else np.zeros(1)
    before = obj.box
    _vu(self, obj, t, target, det, how, stamp_s, rep)
    after = self.world.get(obj.id).box
    h = HANDLE["h"]
    rj = "R" if obj.id in rep.rejected else "A"
    print(f"t={h.world.data.time:6.2f} {how:8s} {rj} n={len(det.points)} view {r(det.box)} shown {shown:.3f} top {top} px [{px.min():.3f},{px.max():.3f}] | model {r(before)} -> {r(after)} depth_m {t.depth_m}")
TR.Tracker._visual_update = vu
scene = Path(sys.argv[1])
out = Path("/tmp/dev-s26-diag") / (scene.stem + "-grow"); out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
print("success", r.get("success") if isinstance(r, dict) else r)
