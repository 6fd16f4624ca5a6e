"""Planner selection from config (``planning.planner``: astar | ompl) and the executor's port."""

from __future__ import annotations

import math

from pedipush.planning import executor_ports as ports
from pedipush.planning.chain import chain_push
from pedipush.planning.foot_path import PlannerBase, PlanningError, PlanningWorld
from pedipush.planning.settings import PlanningConfig
from pedipush.planning.stance import body_clear_of, choose_stance, push_height_z
from pedipush.world import MovablePrimitive, WorldModel
from pedipush.world.geometry import SE2

#: a raised push must be at least this much higher than the planned one to be worth an approach (m)
MIN_RAISE_M = 0.01


def make_planner(cfg: PlanningConfig) -> PlannerBase:
    """The configured FootPathPlanner (OMPL is imported only when chosen)."""
    if cfg.planner == "ompl":
        from pedipush.planning.ompl_planner import OmplPlanner

        return OmplPlanner(cfg)
    from pedipush.planning.voxel_planner import AStarVoxelPlanner

    return AStarVoxelPlanner(cfg)


class ExecutorSegmentPlanner:
    """The Task Plan Executor's ``SegmentPlanner`` port on top of the foot path planners.

    Per segment: choose the leg and the stance (alignment pose) that reach the most of the push
    from ``pushed_m``, then plan approach / push / return from that stance. Planning failures
    (unreachable, no collision-free path) become the executor's ``PlanningError`` with the reason.
    """

    def __init__(
        self, cfg: PlanningConfig, planner: PlannerBase | None = None, approach_line_m: float | None = None
    ) -> None:
        self.cfg = cfg
        #: where the executor's stance changes move sideways (in front of the first riser): the
        #: walk into a stance is checked from there
        self.approach_line_m = approach_line_m
        self.planner = planner or make_planner(cfg)
        self._raised: dict[tuple[float, float], PlannerBase] = {}  # the planner per raised push height

    def _raised_planner(self, primitive: MovablePrimitive, push_raise_m: float) -> tuple[PlanningConfig, PlannerBase]:
        """The config and planner that push ``push_raise_m`` higher (the planner of the same kind);
        ``math.inf``: at the object's top edge (``top_push_below_m`` below it)."""
        if push_raise_m <= 0:
            return self.cfg, self.planner
        if math.isinf(push_raise_m):
            update = {"push_height_m": float(primitive.path[0].size[2]), "push_height_cap_share": 1.0}
        else:
            update = {"push_height_m": self.cfg.push_height_m + push_raise_m}
        cfg = self.cfg.model_copy(update=update)
        low, high = push_height_z(primitive, self.cfg), push_height_z(primitive, cfg)
        if high - low < MIN_RAISE_M:
            raise ports.PlanningError(
                f"the push cannot go higher: {low - primitive.path[0].bottom_z:.2f} m above the tread is "
                f"already {cfg.push_height_cap_share:.1f} of the object's height"
            )
        key = (round(cfg.push_height_m, 3), cfg.push_height_cap_share)
        if key not in self._raised:
            self._raised[key] = type(self.planner)(cfg)
        return cfg, self._raised[key]

    def plan_segment(
        self,
        world: WorldModel,
        object_id: int,
        primitive: MovablePrimitive,
        pushed_m: float,
        target_m: float,
        carried: tuple[int, ...] = (),
        push_raise_m: float = 0.0,
    ) -> ports.SegmentPlan:
        cfg, planner = self._raised_planner(primitive, push_raise_m)
        pw = PlanningWorld.from_world_model(world)
        if carried:  # they move ahead of the pushed object: the foot never meets them where they are
            pw = PlanningWorld(pw.staircase, {i: b for i, b in pw.boxes.items() if i not in carried}, pw.ground_z)
        try:
            obstacles = [o.box for o in world.objects()]  # the body must not touch any (the target included)
            seg = choose_stance(
                primitive,
                pw.staircase,
                cfg,
                pushed_m,
                foothold_free=pw.foothold_free(cfg),
                d_max_m=target_m,
                body_free=body_clear_of(obstacles, pw.staircase, pw.ground_z, self.approach_line_m),
            )
            plan = planner.plan(pw, object_id, primitive, seg.body, leg=seg.leg, d0_m=pushed_m, d_max_m=target_m)
        except (PlanningError, ValueError) as e:
            raise ports.PlanningError(f"{planner.name}: {e}") from e
        b = plan.body
        return ports.SegmentPlan(
            leg=plan.leg,
            body_pose=SE2(b.x, b.y, b.yaw),
            push_from_m=plan.segment.d0_m,
            push_to_m=plan.segment.d1_m,
            approach=ports.FootTrajectory(plan.approach.times_s, plan.approach.positions),
            push=ports.FootTrajectory(plan.push.times_s, plan.push.positions),
            retreat=ports.FootTrajectory(plan.retreat.times_s, plan.retreat.positions),
            notes=(
                f"{plan.planner} {plan.plan_time_s * 1e3:.0f} ms, clearance "
                f"{plan.min_clearance_m * 1e3:.0f} mm, reach margin {plan.reach_margin_rad:.2f} rad",
            ),
        )

    def chain_push(self, world: WorldModel, object_id: int) -> ports.ChainPush | None:
        return chain_push(world, object_id)
