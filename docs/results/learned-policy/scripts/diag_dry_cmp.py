import sys, tempfile, numpy as np, yaml
from pathlib import Path
pol = sys.argv[1]; mode = sys.argv[2]
from pedipush.config import load_config
from pedipush.control import learned as L
from pedipush.control.model_based import ModelBasedPedipulator
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.control.training.presets import PRESETS
from pedipush.control.training.pipeline import expert_control
from pedipush.control.training.expert import equivalent_targets
cfg = load_config()
p = PRESETS["cpu-small"]
exp = ModelBasedPedipulator(expert_control(cfg, p).model_based, cfg.robot, RigidBodyModel())
kp = np.full(12, p.kp); kd = np.full(12, p.kd)
orig_act = L.LearnedPedipulator.act
orig_reset = L.LearnedPedipulator.reset
def reset(self):
    orig_reset(self); exp.reset()
rows = []
def act(self, obs):
    c = orig_act(self, obs); e = exp.act(obs); st = obs.state
    qe = equivalent_targets(e, st.joints.position, st.joints.velocity, kp, kd)
    rows.append((st.stamp_s, obs.manipulating_leg, exp.phase.value, np.abs(c.position - qe), st.foot_contacts))
    if len(rows) % 10 == 0:
        blk = rows[-10:]; d = np.array([r[3] for r in blk])
        print(f"{blk[0][0]:6.2f} {blk[0][1]} {blk[0][2]:8s} |dq| mean {d.mean():.3f} max {d.max():.3f} (joint {d.max(0).argmax()}) contacts {''.join('x' if c else '.' for c in blk[-1][4])}", flush=True)
    return c
L.LearnedPedipulator.act = act; L.LearnedPedipulator.reset = reset
if mode == "bench":
    from cli.bench.control_harness import open_control_sim, run_sweep
    cfg2 = load_config([], ["control.policy=learned", f"control.learned.policy_path={pol}"])
    sim = open_control_sim(cfg2, seed=0, nominal=False, trial=1)
    print(run_sweep(sim, "fr"))
else:
    sys.argv = ["x", "configs/scenes/default.yaml", "0"]
    src = open("/work/main/docs/results/dev-758bed9/diagnostics/diag_approach.py").read()
    src = src.replace('TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False)',
     f'TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False, overrides=("control.policy=learned", "control.learned.policy_path={pol}"))')
    exec(compile(src, "diag", "exec"))
