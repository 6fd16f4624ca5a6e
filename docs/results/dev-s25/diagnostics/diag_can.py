import sys
from pathlib import Path
import numpy as np, mujoco
from pedipush.eval.runner import run_trial, TrialSpec
import sim_backend.backend as SB
_orig_open = SB.open_sim_backend
T0, T1, NAME = float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
def _open(*a, **k):
    be = _orig_open(*a, **k); h = be.handle; w = h.world
    m, d = w.model, w.data
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, NAME)
    last = [0.0]
    def probe(t):
        if not (T0 <= d.time <= T1) or d.time - last[0] < 0.25: return
        last[0] = d.time
        others = set()
        for i in range(d.ncon):
            b1, b2 = (int(m.geom_bodyid[g]) for g in d.contact.geom[i])
            if bid in (b1, b2):
                o = b2 if b1 == bid else b1
                others.add(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, o) or mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, d.contact.geom[i][0 if b1 != bid else 1]))
        print(f"t={d.time:.2f} can {np.round(d.xpos[bid],3).tolist()} v {np.round(d.cvel[bid][3:],3).tolist()} contacts {sorted(others)}")
    w.add_controller(probe, 100.0, "probe")
    return be
SB.open_sim_backend = _open
scene = Path(sys.argv[1])
out = Path("/tmp/s25/diag") / (scene.stem + "-can"); out.mkdir(parents=True, exist_ok=True)
run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
