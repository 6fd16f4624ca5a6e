"""Planner selection from config (``planning.planner``: astar | ompl) and the executor's port."""

from __future__ import annotations

from pedipush.planning import executor_ports as ports
from pedipush.planning.chain import chain_push
from pedipush.planning.foot_path import PlannerBase, PlanningError, PlanningWorld
from pedipush.planning.settings import PlanningConfig
from pedipush.planning.stance import body_clear_of, choose_stance
from pedipush.world import MovablePrimitive, WorldModel
from pedipush.world.geometry import SE2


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

    def __init__(self, cfg: PlanningConfig, planner: PlannerBase | None = None) -> None:
        self.cfg = cfg
        self.planner = planner or make_planner(cfg)

    def plan_segment(
        self,
        world: WorldModel,
        object_id: int,
        primitive: MovablePrimitive,
        pushed_m: float,
        target_m: float,
        carried: tuple[int, ...] = (),
    ) -> ports.SegmentPlan:
        pw = PlanningWorld.from_world_model(world)
        if carried:  # they move ahead of the pushed object: the foot never meets them where they are
            pw = PlanningWorld(pw.staircase, {i: b for i, b in pw.boxes.items() if i not in carried}, pw.ground_z)
        try:
            obstacles = [o.box for o in world.objects()]  # the body must not touch any (the target included)
            seg = choose_stance(
                primitive,
                pw.staircase,
                self.cfg,
                pushed_m,
                foothold_free=pw.foothold_free(self.cfg),
                d_max_m=target_m,
                body_free=body_clear_of(obstacles, pw.staircase),
            )
            plan = self.planner.plan(pw, object_id, primitive, seg.body, leg=seg.leg, d0_m=pushed_m, d_max_m=target_m)
        except (PlanningError, ValueError) as e:
            raise ports.PlanningError(f"{self.planner.name}: {e}") from e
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
