"""AStarVoxelPlanner: free-flight foot paths by A* on a 3D voxel grid of the world model."""

from __future__ import annotations

import logging

import numpy as np

from pedipush.planning.foot_path import FreePath, PlannerBase
from pedipush.planning.foot_path_collision import CollisionChecker
from pedipush.planning.legs import BodyPose
from pedipush.planning.voxel_astar import astar, build_grid, snap
from pedipush.world.geometry import FloatArray

log = logging.getLogger(__name__)

MAX_FINE_VOXELS = 150_000  # the half-voxel retry (narrow passages) only on small regions


class AStarVoxelPlanner(PlannerBase):
    """The method's planner: A* over voxels (default 2 cm) inflated by foot radius + margin.

    Voxels outside the leg's reachable workspace are blocked too, so the search only returns
    paths the leg can follow; the continuous endpoints are linked to the nearest free voxels
    by checked straight segments. The grid's inflation is conservative by half a voxel
    diagonal, so when a narrow passage closes on the configured grid the search is retried on
    the grid shifted by half a voxel, then once on a grid of half the voxel size.
    """

    name = "astar"

    def _search(
        self,
        a: FloatArray,
        b: FloatArray,
        checker: CollisionChecker,
        leg: str,
        body: BodyPose,
        lo: FloatArray,
        hi: FloatArray,
    ) -> FreePath | None:
        c = self.cfg
        v = c.voxel_m
        for voxel, shift in ((v, 0.0), (v, v / 2), (v / 2, 0.0)):
            if voxel < v and np.prod((hi - lo) / voxel) > MAX_FINE_VOXELS:
                break
            found = self._on_grid(a, b, checker, leg, body, lo - shift, hi, voxel)
            if found is not None:
                return found
            log.debug("astar: no path on the %.3f m grid shifted by %.3f m", voxel, shift)
        return None

    def _on_grid(
        self,
        a: FloatArray,
        b: FloatArray,
        checker: CollisionChecker,
        leg: str,
        body: BodyPose,
        lo: FloatArray,
        hi: FloatArray,
        voxel: float,
    ) -> FreePath | None:
        c = self.cfg
        table = self.reach_table(leg)

        def reach(pts: FloatArray) -> np.ndarray:
            ok = np.asarray(table.ok(body, pts))
            if c.stance_on_terrain and ok.any():
                ok[ok] = self.shin_ok(leg, body, pts[ok], checker)
            return ok

        grid = build_grid(checker, lo, hi, voxel, c.margin_m, reach=reach)
        s = snap(grid, a, checker, c.margin_m, 2) or snap(grid, a, checker, c.margin_m)
        g = snap(grid, b, checker, c.margin_m, 2) or snap(grid, b, checker, c.margin_m)
        if s is None or g is None:
            log.debug("astar: %s has no free voxel within reach", "start" if s is None else "goal")
            return None
        res = astar(grid, s, g, c.astar_weight, c.max_expansions)
        if res is None:
            return None
        cells = grid.center(np.array(res.path))
        return FreePath(np.vstack([a, cells, b]), res.expansions)
