"""Perception-only probe: how often a single frame splits a true object into several clusters,
or mixes one with something else. For each scene, frames from the robot start and from poses
~0.8 m in front of each object (robot placed kinematically); every config variant runs on the
same frames. usage: probe_clusters.py SCENES_DIR N [key=value,...] ..."""
import sys, math, logging
from pathlib import Path
import numpy as np
from pedipush.config import load_config, load_scene
from pedipush.perception.pipeline import Perception
from sim_backend.backend import open_sim_backend
from sim_backend.truth import stair_yaw_to_odom
logging.disable(logging.WARNING)
import os
VERBOSE = bool(os.environ.get("VERBOSE"))
from scipy.spatial.transform import Rotation as R

def variants(args):
    out = [("base", {})]
    for a in args:
        d = dict(kv.split("=") for kv in a.split(","))
        out.append((a, {k: float(v) if "." in v else int(v) for k, v in d.items()}))
    return out

def inside(pts, c, dims, yaw, m=0.02):
    rot = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    q = (pts[:, :2] - c[:2]) @ rot.T
    return (np.abs(q[:, 0]) <= dims[0] / 2 + m) & (np.abs(q[:, 1]) <= dims[1] / 2 + m) & (np.abs(pts[:, 2] - c[2]) <= dims[2] / 2 + m)

scenes = sorted(Path(sys.argv[1]).glob("*.yaml"))[: int(sys.argv[2])]
vars_ = variants(sys.argv[3:])
tot = {n: dict(views=0, frag=0, mixed=0, missed=0, cover=[], byk={}) for n, _ in vars_}
for sp in scenes:
    cfg = load_config(overrides=[f"sim.scene={sp}"])
    sc = load_scene(sp)
    be = open_sim_backend(cfg, sc)
    h = be.handle
    stairs = h.truth.staircase
    frames = []
    frames.append(h.camera.capture())
    rob = h.robot
    q0 = h.world.data.qpos[rob._rq: rob._rq + 7].copy()
    joints = rob.home_joints()
    for ob in h.truth.objects:
        c_st = stairs.to_stair(ob.center0[None])[0]
        for dy in (-0.15, 0.15):
            p_st = np.array([max(c_st[0] - 0.85, -0.6), c_st[1] + dy, 0.0])
            p = stairs.to_odom(p_st[None])[0] if hasattr(stairs, "to_odom") else None
            if p is None: break
            ground = float(h.truth.support_height(p[None, :2])[0])
            yaw = stairs.yaw + math.atan2(-dy, 0.85) * 0.5
            quat = R.from_euler("z", yaw).as_quat()[[3, 0, 1, 2]]
            rob.set_stance(np.array([p[0], p[1], ground + 0.52]), quat, joints)
            frames.append(h.camera.capture())
    be.close()
    for name, over in vars_:
        c2 = load_config(overrides=[f"perception.{k}={v}" for k, v in over.items()])
        per = Perception(c2.perception)
        per.process(frames[0])
        for fr in frames:
            res = per.process(fr)
            cl = res.clusters
            for ob in h.truth.objects:
                n_true = int(inside(fr.points, ob.center0, ob.dims, ob.yaw0).sum())
                if n_true < 60: continue
                t = tot[name]; t["views"] += 1
                k = t["byk"].setdefault(ob.kind.value if hasattr(ob.kind, "value") else str(ob.kind), [0, 0, 0])
                k[0] += 1
                mine = []
                for c in cl:
                    f = inside(c.points, ob.center0, ob.dims, ob.yaw0, 0.03).mean() if len(c.points) else 0
                    if f >= 0.5: mine.append((c, f))
                    elif f >= 0.15: t["mixed"] += 1
                if not mine:
                    t["missed"] += 1
                    if name == "base" and "-v" in sys.argv[0:1] or VERBOSE:
                        lab = res.labels[inside(fr.points, ob.center0, ob.dims, ob.yaw0)]
                        print("   MISS", sp.stem, ob.kind, n_true, np.bincount(lab.astype(int)+1).tolist(), [len(c.points) for c in cl])
                    continue
                if len(mine) > 1: t["frag"] += 1; k[1] += 1
                if any(f < 0.8 for _, f in mine): t["mixed"] += 1; k[2] += 1
                big = max(mine, key=lambda cf: len(cf[0].points))[0]
                t["cover"].append(float(np.prod(big.box.size[:2]) / (ob.dims[0] * ob.dims[1])))
    print(sp.stem, {n: (v["views"], v["frag"], v["mixed"], v["missed"]) for n, v in tot.items()}, flush=True)
print()
for n, v in tot.items():
    print(f"{n}: views {v['views']} fragmented {v['frag']} mixed {v['mixed']} missed {v['missed']} median area cover {np.median(v['cover']):.2f}  by kind (views, frag, mixed) {v['byk']}")
