"""Rerun one trial; when an approach aborts as 'leg caught', compare the planner's flat-stance shin
(IK at the planned stance) with the true knee and foot (sim truth, mapped to odom)."""
import sys, tempfile
from pathlib import Path
import numpy as np
import mujoco
import sim_backend.robot as sr
import sim_backend.world as sw
from pedipush.planning import executor as ex
from pedipush.planning.legs import BodyPose, shank_points, standing_height
from pedipush.planning.stance import stance_pose, shank_clearance
from pedipush.planning.settings import PlanningConfig
from pedipush.eval.runner import TrialSpec, run_trial
W = {}
o_init = sw.SimWorld.__init__
def init(self, model, data, *a, **k):
    o_init(self, model, data, *a, **k); W["w"] = self
sw.SimWorld.__init__ = init
r_init = sr.SimRobot.__init__
def rinit(self, *a, **k):
    r_init(self, *a, **k); W["r"] = self
sr.SimRobot.__init__ = rinit
orig = ex.TaskPlanExecutor._approach_tipping
def tip(self):
    why = orig(self)
    if why and "leg touched" in why:
        m, d = W["w"].model, W["w"].data
        T = W["r"].odom_T_world()
        to_odom = lambda p: T[:3, :3] @ p + T[:3, 3]
        leg = self._seg.leg
        knee_w = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_lleg")]
        foot_w = d.geom_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")]
        trunk_w = W["r"].true_body_pose()[:3, 3]
        knee, foot, trunk = to_odom(knee_w), to_odom(foot_w), to_odom(trunk_w)
        se2 = self._seg.body_pose
        stairs = self.world.staircase()
        flat = stance_pose(stairs, se2.x, se2.y, se2.yaw, self.world.ground_z or 0.0, PlanningConfig())
        terr = stance_pose(stairs, se2.x, se2.y, se2.yaw, self.world.ground_z or 0.0, PlanningConfig(stance_on_terrain=True))
        print(f"[{self._now:.2f}] {why}", flush=True)
        print("  true trunk odom", np.round(trunk, 3), " planned flat body", round(flat.x,3), round(flat.y,3), round(flat.z,3), " terrain z/pitch", round(terr.z,3), round(np.degrees(terr.pitch),1), flush=True)
        print("  true foot", np.round(foot, 3), " true knee", np.round(knee, 3), flush=True)
        for name, body in (("flat", flat), ("terrain", terr), ("true-trunk-level", BodyPose(float(trunk[0]), float(trunk[1]), se2.yaw, float(trunk[2])))):
            sp = shank_points(leg, body, foot[None])[0]
            c = shank_clearance(stairs, sp).min()
            print(f"  {name}: knee {np.round(sp[0],3)} shin clearance to the estimated steps {c:.3f} (radius-free)", flush=True)
        tsp = np.linspace(knee, foot, 8)
        print(f"  TRUE shin clearance to the estimated steps {shank_clearance(stairs, tsp).min():.3f}", flush=True)
    return why
ex.TaskPlanExecutor._approach_tipping = tip
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["executor_reason"][:80]) for o in s["objects"]])
