"""Run one trial of a shipped scene in the tree on sys.path[0]; print the per-object report."""
import sys, json, tempfile
from pathlib import Path
from cli.run_cmd import run_sim
from pedipush.config import SCENES_DIR
scene, trial = sys.argv[1], int(sys.argv[2])
out = Path(tempfile.mkdtemp(prefix=f"one-{scene}-{trial}-"))
s = run_sim(SCENES_DIR / f"{scene}.yaml", None, [f"sim.trial={trial}"], out, None, show_progress=False, rerun=False)
rows = [f"{o['kind']}: {o['outcome']} pushes {o['pushes']} pred {o['prediction_errors_m']} track {o['final_tracking_error_m']} | {o['executor_reason']}" for o in s["objects"]]
print(f"RESULT {scene} t{trial} success={s['success']} climbed={s['climbed']} failure={s.get('failure')}: " + "; ".join(rows), flush=True)
