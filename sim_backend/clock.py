"""Lockstep sim clock: now is sim time, sleeping advances physics (hal Clock)."""

from __future__ import annotations

from sim_backend.world import SimWorld


class SimClock:
    """hal ``Clock`` over a SimWorld; ``sleep_until`` steps physics and the world's controllers."""

    def __init__(self, world: SimWorld) -> None:
        self.world = world

    def now_s(self) -> float:
        return self.world.time_s

    def sleep_until(self, t_s: float) -> None:
        if t_s > self.world.time_s:
            self.world.advance_to(t_s)
