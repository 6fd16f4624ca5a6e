"""A low-priority thread for the fake Spot's depth rendering, so it never delays the 333 Hz streams.

On the real robot the cameras are separate hardware: an image request never takes CPU from the
joint and state streams. The fake renders depth by ray casting the MuJoCo scene (tens of ms of
CPU, on as many threads as ``SimZedCamera.ray_threads``), in the same process as its gRPC
servicers. Rendering therefore runs on one dedicated thread whose OS priority is lowered
(Linux thread ``nice``); threads it spawns (the camera's ray pool) inherit that priority, and
``renice_threads`` lowers any such pool thread started elsewhere. Lowering a priority needs
no privilege. Elsewhere (no per-thread nice) the thread runs at normal priority.
"""

from __future__ import annotations

import logging
import os
import queue
import sys
import threading
from collections.abc import Callable
from concurrent.futures import Future
from typing import TypeVar

log = logging.getLogger(__name__)

T = TypeVar("T")

#: nice value of the render thread (and of the ray-casting threads it starts)
RENDER_NICE = 10
#: name prefixes of helper threads that render for the camera (sim_backend.camera's ray pool)
RENDER_POOL_PREFIXES: tuple[str, ...] = ("zed-rays",)


def lower_priority(native_id: int, nice: int) -> bool:
    """Set a thread's nice value to at least ``nice`` (Linux); False where that is not possible."""
    if sys.platform != "linux":
        return False
    try:
        if os.getpriority(os.PRIO_PROCESS, native_id) < nice:
            os.setpriority(os.PRIO_PROCESS, native_id, nice)
        return True
    except OSError as e:  # the thread ended, or a sandbox forbids it: rendering still works
        log.debug("could not renice thread %d: %s", native_id, e)
        return False


def renice_threads(prefixes: tuple[str, ...] = RENDER_POOL_PREFIXES, nice: int = RENDER_NICE) -> int:
    """Lower the priority of every live thread whose name starts with one of ``prefixes``."""
    n = 0
    for th in threading.enumerate():
        if th.name.startswith(prefixes) and th.native_id is not None:
            n += lower_priority(th.native_id, nice)
    return n


class RenderThread:
    """Runs submitted callables one at a time on a single low-priority daemon thread."""

    def __init__(self, nice: int = RENDER_NICE, name: str = "fake-spot-render") -> None:
        self.nice = nice
        self._q: queue.Queue[tuple[Callable[[], object], Future[object]] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._started = False
        self._lock = threading.Lock()
        self.reniced = False

    def call(self, fn: Callable[[], T], timeout_s: float = 10.0) -> T:
        """Run ``fn`` on the render thread and return its result (its exception is re-raised)."""
        with self._lock:
            if not self._started:
                self._thread.start()
                self._started = True
        fut: Future[object] = Future()
        self._q.put((fn, fut))
        return fut.result(timeout=timeout_s)  # type: ignore[return-value]

    def stop(self) -> None:
        if self._started:
            self._q.put(None)
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        self.reniced = lower_priority(threading.get_native_id(), self.nice)
        while (item := self._q.get()) is not None:
            fn, fut = item
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                fut.set_result(fn())
            except BaseException as e:  # handed to the caller, which re-raises it
                fut.set_exception(e)
            renice_threads(nice=self.nice)
