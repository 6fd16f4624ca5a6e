"""Rerun one trial; from T0 on print every 0.1 s the executor phase, body tilt, push force and
tripod limit, the CoM's distance inside the stance triangle, the foot and contact.
usage: diag_fall.py SCENE T0"""
import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.planning.executor as EX
from pedipush.planning.push_force import ray_exit_distance
T0 = float(sys.argv[2])
last = [-1.0]
_tick = EX.TaskPlanExecutor.tick
def tick(self, t):
    r = _tick(self, t)
    fb = self.feedback
    if fb is None or t < T0 or t - last[0] < 0.1 - 1e-9:
        return r
    last[0] = t
    inside = None
    if fb.com is not None and fb.stance_feet is not None:
        pts = np.asarray(fb.stance_feet)[:, :2]
        c = pts.mean(axis=0); d = np.asarray(fb.com)[:2] - c
        n = float(np.linalg.norm(d))
        inside = None if n < 1e-6 else ray_exit_distance(np.asarray(fb.com)[:2], d / n, pts)
    force = limit = None
    if self._prim is not None and fb.foot_position is not None:
        try:
            force, limit = self._push_force(fb)
        except Exception:
            pass
    ff = None if fb.foot_force is None else np.round(np.asarray(fb.foot_force), 0).tolist()
    print(f"t={t:6.2f} {self.phase.value:13s} tilt {fb.tilt_deg:5.1f} contact {int(bool(fb.in_contact))} force {None if force is None else round(force)} limit {None if limit is None else round(limit)} ff {ff} com-edge {None if inside is None else round(inside,3)} foot {None if fb.foot_position is None else np.round(fb.foot_position,3).tolist()} standing {fb.standing}")
    return r
EX.TaskPlanExecutor.tick = tick
scene = Path(sys.argv[1])
out = Path("/tmp/dev-s26-diag") / (scene.stem + "-fall"); out.mkdir(parents=True, exist_ok=True)
run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
