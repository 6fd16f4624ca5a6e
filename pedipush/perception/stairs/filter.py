"""Fusion of per-frame staircase measurements: a Kalman filter over the step parameters."""

from __future__ import annotations

import logging
import math

import numpy as np
from filterpy.kalman import predict, update

from pedipush.perception.settings import PerceptionConfig
from pedipush.perception.stairs.measurement import StairMeasurement
from pedipush.world.geometry import wrap_angle
from pedipush.world.staircase import Staircase, StepEstimate

log = logging.getLogger(__name__)

# state: origin x, y, z (odom, on the centre line), yaw, rise, run, width
OX, OY, OZ, YAW, RISE, RUN, WIDTH = range(7)
DEFAULT_RUN_M, DEFAULT_WIDTH_M = 0.30, 1.0
#: run and width are reported once their variance is below this (σ under 10 cm, m²)
KNOWN_VARIANCE_M2 = 0.01
#: a measurement's 1σ where the frame gave none (m, rad): origin, yaw, rise, run, width; the
#: origin's height always; a frame that saw one side only places its origin this many times worse
MEASUREMENT_SIGMA = {"origin": 0.02, "yaw": 0.02, "rise": 0.01, "run": 0.02, "width": 0.03}
ORIGIN_Z_SIGMA_M = 0.005
ONE_SIDE_ORIGIN_FACTOR = 3.0
#: random walk per frame (variance, SI units²): absorbs odometry drift
PROCESS_VARIANCE = 1e-6
#: wall log-odds votes: a sighting counts WALL_SIGHTING_VOTES misses (a wall seen is seldom a
#: mistake, one missed often is), clipped to WALL_VOTES_RANGE so a side can change its mind
WALL_SIGHTING_VOTES = 4
WALL_VOTES_RANGE = (-8, 12)
#: a wall sighted this many times is a landmark of the staircase: a frame that does not find it
#: votes against it only when it contradicts it, its tread edge measured more than
#: WALL_CONTRADICT_M past the wall's fused plane (the tread runs on where the wall should stand).
#: Close by, edge-on or with its upper part out of view a wall often goes unfound for many frames
#: in a row; forgotten, its points join the objects beside it.
WALL_LANDMARK_SIGHTINGS = 5
WALL_CONTRADICT_M = 0.05


