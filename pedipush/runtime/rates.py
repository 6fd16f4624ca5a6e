"""Rate keeper: per-task compute-time statistics against each task's period."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np


@dataclass
class TaskStats:
    """Compute times (seconds) of one task's calls; an overrun is a call longer than its period."""

    name: str
    period_s: float
    durations_s: list[float] = field(default_factory=list)
    overruns: int = 0
    late_starts: int = 0  # realtime only: started more than a period after it was due

    def record(self, duration_s: float, lateness_s: float = 0.0) -> None:
        self.durations_s.append(duration_s)
        if duration_s > self.period_s:
            self.overruns += 1
        if lateness_s > self.period_s:
            self.late_starts += 1

    def summary(self) -> dict[str, float | int]:
        d = np.asarray(self.durations_s) * 1e3
        if d.size == 0:
            return {
                "calls": 0,
                "rate_hz": 1.0 / self.period_s,
                "mean_ms": 0.0,
                "p99_ms": 0.0,
                "max_ms": 0.0,
                "overruns": 0,
                "late_starts": 0,
            }
        return {
            "calls": int(d.size),
            "rate_hz": round(1.0 / self.period_s, 3),
            "mean_ms": round(float(d.mean()), 3),
            "p99_ms": round(float(np.percentile(d, 99)), 3),
            "max_ms": round(float(d.max()), 3),
            "overruns": self.overruns,
            "late_starts": self.late_starts,
        }


class RateKeeper:
    """Collects TaskStats for every task (thread-safe registration)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._stats: dict[str, TaskStats] = {}

    def stats(self, name: str, period_s: float) -> TaskStats:
        with self._lock:
            if name not in self._stats:
                self._stats[name] = TaskStats(name, period_s)
            return self._stats[name]

    def report(self) -> dict[str, dict[str, float | int]]:
        with self._lock:
            return {name: s.summary() for name, s in self._stats.items()}
