"""Procedural staircase scenes (the evaluation distribution) in the shared/SCENES.md format.

Every scene is drawn from its own random stream, ``SeedSequence([seed, index])``, so scene ``i`` of
a set depends only on the set's seed and ``i`` (a larger ``--n`` extends a set, it does not change
it). Every scene passes :func:`pedipush.config.validate_model` with the same :class:`Scene` model
user files load into. The ranges below are the distribution documented in the README; the
shipped scenes (configs/scenes/) lie inside them.
"""

from __future__ import annotations

import inspect
import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pedipush.config import ConfigError, validate_model
from pedipush.perception.settings import PerceptionConfig
from pedipush.planning.task_plan import climb_corridor, free_gaps
from pedipush.scene import (
    ObjectKind,
    ObjectSpec,
    Scene,
    Sides,
    StaircaseSpec,
    footprints_overlap,
    object_footprint,
    placement_problem,
)

log = logging.getLogger(__name__)

#: seeds at or above this are the evaluation range (report figures there); below: development
EVAL_SEED_MIN = 1_000_000
#: scene ``i`` of a set generated with seed ``S`` gets base seed ``S + i * SCENE_SEED_STRIDE``
#: (its trials use base + k, so up to this many trials per scene never share a seed)
SCENE_SEED_STRIDE = 1000
#: x of the robot's start in odom; the first riser lies ``start_distance_m`` ahead of it
ROBOT_START_X_M = 0.3
#: smallest gap between an object and a wall or an open tread edge: objects never touch walls
#: (also after the per-trial lateral jitter) and none starts already cleared at an edge
SIDE_CLEARANCE_M = 0.08
#: smallest gap between two objects' footprints on the same tread
OBJECT_CLEARANCE_M = 0.03
#: objects pushed the same way on one tread end this far apart (the primitives' safety margin)
PRIMITIVE_CLEARANCE_M = PerceptionConfig().primitive_clearance_m
#: a scene whose widest corridor past the immovable objects is within this of the robot's
#: corridor width is ambiguous (climbing depends on centimetres) and is drawn again
CORRIDOR_AMBIGUITY_M = 0.05
#: draws of one object's placement before the object is given up
PLACEMENT_TRIES = 60
#: draws of a whole scene before generation gives up (only reachable with very narrow options)
SCENE_TRIES = 200

Range = tuple[float, float]


@dataclass(frozen=True)
class KindRanges:
    """Shape, mass and friction ranges of one object kind (uniform draws)."""

    along_m: Range  # box-like kinds: size along the stair; can: radius
    lateral_m: Range  # box-like kinds: lateral size; can: unused
    height_m: Range
    mass_kg: Range
    friction: Range


#: Object kinds (masses light → near the push limit: the sim's pushes deliver 17–25 N mean and
#: 63 N peak, REFERENCE.md; a 9 kg crate at μ 0.45 needs ≈ 40 N to slide). A rock is immovable.
KINDS: dict[ObjectKind, KindRanges] = {
    ObjectKind.BOX: KindRanges((0.16, 0.30), (0.18, 0.34), (0.14, 0.26), (0.4, 3.0), (0.3, 0.8)),
    ObjectKind.CAN: KindRanges((0.06, 0.12), (0.0, 0.0), (0.14, 0.30), (0.5, 4.0), (0.3, 0.8)),
    ObjectKind.CRATE: KindRanges((0.22, 0.32), (0.28, 0.45), (0.18, 0.30), (3.0, 9.0), (0.3, 0.6)),
    ObjectKind.FRAME: KindRanges((0.16, 0.30), (0.24, 0.42), (0.14, 0.26), (0.3, 1.2), (0.3, 0.7)),
    ObjectKind.ROCK: KindRanges((0.16, 0.28), (0.18, 0.30), (0.14, 0.22), (30.0, 60.0), (0.7, 0.9)),
}


