"""Rerun one trial; at each push's start and at each lower-leg/tread contact, compare the body
the planner assumed (stance_pose on the estimated stairs) with the sim's true body, and the shank
margin of the true foot at each (true stairs and estimated stairs)."""
import sys, tempfile, dataclasses, math
from pathlib import Path
import numpy as np
import mujoco
import sim_backend.world as sw
from pedipush.planning import executor as ex
from pedipush.planning.legs import BodyPose
from pedipush.planning.stance import stance_pose, shank_margin
from pedipush.eval.runner import TrialSpec, run_trial
W = {}
orig_init = sw.SimWorld.__init__
def init(self, model, data, *a, **k):
    orig_init(self, model, data, *a, **k); W["w"] = self
sw.SimWorld.__init__ = init
orig = ex.TaskPlanExecutor._on_push
last = [-1.0, None]
def body_truth(w):
    m, d = w.model, w.data
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "body")
    R = d.xmat[bid].reshape(3, 3); p = d.xpos[bid]
    yaw = math.atan2(R[1, 0], R[0, 0]); pitch = math.asin(-R[2, 0]); roll = math.atan2(R[2, 1], R[2, 2])
    return p.copy(), yaw, pitch, roll
def on_push(self):
    orig(self)
    w = W["w"]; m, d = w.model, w.data
    leg = self._seg.leg
    shin = False
    for i in range(d.ncon):
        c = d.contact[i]
        for g, o in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            b = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or ""
            on = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, o) or ""
            if b == f"{leg}_lleg" and not (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "").endswith("foot") and on.startswith("stair"):
                shin = True
    first = last[1] is not self._seg
    if not (first or (shin and self._now - last[0] > 0.3)): return
    last[0] = self._now; last[1] = self._seg
    sp = self._seg.body_pose
    stairs = self.world.staircase()
    pc = CFG["cfg"].planning
    planned = stance_pose(stairs, sp.x, sp.y, sp.yaw, (self.world.ground_z or 0.0), pc)
    p, yaw, pitch, roll = body_truth(w)
    # truth is in world; the robot's odom drifts: express truth body in odom via the foot offset
    fid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot_site")
    foot_w = d.site_xpos[fid].copy()
    fb = self.feedback
    print(f"[{self._now:6.2f}] {'SHIN' if shin else 'start'} leg {leg}", flush=True)
    print(f"    planned body (odom) x {planned.x:.3f} y {planned.y:.3f} z {planned.z:.3f} yaw {planned.yaw:.3f} pitch {math.degrees(planned.pitch):.1f}°", flush=True)
    bp = fb.body_pose
    print(f"    measured body (odom SE2) {None if bp is None else (round(bp.x,3), round(bp.y,3), round(bp.yaw,3))}", flush=True)
    print(f"    true body (world) {p.round(3).tolist()} yaw {yaw:.3f} pitch {math.degrees(pitch):.1f}° roll {math.degrees(roll):.1f}° | true foot {foot_w.round(3).tolist()} est foot {None if fb.foot_position is None else np.round(fb.foot_position,3).tolist()}", flush=True)
    tb = BodyPose(float(p[0]), float(p[1]), yaw, float(p[2]), pitch)
    from pedipush.planning.legs import shank_points
    kid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_lleg")
    sp_true = shank_points(leg, tb, [foot_w])[0]
    print(f"    true knee {d.xpos[kid].round(3).tolist()} model knee(true body, true foot) {sp_true[0].round(3).tolist()} | joint q {[round(float(d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, leg + j)]]),3) for j in ('_hx','_hy','_kn')]}", flush=True)
    ts = TRUE["stairs"]
    if fb.foot_position is not None:
        from pedipush.planning.stance import shank_clearance
        from pedipush.planning.legs import SHANK_RADIUS_M
        for nn in (8, 16, 400):
            c = shank_clearance(ts, shank_points(leg, tb, [foot_w], nn))[0].min() - SHANK_RADIUS_M
            print(f"    true body+foot, n={nn}: capsule clearance to the true steps {c*1000:.1f} mm", flush=True)
        print(f"    shank margin (true stairs): planned body + est foot {shank_margin(leg, planned, [fb.foot_position], ts, pc)[0]*1000:.1f} mm; true body + true foot {shank_margin(leg, tb, [foot_w], ts, pc)[0]*1000:.1f} mm; est stairs planned body {shank_margin(leg, planned, [fb.foot_position], stairs, pc)[0]*1000:.1f} mm", flush=True)
    if stairs is not None:
        print(f"    est stairs origin {np.round(stairs.origin,3).tolist()} yaw {stairs.yaw:.3f} rise {stairs.rise_m:.3f} run {stairs.run_m:.3f} | true origin {np.round(ts.origin,3).tolist()} yaw {ts.yaw:.3f} rise {ts.rise_m:.3f} run {ts.run_m:.3f}", flush=True)
row = ex.PHASES[ex.Phase.PUSH]
ex.PHASES[ex.Phase.PUSH] = dataclasses.replace(row, handler=on_push)
CFG = {}; TRUE = {}
from pedipush.config import load_config
CFG["cfg"] = load_config([])
from pedipush.config import load_scene
from sim_backend.truth import staircase_truth
TRUE["stairs"] = staircase_truth(load_scene(sys.argv[1]))
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["executor_reason"][:80]) for o in s["objects"]])