class StaircaseEstimator:
    """Fuses consecutive :class:`StairMeasurement` s into one :class:`Staircase`.

    A static-state Kalman filter (filterpy's ``predict``/``update``; identity dynamics with a
    small random walk that absorbs odometry drift) over (origin, yaw, rise, run, width); each
    frame observes the subset it measured with its own σ, so the estimate tightens as more
    steps come into view. Per-step heights/extents are running means, walls are log-odds
    votes from frames in which that side was in view.
    """

    def __init__(self, cfg: PerceptionConfig, staircase_id: int = 1) -> None:
        self.cfg, self.id = cfg, staircase_id
        self.x: np.ndarray | None = None
        self.P = np.eye(7)
        self.frames = 0
        self._steps: dict[int, list[float]] = {}  # index → [n_h, h, n_lo, lo, n_hi, hi, xl, xh]
        self._walls = [0, 0]  # left, right log-odds votes
        self._wall_y = [[0, 0.0], [0, 0.0]]  # left, right: [n, running mean of the wall plane's y]
        self._steps_seen = 0
        self._top: int | None = None
        self._ground_z: float | None = None
        self._last: StairMeasurement | None = None

    def reset(self) -> None:
        self.__init__(self.cfg, self.id)  # type: ignore[misc]

    @property
    def ground_z(self) -> float | None:
        return self._ground_z

    def prior(self) -> StairMeasurement | None:
        """The current estimate as a measurement (seeds the next frame's detection)."""
        if self.x is None or self._last is None:
            return None
        x = self.x
        return StairMeasurement(
            origin=x[:3].copy(),
            yaw=float(x[YAW]),
            rise_m=float(x[RISE]),
            run_m=float(x[RUN]) if self.P[RUN, RUN] < KNOWN_VARIANCE_M2 else math.nan,
            width_m=float(x[WIDTH]) if self.P[WIDTH, WIDTH] < KNOWN_VARIANCE_M2 else math.nan,
            ground_z=float(x[OZ]),
            steps_seen=self._steps_seen,
        )

    def update(self, m: StairMeasurement) -> Staircase:
        z = np.array([*m.origin, m.yaw, m.rise_m, m.run_m, m.width_m])
        sig = m.sigma
        dflt = MEASUREMENT_SIGMA
        s_org = sig.get("origin", dflt["origin"]) * (1.0 if not math.isnan(m.width_m) else ONE_SIDE_ORIGIN_FACTOR)
        r = (
            np.array(
                [
                    s_org,
                    s_org,
                    ORIGIN_Z_SIGMA_M,
                    sig.get("yaw", dflt["yaw"]),
                    sig.get("rise", dflt["rise"]),
                    sig.get("run", dflt["run"]),
                    sig.get("width", dflt["width"]),
                ]
            )
            ** 2
        )
        if self.x is not None:
            d = float(np.hypot(*(m.origin[:2] - self.x[:2])))
            dyaw = abs(wrap_angle(m.yaw - self.x[YAW]))
            if d > self.cfg.fuse_reset_distance_m or dyaw > self.cfg.fuse_reset_yaw_rad:
                log.warning("staircase jumped %.2f m / %.1f°: estimate restarted", d, math.degrees(dyaw))
                self.reset()
        if self.x is None:
            self.x = np.nan_to_num(z, nan=0.0)
            self.x[RUN] = m.run_m if not math.isnan(m.run_m) else DEFAULT_RUN_M
            self.x[WIDTH] = m.width_m if not math.isnan(m.width_m) else DEFAULT_WIDTH_M
            self.P = np.diag(np.where(np.isnan(z), 1.0, r))
        else:
            self.x, self.P = predict(self.x, self.P, F=np.eye(7), Q=np.eye(7) * PROCESS_VARIANCE)
            z[YAW] = self.x[YAW] + wrap_angle(z[YAW] - self.x[YAW])
            ok = ~np.isnan(z)
            H = np.eye(7)[ok]
            self.x, self.P = update(self.x, self.P, z[ok], np.diag(r[ok]), H)
            self.x[YAW] = wrap_angle(float(self.x[YAW]))
        self.frames += 1
        # this frame's lateral values are relative to its own centre line: move them onto the
        # estimate's (a frame that sees one side only places the centre from the prior width)
        lat = np.array([-math.sin(self.x[YAW]), math.cos(self.x[YAW])])
        shift = float(np.dot(m.origin[:2] - self.x[:2], lat))
        self._ground_z = m.ground_z
        self._steps_seen = max(self._steps_seen, m.steps_seen)
        if m.top_step is not None:
            self._top = m.top_step
        for side, obs in ((0, m.left), (1, m.right)):
            if obs.in_view and obs.wall is not None:
                # a wall seen is seldom a mistake, a wall missed often is (seen edge-on or close
                # by, at the image's border, hidden behind an object)
                vote = WALL_SIGHTING_VOTES if obs.wall else self._miss_vote(side, obs.edge_y_m + shift)
                self._walls[side] = int(np.clip(self._walls[side] + vote, *WALL_VOTES_RANGE))
                if obs.wall and not math.isnan(obs.edge_y_m):
                    wy = self._wall_y[side]
                    wy[0] += 1
                    wy[1] += (obs.edge_y_m + shift - wy[1]) / wy[0]
        for i, (h, lo, hi, xl, xh) in m.steps.items():
            s = self._steps.setdefault(i, [0, 0.0, 0, 0.0, 0, 0.0, math.nan, math.nan])
            s[0] += 1
            s[1] += (h - s[1]) / s[0]
            if not math.isnan(lo):
                s[2] += 1
                s[3] += (lo + shift - s[3]) / s[2]
            if not math.isnan(hi):
                s[4] += 1
                s[5] += (hi + shift - s[5]) / s[4]
            if not math.isnan(xl):
                s[6] = xl if math.isnan(s[6]) else min(s[6], xl)
                s[7] = xh if math.isnan(s[7]) else max(s[7], xh)
        self._last = m
        st = self.staircase()
        assert st is not None
        return st

    def _miss_vote(self, side: int, edge_y_m: float) -> int:
        """The vote of a frame that had ``side`` in view and found no wall there (``edge_y_m``: its
        tread edge on the estimate's centre line): -1, or for a landmark wall (sighted
        WALL_LANDMARK_SIGHTINGS times) -1 only when the edge lies past the wall's plane."""
        n, wall_y = self._wall_y[side]
        if n < WALL_LANDMARK_SIGHTINGS or self._walls[side] <= 0:
            return -1
        beyond = (edge_y_m - wall_y) * (1.0 if side == 0 else -1.0)
        return -1 if beyond > WALL_CONTRADICT_M else 0  # NaN (no edge measured): no vote

    def staircase(self) -> Staircase | None:
        if self.x is None:
            return None
        x = self.x
        w = float(x[WIDTH])
        steps = []
        # a wall is one plane beside every tread: a step whose edge was measured short of it (an
        # object at the wall hid the tread's end) still reaches it
        wall_hi = self._wall_y[0][1] if self._walls[0] > 0 and self._wall_y[0][0] else None
        wall_lo = self._wall_y[1][1] if self._walls[1] > 0 and self._wall_y[1][0] else None
        for i in sorted(self._steps):
            s = self._steps[i]
            lo = wall_lo if wall_lo is not None else (s[3] if s[2] else -w / 2)
            hi = wall_hi if wall_hi is not None else (s[5] if s[4] else w / 2)
            steps.append(
                StepEstimate(
                    index=i,
                    height_m=float(x[OZ] + i * x[RISE]),
                    y_min_m=float(lo),
                    y_max_m=float(hi),
                    x_min_m=float(s[6]),
                    x_max_m=float(s[7]),
                )
            )
        return Staircase(
            id=self.id,
            origin=x[:3].copy(),
            yaw=float(x[YAW]),
            rise_m=float(x[RISE]),
            run_m=float(x[RUN]),
            width_m=w,
            steps_seen=self._steps_seen,
            wall_left=self._walls[0] > 0,
            wall_right=self._walls[1] > 0,
            steps=tuple(steps),
            total_steps=self._top,
        )
