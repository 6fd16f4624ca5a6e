"""Logging helpers: fold repeated messages, and set up a spawned child process like its parent."""

from __future__ import annotations

import logging
import os
import signal
import sys
import time
from collections.abc import Callable


class RepeatFilter(logging.Filter):
    """Pass a message once per ``window_s``; later copies are counted and reported with the next one.

    A runtime loop that warns every frame (e.g. "no staircase in this frame" while the stairs
    are out of view) would otherwise fill the terminal; the first occurrence still shows at once.
    """

    def __init__(self, window_s: float = 10.0, clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__()
        self.window_s, self._clock = window_s, clock
        self._seen: dict[tuple[str, int, str], tuple[float, int]] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        key = (record.name, record.levelno, record.getMessage())
        now = self._clock()
        last = self._seen.get(key)
        if last is not None and now - last[0] < self.window_s:
            self._seen[key] = (last[0], last[1] + 1)
            return False
        if last is not None and last[1]:
            record.msg = f"{record.getMessage()} (and {last[1]} more like it in {now - last[0]:.0f} s)"
            record.args = None
        if len(self._seen) > 1000:  # bounded: messages with changing numbers never repeat exactly
            self._seen.clear()
        self._seen[key] = (now, 0)
        return True


def child_process_init(name: str, nice: int, log_level: int) -> None:
    """First lines of a spawned helper process: Ctrl-C is the parent's, lower priority, log to stderr.

    A spawned child starts with unconfigured logging (Python's bare last-resort handler); this
    gives it the parent's level, a prefix naming the process, and the repeat filter.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    if nice:
        os.nice(nice)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"%(levelname)-7s [{name} %(process)d] %(name)s: %(message)s"))
    handler.addFilter(RepeatFilter())
    logging.basicConfig(level=log_level, handlers=[handler], force=True)
