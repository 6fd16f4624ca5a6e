"""OmplPlanner: the same foot path contract, free flight by OMPL (RRTConnect or BIT*) in R^3.

OMPL 2.x's nanobind bindings print "nanobind: leaked …" lines at interpreter exit when OMPL
objects outlive the module teardown (module-level globals, reference cycles). The bindings do
not expose ``nanobind::set_leak_warnings``, so every OMPL object here lives only inside one
``_search`` call and is released when it returns; with that, a process that plans with OMPL
exits silently (a planning test runs one in a subprocess and checks its stderr).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from pedipush.planning.foot_path import FreePath, PlannerBase
from pedipush.planning.foot_path_collision import CollisionChecker
from pedipush.planning.legs import BodyPose, reach_margin_point
from pedipush.world.geometry import FloatArray

log = logging.getLogger(__name__)

CHECK_RESOLUTION_M = 0.005  # OMPL motion-validation step along edges


def _ompl() -> tuple[Any, Any, Any]:
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as e:  # pragma: no cover - ompl is a declared dependency
        raise RuntimeError("the OMPL planner needs the 'ompl' package (OMPL 2.x Python bindings)") from e
    return ob, og, ou


class OmplPlanner(PlannerBase):
    """Continuous-space sampling planner with the shared CollisionChecker and reach test.

    States are foot centres; a state is valid when it keeps ``margin_m`` plus half the motion
    check step from every solid (so checked edges are certified) and the leg reaches it.
    """

    name = "ompl"

    def __init__(self, cfg: Any = None) -> None:
        super().__init__(cfg)
        self.states_checked = 0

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
        ob, og, ou = _ompl()
        c = self.cfg
        ou.setLogLevel(ou.LOG_NONE)  # failures are reported by the planner's own errors
        if c.ompl_seed is not None:
            # OMPL's seed generator is process-wide; every RNG (sampler, nearest neighbours) is made
            # inside this call, so re-seeding it here makes each search a function of its inputs
            # alone, not of how many searches ran before in the process (OMPL logs that the seed
            # changed after first use; the log is off)
            ou.RNG.setSeed(int(c.ompl_seed))
        near = checker.near(lo, hi, self.near_pad_m(checker))
        need = c.margin_m + CHECK_RESOLUTION_M / 2
        counter = [0]

        def valid(state: Any) -> bool:
            x, y, z = state[0], state[1], state[2]
            counter[0] += 1
            if near.clearance_point(x, y, z) < need:
                return False
            if reach_margin_point(leg, body, (x, y, z), c) < c.min_reach_margin_rad:
                return False
            return not c.stance_on_terrain or bool(self.shin_ok(leg, body, np.array([[x, y, z]]), near)[0])

        space = ob.RealVectorStateSpace(3)
        bounds = ob.RealVectorBounds(3)
        for i in range(3):
            bounds.setLow(i, float(lo[i]))
            bounds.setHigh(i, float(hi[i]))
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        ss.setStateValidityChecker(valid)
        si = ss.getSpaceInformation()
        si.setStateValidityCheckingResolution(CHECK_RESOLUTION_M / float(space.getMaximumExtent()))
        start, goal = space.allocState(), space.allocState()
        for i in range(3):
            start[i], goal[i] = float(a[i]), float(b[i])
        ss.setStartAndGoalStates(start, goal)
        if c.ompl_algorithm == "bitstar":
            ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
            planner = og.BITstar(si)
        else:
            planner = og.RRTConnect(si)
        ss.setPlanner(planner)
        budget = int(c.ompl_max_state_checks)
        stop = ob.PlannerTerminationCondition(lambda: counter[0] >= budget)
        if c.ompl_time_limit_s is not None:
            stop = ob.plannerOrTerminationCondition(
                stop, ob.timedPlannerTerminationCondition(float(c.ompl_time_limit_s))
            )
        solved = ss.solve(stop)
        exact = bool(solved) and ss.haveExactSolutionPath()
        pts: FloatArray | None = None
        if exact:
            ss.simplifySolution()
            path = ss.getSolutionPath()
            pts = np.array([[path.getState(i)[k] for k in range(3)] for i in range(path.getStateCount())])
            pts[0], pts[-1] = a, b
        self.states_checked += counter[0]
        log.debug(
            "ompl %s: %s after %d state checks (budget %d)",
            c.ompl_algorithm,
            "solved" if exact else "failed",
            counter[0],
            budget,
        )
        ss.clear()
        return None if pts is None else FreePath(pts)
