"""Rerun one trial; print every primitive_through shift (cm) with the phase reason.
usage: diag_line.py SCENE"""
import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.planning.executor as EX
_pt = EX.primitive_through
def pt(prim, center):
    r = _pt(prim, center)
    if r is not prim:
        print(f"shift {np.round((r.path[0].center - prim.path[0].center)[:2]*100,1).tolist()} cm, dir {prim.direction.value} len {prim.length_m:.2f}")
    return r
EX.primitive_through = pt
_go = EX.TaskPlanExecutor._go
def go(self, phase, reason):
    print(f"  {phase.value}: {reason[:200]}")
    return _go(self, phase, reason)
EX.TaskPlanExecutor._go = go
scene = Path(sys.argv[1])
out = Path("/tmp/dev-s26-diag") / (scene.stem + "-line"); out.mkdir(parents=True, exist_ok=True)
run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
