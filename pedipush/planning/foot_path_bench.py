"""Planning benchmark: plan time, path length and clearance of both planners on scenes and layouts."""

from __future__ import annotations

import logging
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from pedipush.config import load_scene
from pedipush.planning.foot_path import NoPathError, PlannerBase, PlanningWorld
from pedipush.planning.foot_path_worlds import random_layout, straight_primitive, world_from_scene
from pedipush.planning.legs import FOOT_RADIUS_M, UnreachableError
from pedipush.planning.ompl_planner import OmplPlanner
from pedipush.planning.settings import PlanningConfig
from pedipush.planning.stance import choose_stance
from pedipush.planning.voxel_planner import AStarVoxelPlanner
from pedipush.world import MovablePrimitive, PushDirection

log = logging.getLogger(__name__)

Case = tuple[str, PlanningWorld, int, MovablePrimitive]
#: a scene's object and direction is a bench case when its straight push is at least this long (m)
MIN_CASE_PUSH_M = 0.03


def scene_cases(scenes: Iterable[Path]) -> list[Case]:
    """Every object of every scene, pushed left and right (nominal geometry)."""
    out: list[Case] = []
    for path in scenes:
        scene = load_scene(path)
        world = world_from_scene(scene)
        for oid, obj in zip(sorted(world.boxes), scene.objects, strict=True):
            for d in PushDirection:
                prim = straight_primitive(world, oid, d, obj.step)
                if prim.length_m >= MIN_CASE_PUSH_M:
                    out.append((f"{scene.name}/{oid}/{d.value}", world, oid, prim))
    return out


def layout_cases(n: int, seed: int = 0) -> list[Case]:
    out: list[Case] = []
    for k in range(n):
        lay = random_layout(np.random.default_rng(seed + k))
        out.append((f"layout{seed + k}", lay.world, lay.target_id, lay.primitive))
    return out


def _stats(planner: PlannerBase, cases: list[Case], repeats: int) -> dict[str, object]:
    times: list[float] = []
    cpu: list[float] = []
    lengths: list[float] = []
    clearances: list[float] = []
    failures: dict[str, str] = {}
    cfg = planner.cfg
    for name, world, oid, prim in cases:
        try:
            seg = choose_stance(prim, world.staircase, cfg, foothold_free=world.foothold_free(cfg))
            planner.reach_table(seg.leg)  # built once per leg, outside the timing
            for _ in range(repeats):
                plan = planner.plan(world, oid, prim, seg.body, leg=seg.leg)
                times.append(plan.plan_time_s)
                cpu.append(plan.plan_cpu_s)
            lengths.append(plan.length_m)
            clearances.append(plan.min_clearance_m)
        except (UnreachableError, NoPathError) as e:
            failures[name] = f"{type(e).__name__}: {e}"
    t = np.array(times) * 1e3 if times else np.array([np.nan])
    tc = np.array(cpu) * 1e3 if cpu else np.array([np.nan])
    return {
        "cases": len(cases),
        "planned": len(lengths),
        "plans_timed": len(times),
        "plan_ms": {
            "p50": round(float(np.percentile(t, 50)), 2),
            "p95": round(float(np.percentile(t, 95)), 2),
            "max": round(float(t.max()), 2),
        },
        "plan_cpu_ms": {"p50": round(float(np.percentile(tc, 50)), 2), "p95": round(float(np.percentile(tc, 95)), 2)},
        "path_length_m": {"mean": round(float(np.mean(lengths)), 3) if lengths else None},
        "min_clearance_mm": round(float(np.min(clearances)) * 1e3, 1) if clearances else None,
        "failures": failures,
    }


def bench_planning(
    scenes: Iterable[Path], layouts: int = 50, repeats: int = 5, cfg: PlanningConfig | None = None
) -> dict[str, object]:
    """Figures per planner for the scenes' pushes and for random layouts (nothing asserted)."""
    cfg = cfg or PlanningConfig()
    sc, lay = scene_cases(scenes), layout_cases(layouts)
    out: dict[str, object] = {"voxel_m": cfg.voxel_m, "margin_m": cfg.margin_m, "foot_radius_m": FOOT_RADIUS_M}
    for planner in (AStarVoxelPlanner(cfg), OmplPlanner(cfg)):
        out[planner.name] = {"scenes": _stats(planner, sc, repeats), "layouts": _stats(planner, lay, 1)}
    return out
