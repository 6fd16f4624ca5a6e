"""Wall clock for hardware; the sim provides its own lockstep clock."""

from __future__ import annotations

import time


class WallClock:
    """Monotonic wall time in seconds."""

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now_s(self) -> float:
        return time.monotonic() - self._t0

    def sleep_until(self, t_s: float) -> None:
        dt = t_s - self.now_s()
        if dt > 0:
            time.sleep(dt)
