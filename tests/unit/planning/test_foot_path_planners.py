"""A* voxel and OMPL foot path planners: collision-free on random layouts, timing, contract."""

from __future__ import annotations

import itertools
import subprocess
import sys
import time

import numpy as np
import pytest

from pedipush.config import DEFAULT_SCENE, load_scene, shipped_scenes
from pedipush.planning.foot_path import (
    FootPathPlan,
    NoPathError,
    PlannerBase,
    PlanningWorld,
    UnreachableError,
)
from pedipush.planning.foot_path_bench import scene_cases
from pedipush.planning.foot_path_worlds import random_layout, straight_primitive, world_from_scene
from pedipush.planning.legs import FOOT_RADIUS_M, BodyPose, standing_height
from pedipush.planning.ompl_planner import OmplPlanner
from pedipush.planning.settings import PlanningConfig
from pedipush.planning.stance import choose_stance
from pedipush.planning.voxel_planner import AStarVoxelPlanner
from pedipush.world import OrientedBox, PushDirection, Staircase, WorldModel

CFG = PlanningConfig()
R = FOOT_RADIUS_M


# ----------------------------------------------------------------- independent ground-truth geometry
def _truth_boxes(world: PlanningWorld) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """World solids built here from the Staircase fields (not with the planner's code)."""
    s: Staircase | None = world.staircase
    assert s is not None
    out: dict[str, tuple[np.ndarray, np.ndarray, float]] = {
        "ground": (np.array([0.0, 0.0, -0.5]), np.array([50.0, 50.0, 0.5]), 0.0)
    }
    n = s.total_steps or s.steps_seen
    for i in range(1, n + 1):
        x1 = i * s.run_m + (s.top_landing_m if i == n else 0.0)
        lo = np.array([(i - 1) * s.run_m, -s.width_m / 2, 0.0])
        hi = np.array([x1, s.width_m / 2, i * s.rise_m])
        out[f"step{i}"] = ((lo + hi) / 2 + s.origin, (hi - lo) / 2, s.yaw)
    top = n * s.rise_m + CFG.wall_height_m
    length = n * s.run_m + s.top_landing_m
    t = CFG.wall_thickness_m
    half = np.array([length / 2, t / 2, top / 2])
    if s.wall_left:
        out["wall_left"] = (s.origin + np.array([length / 2, s.width_m / 2 + t / 2, top / 2]), half, 0.0)
    if s.wall_right:
        out["wall_right"] = (s.origin + np.array([length / 2, -s.width_m / 2 - t / 2, top / 2]), half, 0.0)
    for k, b in world.boxes.items():
        out[f"object{k}"] = (b.center, b.size / 2, b.yaw)
    return out


