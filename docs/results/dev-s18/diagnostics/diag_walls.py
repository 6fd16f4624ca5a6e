"""Rerun one trial; print the staircase estimator's wall votes whenever a side's wall flag or the
frame's wall observation changes (and estimator restarts)."""
import sys, tempfile
from pathlib import Path
import numpy as np
import pedipush.perception.stairs.filter as f
from pedipush.eval.runner import TrialSpec, run_trial
orig = f.StaircaseEstimator.update
state = {}
def update(self, m):
    before = list(self._walls)
    st = orig(self, m)
    obs = tuple((o.in_view, o.wall) for o in (m.left, m.right))
    key = (obs, st.wall_left, st.wall_right)
    if key != state.get("k"):
        state["k"] = key
        print(f"frame {self.frames:4d}: obs L {obs[0]} R {obs[1]} votes {before}->{self._walls} "
              f"walls {st.wall_left},{st.wall_right} wall_y {np.round(self._wall_y,3).tolist()} width {st.width_m:.3f}", flush=True)
    return st
f.StaircaseEstimator.update = update
orig_reset = f.StaircaseEstimator.reset
def reset(self):
    print(f"RESET after frame {self.frames}", flush=True); orig_reset(self)
f.StaircaseEstimator.reset = reset
s = run_trial(TrialSpec(Path(sys.argv[1]), int(sys.argv[2]), out_dir=Path(tempfile.mkdtemp()), rerun=False))
print("RESULT", s["success"], [(o["kind"], o["outcome"], o["final_tracking_error_m"], o["executor_reason"][:90]) for o in s["objects"]])
