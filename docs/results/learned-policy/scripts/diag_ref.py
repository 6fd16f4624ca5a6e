# usage: diag_ref.py POLICY|mb [SCENE]  (scene name under configs/scenes, default "default"); prints the
# tripod foot, request, phase-less reference, estimator flag and residual every 0.1 s
import sys, tempfile, numpy as np
pol = sys.argv[1]
scene = sys.argv[2] if len(sys.argv) > 2 else "default"; sys.argv = ["x", f"configs/scenes/{scene}.yaml", "0"]
import pedipush.runtime.control_task as ct
orig_tick = ct.ControlTask.tick
last = [-1]
def tick(self, now_s):
    orig_tick(self, now_s)
    m = self._mode.value if self._mode else None
    held = now_s - self._mode_t0
    if m == "tripod" and held > -0.7 and now_s - last[0] >= 0.1:
        last[0] = now_s
        st = self.latest_state.get()
        q = self.rigid.config(st.body.position, st.body.quaternion, st.joints.position)
        li = ("fl","fr").index(self._leg) if self._leg in ("fl","fr") else 1; f = self.rigid.foot_positions(q)[li]
        ref = getattr(self, "_foot_ref", None)
        print(f"held {held:4.2f} contacts {''.join('x' if c else '.' for c in st.foot_contacts)} foot {np.round(f,3)} req {None if self._req.foot_target is None else np.round(self._req.foot_target,3)} ref {None if ref is None else np.round(ref,3)} est {self._contact} res {np.round(self._tau_ext,2)} leg {self._leg}", flush=True)
        if held > 9: raise SystemExit
ct.ControlTask.tick = tick
src = open("/work/main/docs/results/dev-758bed9/diagnostics/diag_approach.py").read()
src = src.replace('TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False)',
 f'TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False, overrides=("control.policy={"model_based" if pol == "mb" else "learned"}", "control.learned.policy_path={pol}"))')
exec(compile(src, "diag", "exec"))
