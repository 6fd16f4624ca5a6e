"""Rerun one trial; print every approach route, and where the walker refused a foot (vs truth).
usage: diag_walk.py SCENE [trial]"""
import logging, sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.planning.executor as EX
import sim_backend.locomotion as LO
import sim_backend.backend as SB
HANDLE = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); HANDLE["h"] = be.handle; return be
SB.open_sim_backend = _open
_orig_route = EX.approach_route
def route(stairs, pose, goal, line, boxes=(), ground_z=0.0):
    r = _orig_route(stairs, pose, goal, line, boxes, ground_z)
    h = HANDLE.get("h")
    print(f"route from {pose} -> {[(round(p.x,3), round(p.y,3), round(p.yaw,3)) for p in r]}")
    for b in boxes: print(f"   box c {np.round(b.center,3).tolist()} size {np.round(b.size,3).tolist()}")
    if h is not None:
        from sim_backend.truth import SceneTruth
        for ob in h.truth.objects:
            p = SceneTruth.object_pose(h.world.model, h.world.data, ob.index)
            print(f"   truth {ob.kind.value}{ob.index} c {np.round(p[:3,3],3).tolist()}")
    return r
EX.approach_route = route
_orig_spot = LO.Walker._foot_spot if hasattr(LO, "Walker") else None
cls = next(c for c in vars(LO).values() if isinstance(c, type) and "_foot_spot" in vars(c))
_fs = cls._foot_spot
def foot_spot(self, x, y, ux, uy, z_top, allow_objects=False):
    try:
        return _fs(self, x, y, ux, uy, z_top, allow_objects)
    except LO.Blocked as e:
        print(f"   BLOCKED foot at ({x:.3f}, {y:.3f}): {e}")
        raise
cls._foot_spot = foot_spot
scene = Path(sys.argv[1])
out = Path("/tmp/s25/diag") / scene.stem; out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, int(sys.argv[2]) if len(sys.argv) > 2 else 0, out_dir=out, rerun=False))
print("success", r["success"] if isinstance(r, dict) else r)
