"""Rerun one trial; every cycle an object OID is matched, print its model's stair-frame rect, the
view's rect, how it matched, the ICP result, and the truth. usage: diag_model.py SCENE OID [t0 t1]"""
import logging, sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
from pedipush.tracking import tracker as T
import pedipush.tracking.tracker as TT
import sim_backend.backend as SB
logging.basicConfig(level=logging.WARNING, stream=sys.stdout)
OID = int(sys.argv[2]); T0, T1 = (float(sys.argv[3]), float(sys.argv[4])) if len(sys.argv) > 4 else (0, 1e9)
HANDLE = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); HANDLE["h"] = be.handle; return be
SB.open_sim_backend = _open
orig_merge = TT.merge_cloud
LAST = {}
def merge(*a, **k):
    r = orig_merge(*a, **k); LAST["m"] = r; return r
TT.merge_cloud = merge
orig_vu = T.Tracker._visual_update
def vu(self, obj, t, target, det, how, stamp_s, rep):
    LAST.pop("m", None)
    orig_vu(self, obj, t, target, det, how, stamp_s, rep)
    if obj.id != OID or not (T0 <= stamp_s <= T1): return
    s = self._stairs(); o = self.world.get(OID)
    m = LAST.get("m")
    h = HANDLE["h"]
    from sim_backend.truth import SceneTruth
    tr = []
    for ob in h.truth.objects:
        p = SceneTruth.object_pose(h.world.model, h.world.data, ob.index)
        c = s.to_stair(p[:3, 3][None])[0]; tr.append(f"{ob.kind.value}{ob.index}@({c[0]:.3f},{c[1]:.3f})")
    q = s.to_stair(det.points)[:, 0]
    print(f"t={stamp_s:.2f} {how:11s} view {np.round(T._rect(det.box, s),3).tolist()} pts x {np.percentile(q,1):.3f}..{np.percentile(q,99):.3f} "
          f"model {np.round(T._rect(o.box, s),3).tolist()} icp {'-' if m is None else (round(m.fitness,2), round(m.rmse_m,4), bool(m.accepted))} | {' '.join(tr)}")
T.Tracker._visual_update = vu
scene = Path(sys.argv[1])
out = Path("/tmp/diag_model") / scene.stem; out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
