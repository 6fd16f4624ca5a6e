"""The model-based expert alone in the training env: falls by start attitude.
usage: [WPH=lo,hi WPA=lo,hi] expert_stairs.py ON_STAIRS_FRACTION [FRONT_LO,FRONT_HI] [STEPS] [FORCE_N]
(8 stair envs; foot forces up to FORCE_N, default 30; WPH / WPA: the waypoint height / ahead ranges)"""
import sys; sys.path.insert(0, "/work/main")
import numpy as np, math
from pedipush.config import load_config
from pedipush.control.learned import PolicyIO
from pedipush.control.training.export import make_sidecar
from pedipush.control.training.pipeline import expert_control
from pedipush.control.training.presets import PRESETS
from pedipush.control.training.task import PedipulationTask
from sim_backend.training_env import PedipulationTrainingEnv, TrainingEnvSettings
cfg = load_config()
frac = float(sys.argv[1]); front = tuple(map(float, sys.argv[2].split(","))) if len(sys.argv) > 2 else (-0.05, 0.4)
steps = int(sys.argv[3]) if len(sys.argv) > 3 else 650
p = PRESETS["cpu-small"]
import os
if os.environ.get("WPH"): p = p.model_copy(update={"commands": p.commands.model_copy(update={"waypoint_height_m": tuple(map(float, os.environ["WPH"].split(","))), "waypoint_ahead_m": tuple(map(float, os.environ.get("WPA","0,0.4").split(",")))})})
n = 8
env = PedipulationTrainingEnv(TrainingEnvSettings.from_sim(cfg.sim, num_envs=n, foot_force_max_n=float(sys.argv[4]) if len(sys.argv) > 4 else 30.0, stairs_fraction=1.0, on_stairs_fraction=frac, on_stairs_front_m=front), cfg.robot, seed=11)
io = PolicyIO(make_sidecar(p, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control))
task = PedipulationTask(env, io, p, expert_control(cfg, p), cfg.robot, seed=11)
start_tilt = [math.degrees(math.acos(np.clip(env.episodes[i].data.xmat[env._base, 8], -1, 1))) for i in range(n)]
import collections
hist = [collections.deque(maxlen=40) for _ in range(n)]
eps = 0; falls = []
orig = env.step
last = {}
def step(*a):
    r = orig(*a); last['r'] = r; return r
env.step = step
for k in range(steps):
    a = task.expert_actions()
    phases = task.expert_phases()
    detail = []
    for i in range(n):
        e = task.experts[i]
        leg = e.leg
        if e.swing_ref is not None and leg is not None:
            li = ("fl", "fr").index(leg)
            detail.append(f"{task.steps[i] * task.dt - e._t_phase:.2f} s in phase, ref {e.swing_ref[2] - e.rest[li, 2]:+.2f} m above rest, "
                          f"{np.linalg.norm(e.swing_ref[:2] - e.rest[li, :2]):.2f} m out, yaw off {math.degrees(e._yaw_off):.1f} deg")
        else:
            detail.append("")
    legs = [task.command(i)[0] for i in range(n)]
    info = task.step(a)
    for i in range(n):
        hist[i].append((phases[i][:3], round(float(last['r'].tilt_deg[i]))))
    for i in np.flatnonzero(info.terminated):
        if len(falls) < 3:
            print("before fall", list(hist[i])[::2])
        r = last['r']; falls.append((k, int(i), round(start_tilt[i], 1), 'trunk' if r.trunk_contact[i] else f"tilt {r.tilt_deg[i]:.0f}", phases[i], legs[i], detail[i]))
    for i in np.flatnonzero(info.terminated | info.timeout):
        eps += 1
        start_tilt[i] = math.degrees(math.acos(np.clip(env.episodes[i].data.xmat[env._base, 8], -1, 1)))
print("episodes ended", eps, "falls", len(falls))
for f in falls:
    print(f)