@dataclass(frozen=True)
class Distribution:
    """The scene distribution (README: "Scene distribution")."""

    steps: tuple[int, int] = (3, 9)
    rise_m: Range = (0.14, 0.22)
    run_m: Range = (0.24, 0.34)
    width_m: Range = (0.9, 1.6)
    sides: tuple[Sides, ...] = (Sides.OPEN, Sides.WALLED, Sides.WALL_LEFT, Sides.WALL_RIGHT)
    wall_height_m: Range = (0.8, 1.1)
    top_landing_m: Range = (0.6, 1.1)
    stair_yaw_rad: float = 0.35  # ± in odom
    stair_lateral_m: float = 0.3  # ± in odom
    start_distance_m: Range = (0.8, 1.6)  # robot start → first riser, along odom x
    robot_yaw_rad: float = 0.3  # ± in odom
    objects: tuple[int, int] = (1, 3)
    treads: tuple[int, int] = (1, 3)
    kinds: tuple[ObjectKind, ...] = tuple(KINDS)
    object_yaw_rad: float = 0.25  # ± relative to the stair frame
    friction: Range = (0.3, 0.9)  # every kind's friction is clipped into this
    randomize: dict[str, Any] = field(
        default_factory=lambda: {
            "lateral_m": 0.03,
            "yaw_rad": 0.10,
            "mass_scale": [0.9, 1.1],
            "odometry_drift_m_per_m": 0.01,
            "odometry_yaw_drift_deg_per_m": 0.5,
            "walk_goal_error": [0.03, 2.0],
            "robot": {
                "mass_scale": [0.9, 1.1],
                "payload_kg": [0.0, 3.0],
                "payload_offset_m": 0.05,
                "motor_strength": [0.9, 1.1],
                "joint_damping": [0.0, 0.3],
                "joint_friction": [0.0, 0.5],
                "command_latency_s": [0.005, 0.02],
                "foot_friction": [0.6, 1.0],
            },
        }
    )


class GeneratorError(ValueError):
    """The options leave nothing to draw (e.g. an empty ``--kinds`` list)."""


def corridor_width_m() -> float:
    """Narrowest corridor the robot climbs through: the climb planner's robot width + 2 margins."""
    params = inspect.signature(climb_corridor).parameters
    return float(params["robot_width_m"].default) + 2 * float(params["min_margin_m"].default)


def widest_gap_m(stairs: StaircaseSpec, objects: Sequence[ObjectSpec]) -> float:
    """Widest lateral band of the treads that no immovable object (rock) intrudes into."""
    half = stairs.width_m / 2
    spans = sorted(
        (float(fp[:, 1].min()), float(fp[:, 1].max()))
        for fp in (object_footprint(o) for o in objects if o.kind is ObjectKind.ROCK)
    )
    best, edge = 0.0, -half
    for lo, hi in spans:
        best = max(best, lo - edge)
        edge = max(edge, hi)
    return max(best, half - edge)


def achievable_gap_m(stairs: StaircaseSpec, objects: Sequence[ObjectSpec]) -> float:
    """Widest lateral band of the treads that clearing can leave free: each movable object left
    where it is or pushed to the end of a primitive (against the wall, or at the open edge:
    primitives keep objects on the treads), objects on one tread pushed the same way side by side
    with the primitives' clearance between them. On one tread an object cannot pass another: a
    rock there stops an object pushed towards it, the primitives' clearance short of it (the
    development seeds' gen-200-0027: a frame could only reach the right wall through a rock, and a
    climb was expected that no clearing allows)."""
    half = stairs.width_m / 2
    spans = [(float(fp[:, 1].min()), float(fp[:, 1].max())) for fp in map(object_footprint, objects)]
    rocks = [(o.step, sp) for o, sp in zip(objects, spans, strict=True) if o.kind is ObjectKind.ROCK]
    movable = [(o.step, sp) for o, sp in zip(objects, spans, strict=True) if o.kind is not ObjectKind.ROCK]
    best = 0.0
    for choice in itertools.product((0, 1, -1), repeat=len(movable)):  # stay, to +y (left), to −y
        # from −y to +y on one tread: those pushed to −y, then those that stay, then those pushed to +y
        order = sorted(zip(movable, choice, strict=True), key=lambda m: (m[0][0], m[0][1][0]))
        if any(a[0][0] == b[0][0] and a[1] > b[1] for a, b in itertools.pairwise(order)):
            continue
        placed = [sp for _, sp in rocks] + [sp for (_, sp), side in zip(movable, choice, strict=True) if side == 0]
        for step in {st for st, _ in movable}:
            for side in (1, -1):
                stops = [sp for st, sp in rocks if st == step]
                # nearest the side first: each one stops at the side, a rock, or the one before it
                movers = sorted(
                    (sp for (st, sp), c in zip(movable, choice, strict=True) if st == step and c == side),
                    key=lambda sp: -side * sp[0],
                )
                for lo, hi in movers:
                    if side > 0:
                        end = min([half] + [a - PRIMITIVE_CLEARANCE_M for a, _ in stops if a >= hi - 1e-9])
                        new = (end - (hi - lo), end) if end >= hi else (lo, hi)
                    else:
                        end = max([-half] + [b + PRIMITIVE_CLEARANCE_M for _, b in stops if b <= lo + 1e-9])
                        new = (end, end + (hi - lo)) if end <= lo else (lo, hi)
                    placed.append(new)
                    stops.append(new)
        best = max([best] + [b - a for a, b in free_gaps(-half, half, placed)])
    return best


