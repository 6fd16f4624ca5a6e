"""Rerun one trial; when an approach aborts as 'leg caught', print what the sim says the swing leg touched (truth)."""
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
def leg_contacts():
    w = W["w"]; m, d = w.model, w.data; out = []
    for i in range(d.ncon):
        c = d.contact[i]
        names = []
        for g in (c.geom1, c.geom2):
            b = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or "world"
            n = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"g{g}"
            names.append(f"{n}({b})")
        if not any(s.split("(")[1].startswith(("fl_", "fr_")) for s in names): continue
        f = np.zeros(6); mujoco.mj_contactForce(m, d, i, f)
        out.append(f"{names[0]}-{names[1]} F {f[0]:.1f}N pos {c.pos.round(3).tolist()}")
    return out
orig = ex.TaskPlanExecutor._approach_tipping
hist = []
def tip(self):
    why = orig(self)
    fb = self.feedback
    hist.append((self._now, fb.in_contact, None if fb.foot_force is None else float(np.linalg.norm(fb.foot_force)), leg_contacts()))
    if why:
        print(f"[{self._now:6.2f}] ABORT {why}", flush=True)
        for t, inc, f, cs in hist[-8:]:
            print(f"   t {t:6.2f} est_contact {inc} est_F {f}", flush=True)
            for s in cs: print("      ", s, flush=True)
        print("   path end", np.round(self._seg.approach.at(1e9), 3).tolist(), "foot", None if fb.foot_position is None else np.round(fb.foot_position, 3).tolist(), flush=True)
    return why
ex.TaskPlanExecutor._approach_tipping = tip
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["executor_reason"][:80]) for o in s["objects"]])
