"""Rerun one trial; once a second while pushing, print the body tilt, the foot's and the pushed object's contacts (sim truth)."""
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
def contacts():
    w = W["w"]; m, d = w.model, w.data; out = []
    for i in range(d.ncon):
        c = d.contact[i]
        b1 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[c.geom1]) or "world"; b2 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[c.geom2]) or "world"
        n1 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, c.geom1); n2 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, c.geom2)
        if not any(s.startswith("object") for s in (b1, b2, n1 or "", n2 or "")): continue
        f = np.zeros(6); mujoco.mj_contactForce(m, d, i, f)
        out.append(f"{n1}({b1})-{n2}({b2}) F {f[0]:.1f}N pos {c.pos.round(3).tolist()}")
    return out
last = [0.0]
orig_tick = ex.TaskPlanExecutor.tick
def tick(self, t):
    r = orig_tick(self, t)
    if self.phase is ex.Phase.PUSH and t - last[0] >= 1.0:
        last[0] = t
        fb = self.feedback
        d = W["w"].data
        q = d.qpos[3:7]
        up = np.array([2*(q[1]*q[3]+q[0]*q[2]), 2*(q[2]*q[3]-q[0]*q[1]), 1-2*(q[1]**2+q[2]**2)])
        print(f"[{t:6.2f}] PUSH tilt_fb {fb.tilt_deg:.1f} true_tilt {np.degrees(np.arccos(np.clip(up[2],-1,1))):.1f} contact {fb.in_contact} force {None if fb.foot_force is None else np.round(fb.foot_force,1).tolist()}", flush=True)
        for s in contacts(): print("    ", s, flush=True)
    return r
ex.TaskPlanExecutor.tick = tick
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["executor_reason"][:80]) for o in s["objects"]])
