import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.tracking.tracker as T
_rb = T.riser_bounded
n = [0]
def rb(box, stairs):
    r = _rb(box, stairs)
    n[0] += 1
    if n[0] % 50 == 1 and stairs is not None:
        k = round((box.bottom_z - float(stairs.origin[2])) / stairs.rise_m)
        print(f"riser_bounded: size {np.round(box.size,3).tolist()} k {k} total {stairs.total_steps} seen {stairs.steps_seen} run {stairs.run_m:.3f} rect {np.round(T._rect(box, stairs),3).tolist()} -> {np.round(r.size,3).tolist()}")
    return r
T.riser_bounded = rb
scene = Path(sys.argv[1]); out = Path("/tmp/s25/diag") / (scene.stem + "-r"); out.mkdir(parents=True, exist_ok=True)
run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
