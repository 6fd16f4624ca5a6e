"""Rerun one trial; during each push print sim truth every 0.5 s: the object's pose and tilt, the
true foot, the commanded target, and every contact of the pushed object / swing leg."""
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
def contacts(match):
    w = W["w"]; m, d = w.model, w.data; out = []
    for i in range(d.ncon):
        c = d.contact[i]; names = []
        for g in (c.geom1, c.geom2):
            b = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or "world"
            n = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"g{g}"
            names.append(f"{n}({b})")
        if not any(any(s.split("(")[1].startswith(p) for p in match) for s in names): continue
        f = np.zeros(6); mujoco.mj_contactForce(m, d, i, f)
        out.append(f"{names[0]}-{names[1]} Fn {f[0]:.1f}N pos {c.pos.round(3).tolist()}")
    return out
OBJ = int(sys.argv[3]) if len(sys.argv) > 3 else 0
orig = ex.TaskPlanExecutor._on_push
last = [-1.0]
def on_push(self):
    orig(self)
    if self._now - last[0] < 0.5: return
    last[0] = self._now
    w = W["w"]; m, d = w.model, w.data
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"object_{OBJ}")
    pos = d.xpos[bid]; R = d.xmat[bid].reshape(3, 3); tilt = np.degrees(np.arccos(np.clip(R[2, 2], -1, 1)))
    fb = self.feedback; req = self.request
    print(f"[{self._now:6.2f}] obj{OBJ} {pos.round(3).tolist()} tilt {tilt:.1f} | foot est {None if fb.foot_position is None else np.round(fb.foot_position,3).tolist()} target {np.round(req.foot_target,3).tolist() if getattr(req,'foot_target',None) is not None else None} inC {fb.in_contact} F {None if fb.foot_force is None else np.round(fb.foot_force,1).tolist()}", flush=True)
    for s in contacts((f"object_{OBJ}", "fl_", "fr_")): print("     ", s, flush=True)
import dataclasses
row = ex.PHASES[ex.Phase.PUSH]
ex.PHASES[ex.Phase.PUSH] = dataclasses.replace(row, handler=on_push)
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["executor_reason"][:80]) for o in s["objects"]])
