"""Rerun one trial with INFO logs: rr.py SCENE_YAML [trial] OUT"""
import logging, sys
from pathlib import Path
from pedipush.eval.runner import run_trial
from pedipush.eval.runner import TrialSpec
logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s", stream=sys.stdout)
for n in ("numba", "matplotlib", "PIL"): logging.getLogger(n).setLevel(logging.WARNING)
scene = Path(sys.argv[1]); trial = int(sys.argv[2]); out = Path(sys.argv[3]); out.mkdir(parents=True, exist_ok=True)
r = run_trial(TrialSpec(scene, trial, out_dir=out, rerun=False))
import json; print("RESULT", json.dumps(r if isinstance(r, dict) else getattr(r, "__dict__", str(r)), default=str)[:3000])
