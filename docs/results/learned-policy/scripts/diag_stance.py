import sys, tempfile, numpy as np
pol = sys.argv[1]; scene = sys.argv[2]
sys.argv = ["x", f"configs/scenes/{scene}.yaml", "0"]
import pedipush.runtime.control_task as ct
from hal.types import tilt_deg
orig_tick = ct.ControlTask.tick
seen = [0]
def tick(self, now_s):
    orig_tick(self, now_s)
    m = self._mode.value if self._mode else None
    if m == "tripod" and now_s - self._mode_t0 >= 0 and seen[0] < 3:
        st = self.latest_state.get()
        from pedipush.config import load_config
        q = np.asarray(st.joints.position)
        print(f"TRIPOD {scene} leg {self._leg} tilt {tilt_deg(st.body.quaternion):.1f} q {np.round(q,2)}", flush=True)
        seen[0] += 1
        if seen[0] >= 3: raise SystemExit
ct.ControlTask.tick = tick
src = open("/work/main/docs/results/dev-758bed9/diagnostics/diag_approach.py").read()
src = src.replace('TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False)',
 f'TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False, overrides=("control.policy={"model_based" if pol == "mb" else "learned"}", "control.learned.policy_path={pol}"))')
exec(compile(src, "diag", "exec"))
