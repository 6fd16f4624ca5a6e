"""Rerun one trial; at every walk start print the robot-object contacts the walk starts in, and
per 0.5 s the truth of object TI and the robot's true base. usage: diag_contacts.py SCENE TI"""
import sys, logging
from pathlib import Path
import numpy as np, mujoco
from pedipush.eval.runner import run_trial, TrialSpec
import sim_backend.locomotion as LO
cls = next(c for c in vars(LO).values() if isinstance(c, type) and "_object_contacts" in vars(c))
_start = cls.start
def start(self, goal, t, *a, **k):
    r = _start(self, goal, t, *a, **k)
    names = {k2: (mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, k2[0]), mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, k2[1]), round(v, 4)) for k2, v in self._start_contacts.items()}
    print(f"t={self.data.time:.2f} walk to ({goal.x:.3f},{goal.y:.3f}) start contacts {list(names.values())}")
    return r
cls.start = start
_place = cls.place
def place(self, x, y, yaw):
    _place(self, x, y, yaw)
    if self._object_contacts():
        c = {(mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, a), mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b)): round(v, 4) for (a, b), v in self._object_contacts().items()}
        print(f"t={self.data.time:.2f} placed ({x:.3f},{y:.3f}) contacts {c}")
cls.place = place
scene = Path(sys.argv[1])
out = Path("/tmp/s25/diag") / (scene.stem + "-c"); out.mkdir(parents=True, exist_ok=True)
run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
