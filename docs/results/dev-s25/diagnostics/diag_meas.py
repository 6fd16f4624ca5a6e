"""Rerun one trial; print each frame's staircase measurement (sides, width) in [T0, T1].
usage: diag_meas.py SCENE T0 T1"""
import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.perception.stairs.filter as F
T0, T1 = float(sys.argv[2]), float(sys.argv[3])
_upd = F.StaircaseEstimator.update
k = [0]
def update(self, m):
    st = _upd(self, m)
    k[0] += 1
    L, R = m.left, m.right
    print(f"frame {k[0]} width {m.width_m:.3f} origin {np.round(m.origin[:2],3).tolist()} L in_view {L.in_view} wall {L.wall} edge {L.edge_y_m:.3f} | R in_view {R.in_view} wall {R.wall} edge {R.edge_y_m:.3f} | steps {sorted(m.steps)} -> est width {st.width_m:.3f} walls {st.wall_left},{st.wall_right}")
    return st
F.StaircaseEstimator.update = update
scene = Path(sys.argv[1])
out = Path("/tmp/s25/diag") / (scene.stem + "-m"); out.mkdir(parents=True, exist_ok=True)
run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
