"""Rerun one trial; keep every executor tick's phase, tilt, estimated foot force, the governor's
lead/limit and the swing leg's / body's contacts (sim truth); print the last 30 before a fall."""
import sys, tempfile, collections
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
        c = d.contact[i]; names = []
        for g in (c.geom1, c.geom2):
            b = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or "world"
            n = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"g{g}"
            names.append(f"{n}({b})")
        if not any(s.split("(")[1].startswith(("fl_", "fr_", "body")) for s in names): continue
        if any("ground" in s for s in names) and not any("body" in s for s in names): continue
        f = np.zeros(6); mujoco.mj_contactForce(m, d, i, f)
        if f[0] < 1.0: continue
        out.append(f"{names[0]}-{names[1]} {f[0]:.0f}N")
    return out
hist = collections.deque(maxlen=40)
orig_tick = ex.TaskPlanExecutor.tick
def tick(self, now_s):
    orig_tick(self, now_s)
    fb = self.feedback
    g = self._push
    req = self.request
    tgt = None if req.foot_target is None else np.round(req.foot_target, 3).tolist()
    foot = None if fb.foot_position is None else np.round(fb.foot_position, 3).tolist()
    F = None if fb.foot_force is None else np.round(fb.foot_force, 0).tolist()
    hist.append(f"[{now_s:6.2f}] {self.phase.value:10s} tilt {fb.tilt_deg:4.1f} F {F} foot {foot} tgt {tgt} lead {g._lead*1000:.0f}mm lim {g.limit_n:.0f} | " + "; ".join(contacts()))
    if self.phase is ex.Phase.FAILED and hist:
        for h in hist: print(h, flush=True)
        hist.clear()
ex.TaskPlanExecutor.tick = tick
orig_go = ex.TaskPlanExecutor._go
def go(self, phase, reason):
    print(f"[{self._now:6.2f}] {self.phase.value} → {phase.value}: {reason[:160]}", flush=True)
    orig_go(self, phase, reason)
ex.TaskPlanExecutor._go = go
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], s["falls"], [(o["kind"], o["outcome"], o["executor_reason"][:80]) for o in s["objects"]])
