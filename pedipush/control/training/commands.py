"""Foot-command episodes for training: stand still, or lift a front leg and follow a target path."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hal.types import LEG_NAMES, FloatArray
from pedipush.control.learned import lift_cue
from pedipush.control.training.presets import CommandSettings

#: (N, 2) world xy → (N,) terrain z
Heights = Callable[[FloatArray], FloatArray]
#: piecewise-linear knots along the lift cue's smoothstep (within 1 mm of it)
LIFT_CUE_KNOTS = 8
#: Foot sphere radius (configs/robot MJCF); targets stay this far above the terrain plus a margin.
MIN_CLEARANCE_M = 0.05


@dataclass(frozen=True)
class CommandSchedule:
    """One episode's command: ``leg`` (None: stand) flagged on [t_on, t_off), target knots."""

    leg: str | None
    t_on_s: float
    t_off_s: float
    knots: tuple[tuple[float, FloatArray], ...]  # (time from t_on, world target)
    lifted_s: float = 0.0  # time from t_on at which the lift cue ends and the path starts

    def at(self, t: float) -> tuple[str | None, FloatArray | None]:
        """(commanded leg or None, world foot target or None) at episode time ``t``."""
        if self.leg is None or not (self.t_on_s <= t < self.t_off_s):
            return None, None
        return self.leg, interp_knots(self.knots, t - self.t_on_s)


def interp_knots(knots: tuple[tuple[float, FloatArray], ...], t: float) -> FloatArray:
    """Piecewise-linear target at time ``t`` (held before the first and after the last knot)."""
    if t <= knots[0][0]:
        return knots[0][1]
    for (t0, p0), (t1, p1) in itertools.pairwise(knots):
        if t <= t1:
            return np.asarray(p0 + (p1 - p0) * ((t - t0) / max(t1 - t0, 1e-9)))
    return knots[-1][1]


def _u(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(*lo_hi))


def sample_schedule(rng: np.random.Generator, feet: FloatArray, heights: Heights,
                    s: CommandSettings) -> CommandSchedule:  # fmt: skip
    """A random episode for a robot whose feet (4, 3, world) stand at ``feet``, facing +x."""
    if rng.uniform() < s.stand_fraction:
        return CommandSchedule(None, 0.0, 0.0, ((0.0, feet[0]),))
    leg = str(rng.choice(["fl", "fr"]))
    i = LEG_NAMES.index(leg)
    side = 1.0 if leg == "fl" else -1.0  # outward
    rest = feet[i]
    t_on = _u(rng, s.flag_on_s)
    # the lift cue (what the runtime gives a phase-less policy): rest foot, smoothstep up, hold
    cue = [s.lift_start_s + s.lift_time_s * k / LIFT_CUE_KNOTS for k in range(LIFT_CUE_KNOTS + 1)]
    knots = [(0.0, rest)] + [(tk, lift_cue(rest, tk, s.lift_start_s, s.lift_time_s, s.lift_height_m)) for tk in cue]
    t = max(_u(rng, s.lift_wait_s), cue[-1])
    knots.append((t, knots[-1][1]))
    lifted_s = t

    def go(p: FloatArray, speed: float) -> None:
        nonlocal t
        t += float(np.linalg.norm(p - knots[-1][1])) / speed
        knots.append((t, p))

    def hold(dt: float) -> None:
        nonlocal t
        t += dt
        knots.append((t, knots[-1][1]))

    def z_at(x: float, y: float, above: float) -> float:
        ground = float(heights(np.array([[x, y]]))[0])
        return max(ground + above, ground + MIN_CLEARANCE_M)

    if rng.uniform() < s.sweep_fraction:  # the bench's lateral sweep over the step ahead
        x = rest[0] + rng.uniform(0.25, 0.45)
        # outward (the bench's) or, a share of them, inward (a push towards the body's midline);
        # no draw at share 0: the episode stream of runs from before the option stays the same
        way = -side if s.inward_sweep_fraction > 0 and rng.uniform() < s.inward_sweep_fraction else side
        y0 = rest[1] - way * 0.08
        z = z_at(x, y0, s.push_height_m)
        z = max(z, float(heights(np.array([[x, y0 + way * 0.3]]))[0]) + s.push_height_m)
        go(np.array([x, y0, z + 0.06]), 0.25)
        go(np.array([x, y0, z]), 0.25)
        hold(0.4)
        length = _u(rng, s.sweep_length_m)
        go(np.array([x, y0 + way * length, z]), _u(rng, s.sweep_speed_m_s))
        hold(0.3)
        go(knots[-1][1] + np.array([0.0, 0.0, 0.06]), 0.15)
    else:  # random waypoints in the leg's workspace
        for _ in range(int(rng.integers(s.waypoints[0], s.waypoints[1] + 1))):
            x = rest[0] + _u(rng, s.waypoint_ahead_m)
            y = rest[1] + side * rng.uniform(-0.1, 0.3)
            go(np.array([x, y, z_at(x, y, _u(rng, s.waypoint_height_m))]), _u(rng, s.target_speed_m_s))
            hold(_u(rng, s.hold_s))
    t_off = min(t_on + t + 0.2, s.episode_s - s.stand_after_s)
    return CommandSchedule(leg, t_on, max(t_off, t_on + 0.5), tuple(knots), lifted_s)
