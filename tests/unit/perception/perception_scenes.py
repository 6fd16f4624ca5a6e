"""Random staircase + clutter scenes rendered by the sim camera (H2's builder + SimZedCamera)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from pydantic import ValidationError

from hal.types import PointCloudFrame
from pedipush.scene import Scene
from sim_backend import names
from sim_backend.camera import SimZedCamera
from sim_backend.scene_builder import BuiltScene, build_scene
from sim_backend.truth import SceneTruth
from sim_backend.world import SimWorld

#: ZED 2i ahead of the body box (the SCENES.md default mount sits on top of the body box, whose
#: top then fills the lower half of the image).
CAMERA_MOUNT = (0.45, 0.0, 0.05, 0.0, 0.35, 0.0)
KINDS = ("box", "can", "crate", "frame", "rock")


def _object(rng: np.random.Generator, steps: int, run: float, width: float) -> dict[str, object]:
    kind = KINDS[int(rng.integers(len(KINDS)))]
    step = int(rng.integers(1, min(steps, 3) + 1))
    along_max = run - 0.04
    o: dict[str, object] = {"kind": kind, "step": step, "friction": 0.6}
    if kind == "can":
        r = float(rng.uniform(0.05, min(0.11, along_max / 2)))
        o |= {"radius_m": r, "height_m": float(rng.uniform(0.10, 0.25)), "mass_kg": 1.0}
        lat = 2 * r
    else:
        along = float(rng.uniform(0.12, along_max))
        lat = float(rng.uniform(0.15, 0.4))
        h = float(rng.uniform(0.08, 0.3))
        mass = {"box": 1.5, "crate": 6.0, "frame": 0.8, "rock": 25.0}[kind]
        o |= {"size_m": [along, lat, h], "mass_kg": mass}
    o["lateral_m"] = float(rng.uniform(-(width - lat) / 2 + 0.02, (width - lat) / 2 - 0.02))
    o["yaw_rad"] = 0.0
    return o


def random_scene(seed: int, n_objects: int | None = None) -> Scene:
    """One random layout from the issue's ranges (retries until the objects fit)."""
    rng = np.random.default_rng(1000 + seed)
    steps = int(rng.integers(3, 9))
    rise, run, width = rng.uniform(0.14, 0.22), rng.uniform(0.25, 0.35), rng.uniform(0.9, 1.6)
    yaw = float(rng.uniform(-math.radians(30), math.radians(30)))
    dist = float(rng.uniform(0.8, 2.0))
    sides = ("open", "walled", "wall_left", "wall_right")[int(rng.integers(4))]
    # the first riser's centre lies ``dist`` ahead of the robot, the stair yawed by ``yaw``
    lat = float(rng.uniform(-0.15, 0.15))
    ox, oy = dist * 1.0 - lat * math.sin(yaw), lat * math.cos(yaw)
    k = int(rng.integers(0, 4)) if n_objects is None else n_objects
    for _ in range(50):
        objs = [_object(rng, steps, run, width) for _ in range(k)]
        data = {
            "name": f"rand-{seed}",
            "seed": seed,
            "staircase": {
                "steps": steps,
                "rise_m": rise,
                "run_m": run,
                "width_m": width,
                "sides": sides,
                "origin": [ox, oy, yaw],
                "top_landing_m": 0.8,
            },
            "objects": objs,
            "robot": {"start": [0.0, 0.0, 0.0]},
            "camera": {"mount": list(CAMERA_MOUNT)},
        }
        try:
            return Scene.model_validate(data)
        except ValidationError:
            continue
    raise RuntimeError(f"could not place {k} objects for seed {seed}")


@dataclass
class Rendered:
    scene: Scene
    built: BuiltScene
    truth: SceneTruth
    frame: PointCloudFrame
    robot_points: np.ndarray  # (K, 2, 3) leg capsule segments + body, odom (== world here)
    geomid: np.ndarray  # per valid point: the geom the ray hit
    camera: SimZedCamera