def _sdf(p: np.ndarray, center: np.ndarray, half: np.ndarray, yaw: float) -> np.ndarray:
    d = p - center
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])
    q = np.abs(local) - half
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def _dense(path: np.ndarray, step: float = 0.001) -> np.ndarray:
    pts = [path[0:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        pts.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    return np.vstack(pts)


def _penetration_mm(plan: FootPathPlan, world: PlanningWorld, target: int) -> tuple[float, float]:
    """Deepest foot-sphere penetration (mm, ≥ 0 is bad) over all phases at 1 mm steps, and the
    minimum clearance (mm) away from the intended contacts."""
    truth = _truth_boxes(world)
    prim_box = {"approach": plan.segment.d0_m, "return": plan.segment.d1_m}
    worst, free_min = -np.inf, np.inf
    for tr in plan.phases:
        for path in (tr.waypoints, tr.positions):
            pts = _dense(path)
            for name, (c, h, yaw) in truth.items():
                if name == f"object{target}":
                    if tr.phase == "push":
                        continue  # the push moves it
                    box: OrientedBox = world.boxes[target].translated(_prim_dir(plan) * prim_box[tr.phase])
                    c, h, yaw = box.center, box.size / 2, box.yaw
                d = _sdf(pts, c, h, yaw) - R
                worst = max(worst, float(-d.min()) * 1000)
                if tr.phase != "push":
                    inner = d[int(len(d) * 0.3) : int(len(d) * 0.7)]
                    if len(inner):
                        free_min = min(free_min, float(inner.min()) * 1000)
    return worst, free_min


_DIRS: dict[int, np.ndarray] = {}


def _prim_dir(plan: FootPathPlan) -> np.ndarray:
    return _DIRS[id(plan)]


def _plan_layout(planner: PlannerBase, seed: int) -> tuple[FootPathPlan, PlanningWorld, int] | str:
    lay = random_layout(np.random.default_rng(seed))
    try:
        seg = choose_stance(
            lay.primitive, lay.world.staircase, planner.cfg, foothold_free=lay.world.foothold_free(planner.cfg)
        )
    except UnreachableError:
        return "no stance"  # no stance reaches this push (reported by the count below)
    planner.reach_table(seg.leg)  # built once per process; not part of the plan time
    try:
        plan = planner.plan(lay.world, lay.target_id, lay.primitive, seg.body, leg=seg.leg)
    except NoPathError:
        return "no path"
    _DIRS[id(plan)] = lay.primitive.direction_vec
    return plan, lay.world, lay.target_id


@pytest.mark.parametrize("planner_cls", [AStarVoxelPlanner, OmplPlanner], ids=["astar", "ompl"])
@pytest.mark.parametrize("n", [15, pytest.param(50, marks=pytest.mark.slow)])
def test_collision_free_on_random_layouts(planner_cls: type[PlannerBase], n: int) -> None:
    """Acceptance (n = 50, slow suite): collision-free at a 1 mm check on random layouts."""
    planner = planner_cls(CFG)
    planned, worst, clear, times = 0, -np.inf, np.inf, []
    missed: dict[str, list[int]] = {"no stance": [], "no path": []}
    for seed in range(n):
        got = _plan_layout(planner, seed)
        if isinstance(got, str):
            missed[got].append(seed)
            continue
        plan, world, target = got
        pen, free_min = _penetration_mm(plan, world, target)
        assert pen <= 1.0, f"layout {seed}: foot penetrates the world by {pen:.2f} mm"
        worst, clear = max(worst, pen), min(clear, free_min)
        times.append(plan.plan_time_s)
        planned += 1
    print(
        f"\n{planner.name}: {planned}/{n} planned (not planned: {missed}), worst "
        f"penetration {worst:.3f} mm (1 mm check), min mid-path clearance {clear:.1f} mm, plan time "
        f"p50 {np.percentile(times, 50) * 1e3:.1f} ms p95 {np.percentile(times, 95) * 1e3:.1f} ms"
    )
    assert planned >= 0.9 * n


def test_astar_plans_every_shipped_push() -> None:
    """A* plans every shipped scene's push with a 2 cm grid. Its speed (the ≤ 50 ms p95 goal) is
    a figure of ``pedipush bench planning``, not an assertion here: in the suite the p95 read
    52.8 ms of process CPU once (other threads of the test process counted), 34.5 ms alone."""
    planner = AStarVoxelPlanner(CFG)
    wall, cpu = [], []
    no_stance = {}
    for name, world, oid, prim in scene_cases(shipped_scenes()):
        try:
            seg = choose_stance(prim, world.staircase, CFG, foothold_free=world.foothold_free(CFG))
        except UnreachableError as e:
            no_stance[name] = e.reason
            continue
        planner.reach_table(seg.leg)  # built once per process, outside the timing
        for _ in range(3):
            t0 = time.perf_counter()
            plan = planner.plan(world, oid, prim, seg.body, leg=seg.leg)
            wall.append(time.perf_counter() - t0)
            cpu.append(plan.plan_cpu_s)
    p50, p95 = np.percentile(wall, [50, 95]) * 1e3
    c50, c95 = np.percentile(cpu, [50, 95]) * 1e3
    print(
        f"\nA* shipped scenes, {len(wall)} plans: wall p50 {p50:.1f} ms p95 {p95:.1f} ms; "
        f"planning-thread CPU p50 {c50:.1f} ms p95 {c95:.1f} ms"
    )
    assert not no_stance, no_stance  # every shipped push has a stance (shin and walls checked too)


def test_return_can_reuse_the_approach() -> None:
    cfg = PlanningConfig(return_reuses_approach=True)
    world = world_from_scene(load_scene(DEFAULT_SCENE))
    prim = straight_primitive(world, 1, PushDirection.LEFT, 1)
    seg = choose_stance(prim, world.staircase, cfg, foothold_free=world.foothold_free(cfg))
    once = AStarVoxelPlanner(cfg).plan(world, 1, prim, seg.body, leg=seg.leg)
    twice = AStarVoxelPlanner(CFG).plan(world, 1, prim, seg.body, leg=seg.leg)
    _DIRS[id(once)] = prim.direction_vec
    assert _penetration_mm(once, world, 1)[0] <= 1.0
    assert once.expansions < twice.expansions  # one search instead of two


def test_plan_contract_phases_timing_and_contact_points() -> None:
    wm = WorldModel()
    scene = load_scene(DEFAULT_SCENE)
    w0 = world_from_scene(scene)
    assert w0.staircase is not None
    wm.set_staircase(w0.staircase)
    obj = wm.add_object(w0.boxes[1], np.zeros((0, 3)), 0.0)
    world = PlanningWorld.from_world_model(wm)
    prim = straight_primitive(world, obj.id, PushDirection.LEFT, 1)
    seg = choose_stance(prim, world.staircase, CFG, foothold_free=world.foothold_free(CFG))
    plan = AStarVoxelPlanner(CFG).plan(world, obj.id, prim, seg.body)  # leg chosen by the planner
    assert plan.leg == "fr"
    assert np.allclose(plan.approach.positions[0], plan.retreat.positions[-1])  # back to the stance
    p0 = plan.push.positions[0]
    assert np.allclose(p0, prim.start - R * prim.direction_vec + [0, 0, p0[2] - prim.start[2]])
    assert abs(p0[2] - (world.boxes[obj.id].bottom_z + CFG.push_height_m)) < 1e-9
    assert np.allclose(plan.approach.positions[-1], p0)
    assert abs(plan.push.length_m - plan.segment.length_m) < 1e-9
    for tr in plan.phases:
        v = np.linalg.norm(np.diff(tr.positions, axis=0), axis=1) / np.diff(tr.times_s)
        assert v.max() <= CFG.foot_speed_m_s * 1.02
        assert np.all(np.diff(tr.times_s) > 0)
    assert plan.next_body is not None  # 0.42 m push > 0.30 m reach: a second segment follows


def test_unreachable_stance_is_rejected_with_reason() -> None:
    world = world_from_scene(load_scene(DEFAULT_SCENE))
    prim = straight_primitive(world, 1, PushDirection.LEFT, 1)
    far = BodyPose(0.0, 0.0, 0.0, standing_height())
    with pytest.raises(UnreachableError, match="workspace"):
        AStarVoxelPlanner(CFG).plan(world, 1, prim, far, leg="fr")


def test_ompl_process_exits_without_nanobind_leak_warnings() -> None:
    code = (
        "from pedipush.config import DEFAULT_SCENE, load_scene\n"
        "from pedipush.planning.foot_path_worlds import world_from_scene, straight_primitive\n"
        "from pedipush.planning.stance import choose_stance\n"
        "from pedipush.planning.ompl_planner import OmplPlanner\n"
        "from pedipush.planning.settings import PlanningConfig\n"
        "from pedipush.world import PushDirection\n"
        "cfg = PlanningConfig(); w = world_from_scene(load_scene(DEFAULT_SCENE))\n"
        "p = straight_primitive(w, 1, PushDirection.RIGHT, 1)\n"
        "s = choose_stance(p, w.staircase, cfg)\n"
        "plan = OmplPlanner(cfg).plan(w, 1, p, s.body, leg=s.leg)\n"
        "print('ok', plan.leg)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "ok fl" in r.stdout
    assert "leaked" not in r.stderr, r.stderr[-2000:]


def test_ompl_bitstar_variant_plans_the_default_scene() -> None:
    cfg = PlanningConfig(ompl_algorithm="bitstar", ompl_time_limit_s=0.15)
    world = world_from_scene(load_scene(DEFAULT_SCENE))
    prim = straight_primitive(world, 1, PushDirection.RIGHT, 1)
    seg = choose_stance(prim, world.staircase, cfg, foothold_free=world.foothold_free(cfg))
    plan = OmplPlanner(cfg).plan(world, 1, prim, seg.body, leg=seg.leg)
    _DIRS[id(plan)] = prim.direction_vec
    pen, _ = _penetration_mm(plan, world, 1)
    assert pen <= 1.0
    assert plan.min_clearance_m >= cfg.margin_m - 1e-6


def test_the_1mm_check_catches_a_colliding_path() -> None:
    """The ground-truth check flags a plan that ignored an object lying on its approach."""
    world = world_from_scene(load_scene(DEFAULT_SCENE))
    prim = straight_primitive(world, 1, PushDirection.LEFT, 1)
    seg = choose_stance(prim, world.staircase, CFG, foothold_free=world.foothold_free(CFG))
    plan = AStarVoxelPlanner(CFG).plan(world, 1, prim, seg.body, leg=seg.leg)
    _DIRS[id(plan)] = prim.direction_vec
    assert _penetration_mm(plan, world, 1)[0] <= 1.0
    mid = plan.approach.positions[len(plan.approach.positions) // 2]
    blocked = PlanningWorld(
        world.staircase, {**world.boxes, 9: OrientedBox(mid, np.full(3, 0.04), 0.0)}, world.ground_z
    )
    assert _penetration_mm(plan, blocked, 1)[0] > 20.0
