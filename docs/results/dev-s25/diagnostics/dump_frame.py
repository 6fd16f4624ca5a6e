"""Rerun one trial; save measure_sides' inputs of frame N (counted in calls) to OUT.npz and stop.
usage: dump_frame.py SCENE N OUT"""
import sys
from pathlib import Path
import numpy as np
from pedipush.eval.runner import run_trial, TrialSpec
import pedipush.perception.stairs.profile as P
N, OUT = int(sys.argv[2]), sys.argv[3]
_ms = P.measure_sides
k = [0]
def ms(pts, nrm, u, v, z, yaw, z0, rise, run, run_fit, u0, level_of, risers, steps_seen, sensor_pose, cfg, prior, sig, bottom_slope=None):
    k[0] += 1
    sig0 = dict(sig)
    r = _ms(pts, nrm, u, v, z, yaw, z0, rise, run, run_fit, u0, level_of, risers, steps_seen, sensor_pose, cfg, prior, sig, bottom_slope)
    if k[0] == N:
        import pickle; pickle.dump(dict(args=(pts, nrm, u, v, z, yaw, z0, rise, run, run_fit, u0, level_of, risers, steps_seen, sensor_pose, cfg, prior, sig0, bottom_slope)), open(OUT + ".pkl", "wb"))
        np.savez(OUT, pts=pts, u=u, v=v, z=z, u0=u0, run_fit=run_fit, rise=rise, z0=z0, yaw=yaw, sensor=sensor_pose if sensor_pose is not None else np.eye(4), bottom=np.nan if bottom_slope is None else bottom_slope, hfov=cfg.camera_hfov_deg, width=r.width_m if r else np.nan)
        print("dumped frame", N, "width", r.width_m if r else None, "hfov", cfg.camera_hfov_deg, "bottom", bottom_slope)
        raise SystemExit(0)
    return r
P.measure_sides = ms
scene = Path(sys.argv[1])
out = Path("/tmp/s25/diag") / (scene.stem + "-d"); out.mkdir(parents=True, exist_ok=True)
run_trial(TrialSpec(scene, 0, out_dir=out, rerun=False))