def leg_segments(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(K, 2, 3) segments hip→knee→foot per leg from the robot's link poses."""
    segs = []
    for leg in range(4):
        hip = data.xpos[model.body(names.HIP_BODIES[leg]).id]
        knee = data.xpos[model.body(names.LOWER_LEG_BODIES[leg]).id]
        upper = data.xpos[model.body(names.UPPER_LEG_BODIES[leg]).id]
        foot = data.site_xpos[model.site(names.FOOT_SITES[leg]).id]
        segs += [(hip, upper), (upper, knee), (knee, foot)]
    return np.array(segs)


def render(scene: Scene, seed: int = 0, trial: int = 0, qpos_edit: dict[int, float] | None = None) -> Rendered:
    """Build ``scene`` with the robot standing at its start and cast one camera frame."""
    built = build_scene(scene, trial=trial)
    if qpos_edit:
        for i, q in qpos_edit.items():
            built.data.qpos[i] = q
        mujoco.mj_forward(built.model, built.data)
    world = SimWorld(built.model, built.data)
    cam = SimZedCamera(world, scene.camera, None, np.random.default_rng(seed))
    frame = cam.capture()
    gid = cam.last_geomid[cam.last_valid]
    return Rendered(scene, built, built.truth, frame, leg_segments(built.model, built.data), gid, cam)


# --------------------------------------------------------------------------- evaluation
@dataclass
class LayoutResult:
    seed: int
    detected: bool
    rise_err: float = math.nan
    run_err: float = math.nan
    yaw_err_deg: float = math.nan
    width_err: float = math.nan  # NaN unless both sides were in view
    sides_ok: bool = False
    n_eligible: int = 0  # objects ≥ 8 cm tall and ≥ 50 % visible
    n_found: int = 0
    false_objects: int = 0
    center_errs: tuple[float, ...] = ()
    leg_objects: int = 0
    edge_errs: tuple[float, ...] = ()  # primitive end vs true edge / wall
    block_errs: tuple[float, ...] = ()  # primitive stopped by another object: gap to its true face
    block_dims_errs: tuple[float, ...] = ()  # the same gap to the face of its nominal ``dims`` box
    timing_ms: float = math.nan


def visible_fraction(r: Rendered, index: int) -> tuple[float, int]:
    """(share of the object's box samples inside the camera frustum, pixels that hit it)."""
    o = r.truth.objects[index]
    body = r.built.model.body(names.object_body(index)).id
    hits = int(np.isin(r.geomid, np.flatnonzero(r.built.model.geom_bodyid == body)).sum())
    g = np.linspace(-0.5, 0.5, 3)
    local = np.array([[a, b, c] for a in g for b in g for c in g]) * np.array(o.dims)
    cy, sy = math.cos(o.yaw0), math.sin(o.yaw0)
    rot = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    pts = local @ rot.T + o.center0
    pose = r.frame.sensor_pose
    cam = (pts - pose[:3, 3]) @ pose[:3, :3]  # camera frame: x forward, y left, z up
    f = r.camera.f
    ok = cam[:, 0] > 0.3
    u = np.where(ok, -cam[:, 1] / np.maximum(cam[:, 0], 1e-6) * f, np.inf)
    v = np.where(ok, -cam[:, 2] / np.maximum(cam[:, 0], 1e-6) * f, np.inf)
    w, h = r.scene.camera.resolution
    inside = ok & (np.abs(u) < w / 2) & (np.abs(v) < h / 2)
    return float(inside.mean()), hits


def evaluate(seed: int, perception_cfg: object | None = None) -> LayoutResult:
    from pedipush.perception.pipeline import Perception

    scene = random_scene(seed)
    r = render(scene, seed)
    per = Perception(perception_cfg)  # type: ignore[arg-type]
    res = per.process(r.frame, r.robot_points)
    st, m, s = res.staircase, res.measurement, scene.staircase
    out = LayoutResult(seed=seed, detected=st is not None and m is not None, timing_ms=res.timing_ms["total"])
    if st is None or m is None:
        return out
    out.rise_err = abs(st.rise_m - s.rise_m)
    out.run_err = abs(st.run_m - s.run_m)
    out.yaw_err_deg = abs(math.degrees(math.remainder(st.yaw - s.origin[2], 2 * math.pi)))
    if m.left.in_view and m.right.in_view:
        out.width_err = abs(st.width_m - s.width_m)
    out.sides_ok = st.sides == s.sides.value
    truth_st = r.truth.staircase
    # each true object matches its closest cluster; any other cluster is a false object
    best_of: dict[int, tuple[float, int]] = {}
    for ci, c in enumerate(res.clusters):
        for o in r.truth.objects:
            d = float(np.linalg.norm(c.box.center[:2] - o.center0[:2]))
            if d < max(0.15, 0.5 * max(o.dims[:2])) and d < best_of.get(o.index, (math.inf, -1))[0]:
                best_of[o.index] = (d, ci)
    cluster_of = {ci: oi for oi, (_, ci) in best_of.items()}
    matched = set(best_of)
    cerrs, edge, block, block_dims = [], [], [], []
    real = {o.index: truth_st.to_stair(object_vertices(r, o.index)) for o in r.truth.objects}
    for ci, c in enumerate(res.clusters):
        if ci not in cluster_of:
            if _segment_distance(c.box.center, r.robot_points) < 0.25:
                out.leg_objects += 1
            out.false_objects += 1
            continue
        best = cluster_of[ci]
        o = r.truth.objects[best]
        cerrs.append(float(np.linalg.norm(c.box.center - o.center0)))
        for p in c.primitives:
            sgn = 1.0 if p.direction.value == "left" else -1.0
            e = truth_st.to_stair([p.end_box.center])[0]
            face = e[1] + sgn * p.end_box.size[1] / 2
            blocker = _nearest_other(r, best, e, sgn, real)
            if p.end_reason.value == "collision" and blocker is not None:
                block.append(sgn * (blocker[0] - face))  # > 0: stopped before the true face
                block_dims.append(sgn * (blocker[1] - face))
            elif p.end_reason.value != "max_length":
                edge.append(abs(face - sgn * s.width_m / 2))
    for o in r.truth.objects:
        share, hits = visible_fraction(r, o.index)
        if o.dims[2] >= 0.08 and share >= 0.5 and hits >= 50:
            out.n_eligible += 1
            out.n_found += int(o.index in matched)
    out.center_errs, out.edge_errs, out.block_errs = tuple(cerrs), tuple(edge), tuple(block)
    out.block_dims_errs = tuple(block_dims)
    return out


def object_vertices(r: Rendered, index: int) -> np.ndarray:
    """(K, 3) odom points spanning the object's real geometry as built (box corners, cylinder
    rims, mesh vertices): a rock is a hull of corners pulled inwards, smaller than its ``dims``."""
    m, d = r.built.model, r.built.data
    body = m.body(names.object_body(index)).id
    out = []
    for g in np.flatnonzero(m.geom_bodyid == body):
        rot, pos, size = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], m.geom_size[g]
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            a = m.mesh_vertadr[m.geom_dataid[g]]
            local = m.mesh_vert[a : a + m.mesh_vertnum[m.geom_dataid[g]]]
        elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            t = np.linspace(0, 2 * math.pi, 72, endpoint=False)
            ring = np.column_stack([size[0] * np.cos(t), size[0] * np.sin(t)])
            local = np.vstack([np.column_stack([ring, np.full(72, h)]) for h in (-size[1], size[1])])
        elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            local = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * size[:3]
        else:
            raise ValueError(f"object {index}: unexpected geom type {m.geom_type[g]}")
        out.append(local @ rot.T + pos)
    return np.vstack(out)


