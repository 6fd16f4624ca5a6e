"""Rerun one trial; every 0.1 s while in a tripod phase print tilt, the push governor's force/limit/lead and true foot-object force."""
import sys, tempfile
from pathlib import Path
import numpy as np
import mujoco
import sim_backend.world as sw
from pedipush.planning import executor as ex
from pedipush.eval.runner import TrialSpec, run_trial
W = {}
orig_init = sw.SimWorld.__init__
def init(self, model, data, *a, **k):
    orig_init(self, model, data, *a, **k); W["w"] = self
sw.SimWorld.__init__ = init
def leg_obj():
    w = W["w"]; m, d = w.model, w.data; out = []
    for i in range(d.ncon):
        c = d.contact[i]
        names = []
        for g in (c.geom1, c.geom2):
            b = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or "world"
            n = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"g{g}"
            names.append(f"{n}({b})")
        if not any(s.split("(")[1].startswith(("fl_l", "fr_l", "object")) for s in names): continue
        if all("object" not in s for s in names) and all("tread" not in s and "riser" not in s for s in names): continue
        f = np.zeros(6); mujoco.mj_contactForce(m, d, i, f)
        out.append(f"{names[0]}-{names[1]} F {f[0]:.1f}N")
    return out
last = [0.0]
orig_tick = ex.TaskPlanExecutor.tick
def tick(self, t):
    r = orig_tick(self, t)
    if self.phase in (ex.Phase.PUSH, ex.Phase.APPROACH, ex.Phase.RETREAT) and t - last[0] >= 0.1:
        last[0] = t
        fb = self.feedback; g = self._push
        d = W["w"].data; q = d.qpos[3:7]
        up = np.array([2*(q[1]*q[3]+q[0]*q[2]), 2*(q[2]*q[3]-q[0]*q[1]), 1-2*(q[1]**2+q[2]**2)])
        print(f"[{t:6.2f}] {self.phase.value} tilt_fb {fb.tilt_deg:.1f} true {np.degrees(np.arccos(np.clip(up[2],-1,1))):.1f} contact {fb.in_contact} F {g.force_n:.0f} lim {g.limit_n:.0f} lead {g._lead*1000:.0f}mm stall {g.stalled_for(t):.1f} | " + "; ".join(leg_obj()), flush=True)
    return r
ex.TaskPlanExecutor.tick = tick
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["executor_reason"][:80]) for o in s["objects"]])