def expect_climb(stairs: StaircaseSpec, objects: Sequence[ObjectSpec]) -> bool:
    """True unless no way of clearing (:func:`achievable_gap_m`) leaves a corridor wide enough
    for the robot: immovable objects in the way, or movable ones too wide for the staircase."""
    return achievable_gap_m(stairs, objects) >= corridor_width_m()


def _u(rng: np.random.Generator, r: Range) -> float:
    return float(rng.uniform(r[0], r[1]))


def _round(x: float, nd: int = 3) -> float:
    return round(float(x), nd)


def _staircase(rng: np.random.Generator, dist: Distribution, sides: Sides) -> dict[str, Any]:
    d = _u(rng, dist.start_distance_m)
    return {
        "steps": int(rng.integers(dist.steps[0], dist.steps[1] + 1)),
        "rise_m": _round(_u(rng, dist.rise_m)),
        "run_m": _round(_u(rng, dist.run_m)),
        "width_m": _round(_u(rng, dist.width_m)),
        "sides": sides.value,
        "wall_height_m": _round(_u(rng, dist.wall_height_m), 2),
        "origin": [
            _round(ROBOT_START_X_M + d),
            _round(rng.uniform(-dist.stair_lateral_m, dist.stair_lateral_m)),
            _round(rng.uniform(-dist.stair_yaw_rad, dist.stair_yaw_rad)),
        ],
        "top_landing_m": _round(_u(rng, dist.top_landing_m), 2),
    }


def _object(rng: np.random.Generator, dist: Distribution, kind: ObjectKind, step: int) -> dict[str, Any]:
    r = KINDS[kind]
    lo, hi = max(r.friction[0], dist.friction[0]), min(r.friction[1], dist.friction[1])
    out: dict[str, Any] = {"kind": kind.value}
    if kind is ObjectKind.CAN:
        out["radius_m"] = _round(_u(rng, r.along_m))
        out["height_m"] = _round(_u(rng, r.height_m))
    else:
        out["size_m"] = [_round(_u(rng, r.along_m)), _round(_u(rng, r.lateral_m)), _round(_u(rng, r.height_m))]
    out["mass_kg"] = _round(_u(rng, r.mass_kg), 2)
    out["friction"] = _round(rng.uniform(lo, hi) if hi > lo else lo, 2)
    out["step"] = step
    out["yaw_rad"] = 0.0 if kind is ObjectKind.CAN else _round(rng.uniform(-dist.object_yaw_rad, dist.object_yaw_rad))
    out["lateral_m"] = 0.0
    out["depth_m"] = 0.0
    return out


def _place(
    rng: np.random.Generator, stairs: StaircaseSpec, raw: dict[str, Any], placed: list[ObjectSpec]
) -> ObjectSpec | None:
    """Draw lateral and depth offsets until the object fits its tread, clear of walls and objects."""
    half_w, half_run = stairs.width_m / 2, stairs.run_m / 2
    for _ in range(PLACEMENT_TRIES):
        trial = dict(raw)
        trial["lateral_m"] = _round(rng.uniform(-half_w, half_w))
        trial["depth_m"] = _round(rng.uniform(-half_run, half_run) * 0.5)
        try:
            obj = ObjectSpec.model_validate(trial)
        except ValueError:
            return None
        if placement_problem(stairs, obj) is not None:
            continue
        fp = object_footprint(obj)
        if fp[:, 1].max() > half_w - SIDE_CLEARANCE_M or fp[:, 1].min() < -half_w + SIDE_CLEARANCE_M:
            continue
        grown = _grow(fp, OBJECT_CLEARANCE_M)
        if any(p.step == obj.step and footprints_overlap(grown, object_footprint(p)) for p in placed):
            continue
        return obj
    return None


def _grow(fp: np.ndarray, by_m: float) -> np.ndarray:
    """A convex footprint pushed out from its centre by ``by_m`` along each corner's diagonal."""
    c = fp.mean(axis=0)
    d = fp - c
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return np.asarray(c + d * (1 + by_m * math.sqrt(2) / np.maximum(n, 1e-9)))