def _walled(s: object, sgn: float) -> bool:
    sides = s.sides  # type: ignore[attr-defined]
    return bool(sides.wall_left if sgn > 0 else sides.wall_right)


def _nearest_other(
    r: Rendered, index: int, e: np.ndarray, sgn: float, real: dict[int, np.ndarray]
) -> tuple[float, float] | None:
    """Near face (stair y) of the closest object ahead of ``e`` in the push direction, on the same
    tread and in the same lane (overlapping along the stair), from the objects' real geometry
    (``real``: stair-frame vertices per object; :func:`object_vertices`). Returns (real face,
    face of its nominal ``dims`` box); a rock's hull lies inside its ``dims``."""
    me = r.truth.objects[index]
    mx = real[index][:, 0]
    best = None
    for o in r.truth.objects:
        if o.index == index or o.step != me.step:
            continue
        ox, oy = real[o.index][:, 0], real[o.index][:, 1]
        if ox.max() < mx.min() or ox.min() > mx.max():
            continue
        near = float(oy.min() if sgn > 0 else oy.max())
        if sgn * (near - e[1]) > 0 and (best is None or sgn * (near - best[0]) < 0):
            dy = o.yaw0 - r.truth.staircase.yaw
            half_y = 0.5 * (abs(o.dims[0] * math.sin(dy)) + abs(o.dims[1] * math.cos(dy)))
            dims_near = float(r.truth.staircase.to_stair([o.center0])[0][1] - sgn * half_y)
            best = (near, dims_near)
    return best


