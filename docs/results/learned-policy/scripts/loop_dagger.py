"""DAgger in the closed loop (session 22 prototype): run one trial per scene with the student
policy, the model-based expert (training gains) labelling every policy tick; each tick executes
the expert's action (plus N(0, DART²)) with probability BETA, else the student's.
usage: [DART=0.03] loop_dagger.py STUDENT.pt BETA OUT.npz SCENE.yaml...
(run from the repo root with PYTHONPATH=.; OUT.npz holds x, y, w as the BC rounds' data files)"""
import logging, sys, time, zlib
from pathlib import Path
import numpy as np
from hal.types import NUM_JOINTS, JointCommand
import pedipush.runtime.session as session_mod
from pedipush.config import load_config
from pedipush.control.learned import LearnedPedipulator
from pedipush.control.model_based import ModelBasedPedipulator
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.control.training.expert import expert_action
from pedipush.control.training.pipeline import expert_control
from pedipush.control.training.presets import PRESETS
from pedipush.eval.runner import TrialSpec, run_trial

student_path, beta, out = sys.argv[1], float(sys.argv[2]), Path(sys.argv[3])
scenes = [Path(s) for s in sys.argv[4:]]
preset = PRESETS["cpu-small"]
import os
DART = float(os.environ.get("DART", "0"))
W = preset.bc.phase_weights
XS, YS, WS = [], [], []
rng = np.random.default_rng(zlib.crc32(f"{student_path} {beta} {out.name}".encode()))  # session 22 drew from hash(): per-process salt

class Mixer:
    def __init__(self, cfg, rigid):
        self.s = LearnedPedipulator(cfg.control.learned, cfg.robot, cfg.control.height_scan.num_points, cfg.runtime.rates_hz.control)
        self.e = ModelBasedPedipulator(expert_control(cfg, preset).model_based, cfg.robot, rigid or RigidBodyModel())
        self.io = self.s.io
    def reset(self):
        self.s.reset(); self.e.reset()
    def act(self, obs):
        x = self.s.observation_vector(obs)
        cs = self.s.act(obs)
        ce = self.e.act(obs)
        st = obs.state
        y = expert_action(self.io, ce, st.joints.position, st.joints.velocity, self.s.kp_spot, self.s.kd_spot)
        XS.append(x.astype(np.float32)); YS.append(y.astype(np.float32)); WS.append(W.get(self.e.phase.value, 1.0))
        if rng.uniform() < beta:
            a = np.clip(y + rng.normal(0.0, DART, y.shape), -self.s.sidecar.action_clip, self.s.sidecar.action_clip)
            self.s.last_action = a
            q = self.s.limits.clamp_position(self.io.joint_targets(a))
            return JointCommand(position=q, velocity=np.zeros(NUM_JOINTS), load=np.zeros(NUM_JOINTS), kp=self.s.kp_spot, kd=self.s.kd_spot, stamp_s=st.stamp_s)
        return cs

session_mod.make_pedipulator = lambda cfg, rigid=None: Mixer(cfg, rigid)
logging.basicConfig(level=logging.ERROR)
for sc in scenes:
    t0 = time.time(); n0 = len(XS)
    r = run_trial(TrialSpec(sc, 0, overrides=("control.policy=learned", f"control.learned.policy_path={student_path}")))
    ok = r["success"] if isinstance(r, dict) else getattr(r, "success", None)
    falls = r["falls"] if isinstance(r, dict) else getattr(r, "falls", None)
    print([(o["kind"], o["outcome"], o.get("executor_reason", "")[:80]) for o in r["objects"]], r.get("failure"))
    print(f"{sc.name}: success {ok} falls {falls} samples {len(XS) - n0} wall {time.time() - t0:.0f} s", flush=True)
    np.savez_compressed(out, x=np.array(XS), y=np.array(YS), w=np.array(WS, np.float32))