def _draw_scene(rng: np.random.Generator, dist: Distribution, name: str, seed: int) -> Scene | None:
    sides = dist.sides[int(rng.integers(len(dist.sides)))]
    stairs_raw = _staircase(rng, dist, sides)
    stairs = StaircaseSpec.model_validate(stairs_raw)
    n = int(rng.integers(dist.objects[0], dist.objects[1] + 1))
    placed: list[ObjectSpec] = []
    raws: list[dict[str, Any]] = []
    top = min(dist.treads[1], stairs.steps)
    for _ in range(n):
        kind = dist.kinds[int(rng.integers(len(dist.kinds)))]
        step = int(rng.integers(dist.treads[0], top + 1))
        obj = _place(rng, stairs, _object(rng, dist, kind, step), placed)
        if obj is None:
            continue
        placed.append(obj)
        raws.append(obj.model_dump(mode="json", exclude_none=True))
    if not placed:
        return None
    gap = widest_gap_m(stairs, placed)
    if any(o.kind is ObjectKind.ROCK for o in placed) and abs(gap - corridor_width_m()) < CORRIDOR_AMBIGUITY_M:
        return None
    robot_yaw = _round(rng.uniform(-dist.robot_yaw_rad, dist.robot_yaw_rad))
    data = {
        "name": name,
        "seed": seed,
        "staircase": stairs_raw,
        "objects": raws,
        "robot": {"start": [ROBOT_START_X_M, 0.0, robot_yaw]},
        "randomize": dist.randomize,
        "expect_climb": expect_climb(stairs, placed),
    }
    return validate_model(Scene, data, name)


def generate_scene(seed: int, index: int, dist: Distribution | None = None) -> Scene:
    """Scene ``index`` of the set generated with ``seed`` (deterministic, validated)."""
    dist = dist or Distribution()
    if not dist.kinds:
        raise GeneratorError("no object kinds to draw from")
    if not dist.sides:
        raise GeneratorError("no staircase sides to draw from")
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    name = f"gen-{seed}-{index:04d}"
    for _ in range(SCENE_TRIES):
        scene = _draw_scene(rng, dist, name, seed + index * SCENE_SEED_STRIDE)
        if scene is not None:
            return scene
    raise GeneratorError(f"no valid scene in {SCENE_TRIES} draws for seed {seed}, index {index}")


def generate_scenes(n: int, seed: int, dist: Distribution | None = None) -> list[Scene]:
    """The first ``n`` scenes of the set generated with ``seed``."""
    if n < 1:
        raise GeneratorError(f"--n must be at least 1, got {n}")
    if seed < 0:
        raise GeneratorError(f"--seed must be >= 0, got {seed}")
    return [generate_scene(seed, i, dist) for i in range(n)]


def scene_yaml(scene: Scene) -> str:
    """The scene as a SCENES.md YAML file (defaults omitted, key order of the contract)."""
    data = scene.model_dump(mode="json", exclude_none=True, exclude={"camera"})
    seed_range = "evaluation" if scene.seed >= EVAL_SEED_MIN else "development"
    header = f"# Generated by `pedipush scenes generate` ({seed_range} seed range).\n"
    return header + yaml.dump(data, Dumper=_SceneDumper, sort_keys=False, default_flow_style=False)


class _SceneDumper(yaml.SafeDumper):
    """Mappings as blocks, number lists inline (``size_m: [0.3, 0.2, 0.2]``), as the shipped scenes."""


def _inline_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flat = not any(isinstance(v, dict | list) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flat)


_SceneDumper.add_representer(list, _inline_list)


def write_scenes(scenes: Sequence[Scene], out_dir: Path) -> list[Path]:
    """Write each scene to ``out_dir/<name>.yaml``; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for s in scenes:
        p = out_dir / f"{s.name}.yaml"
        p.write_text(scene_yaml(s))
        paths.append(p)
    return paths


def parse_choices(text: str | None, enum_type: type[ObjectKind] | type[Sides], option: str) -> tuple[Any, ...]:
    """``"box,can"`` → the enum members; an unknown name is a ConfigError naming the allowed ones."""
    if text is None:
        return tuple(enum_type)
    out = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        try:
            out.append(enum_type(part))
        except ValueError:
            allowed = ", ".join(m.value for m in enum_type)
            raise ConfigError(option, part, f"unknown value; allowed: {allowed}") from None
    if not out:
        raise ConfigError(option, text, "empty list")
    return tuple(out)