def _segment_distance(p: np.ndarray, segs: np.ndarray) -> float:
    a, b = segs[:, 0], segs[:, 1]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(1) / np.maximum((ab**2).sum(1), 1e-12), 0, 1)
    return float(np.linalg.norm(a + t[:, None] * ab - p, axis=1).min())


def summary(results: list[LayoutResult]) -> dict[str, float]:
    det = [x for x in results if x.detected]

    def pct(vals: list[float], q: float) -> float:
        v = [x for x in vals if not math.isnan(x)]
        return float(np.percentile(v, q)) if v else math.nan

    rise = [x.rise_err for x in det]
    run = [x.run_err for x in det]
    yaw = [x.yaw_err_deg for x in det]
    width = [x.width_err for x in det]
    cerr = [e for x in det for e in x.center_errs]
    edges = [e for x in det for e in x.edge_errs]
    blocks = [e for x in det for e in x.block_errs]
    elig = sum(x.n_eligible for x in results)
    return {
        "layouts": len(results),
        "detected": len(det),
        "rise_med_cm": 100 * pct(rise, 50),
        "rise_p95_cm": 100 * pct(rise, 95),
        "run_med_cm": 100 * pct(run, 50),
        "run_p95_cm": 100 * pct(run, 95),
        "yaw_med_deg": pct(yaw, 50),
        "yaw_p95_deg": pct(yaw, 95),
        "width_p95_cm": 100 * pct(width, 95),
        "width_n": float(sum(not math.isnan(w) for w in width)),
        "sides_acc": sum(x.sides_ok for x in det) / max(len(det), 1),
        "recall": sum(x.n_found for x in results) / elig if elig else math.nan,
        "eligible": float(elig),
        "false_frames": sum(x.false_objects > 0 for x in results) / max(len(results), 1),
        "center_med_cm": 100 * pct(cerr, 50),
        "center_p95_cm": 100 * pct(cerr, 95),
        "leg_objects": float(sum(x.leg_objects for x in results)),
        "edge_max_cm": 100 * max(edges, default=math.nan),
        "edge_p95_cm": 100 * pct(edges, 95),
        "edge_n": float(len(edges)),
        "edge_within3": float(np.mean(np.array(edges) <= 0.03)) if edges else math.nan,
        "block_min_cm": 100 * min(blocks, default=math.nan),
        "block_max_cm": 100 * max(blocks, default=math.nan),
        "block_n": float(len(blocks)),
        "block_dims_min_cm": 100 * min((e for x in det for e in x.block_dims_errs), default=math.nan),
        "time_p50_ms": pct([x.timing_ms for x in results], 50),
    }
