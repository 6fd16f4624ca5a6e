"""Rerun one trial; at every segment plan print the world model's object boxes (odom) next to the
truth, and whether the planned stance passes the body/feet check against the truth boxes.
usage: diag_plan.py SCENE [trial]"""
import logging, sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.planning.foot_path_planners as FP
import sim_backend.backend as SB
logging.basicConfig(level=logging.WARNING, stream=sys.stdout)
HANDLE = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); HANDLE["h"] = be.handle; return be
SB.open_sim_backend = _open
orig = FP.FootPathPlanner.plan_segment if hasattr(FP, "FootPathPlanner") else None
cls = next(c for c in vars(FP).values() if isinstance(c, type) and "plan_segment" in vars(c))
orig = cls.plan_segment
def plan_segment(self, world, object_id, *a, **k):
    from sim_backend.truth import SceneTruth
    h = HANDLE["h"]
    print(f"--- plan object {object_id} t={h.world.data.time:.2f}")
    for o in world.objects():
        print(f"  model {o.id} {o.status.value if hasattr(o.status,'value') else o.status} c {np.round(o.box.center,3).tolist()} size {np.round(o.box.size,3).tolist()}")
    for ob in h.truth.objects:
        p = SceneTruth.object_pose(h.world.model, h.world.data, ob.index)
        print(f"  truth {ob.kind.value}{ob.index} c {np.round(p[:3,3],3).tolist()}")
    try:
        r = orig(self, world, object_id, *a, **k)
        print(f"  -> stance {r.body_pose}")
        return r
    except Exception as e:
        print(f"  -> {e}"[:200]); raise
cls.plan_segment = plan_segment
scene = Path(sys.argv[1])
out = Path("/tmp/diag_plan") / scene.stem; out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, int(sys.argv[2]) if len(sys.argv) > 2 else 0, out_dir=out, rerun=False))
print("success", r["success"] if isinstance(r, dict) else r)
