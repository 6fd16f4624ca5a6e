"""Rerun one trial; print the world model's staircase (odom) whenever it changes, next to the
robot's odom-vs-world offset. usage: diag_stairs.py SCENE"""
import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.world.model as WM
import sim_backend.backend as SB
H = {}
_orig_open = SB.open_sim_backend
def _open(*a, **k):
    be = _orig_open(*a, **k); H["h"] = be.handle; return be
SB.open_sim_backend = _open
_set = WM.WorldModel.set_staircase
last = [None]
def set_staircase(self, s, *a, **k):
    r = _set(self, s, *a, **k)
    key = (round(float(s.origin[0]), 3), round(float(s.origin[1]), 3), round(float(s.yaw), 3), round(s.y_center_m, 3), round(s.width_m, 3), s.wall_left, s.wall_right)
    if key != last[0]:
        h = H.get("h")
        ow = h.robot.odom_T_world() if h is not None and hasattr(h, "robot") else None
        off = "" if ow is None else f" odom_T_world t {np.round(ow[:2,3],3).tolist()} yaw {np.degrees(np.arctan2(ow[1,0], ow[0,0])):.2f}°"
        print(f"t={h.world.data.time if h else 0:.2f} stairs origin {key[:2]} yaw {key[2]} yc {key[3]} width {key[4]} walls {key[5]},{key[6]}{off}")
        last[0] = key
    return r
WM.WorldModel.set_staircase = set_staircase
scene = Path(sys.argv[1])
out = Path("/tmp/s25/diag") / (scene.stem + "-st"); out.mkdir(parents=True, exist_ok=True)
run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
