"""Helper child processes (perception worker, recorder, sim camera): start-up and a stop that always ends."""

from __future__ import annotations

import logging
import os
import signal
import sys
from collections.abc import Callable
from multiprocessing.connection import Connection
from multiprocessing.shared_memory import SharedMemory
from typing import Any

from pedipush.logs import RepeatFilter

log = logging.getLogger(__name__)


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


def stop_child(proc: Any, ask: Callable[[], None], grace_s: float, what: str) -> None:
    """``ask()`` it to stop, then terminate, then kill: each step gets ``grace_s`` to end it."""
    if not proc.is_alive():
        return
    try:
        ask()
    except (OSError, ValueError) as e:  # the pipe or queue is already gone: the join returns at once
        log.debug("%s: stop request not delivered: %s", what, e)
    proc.join(grace_s)
    if proc.is_alive():
        log.warning("%s (pid %d) ignored stop; terminating", what, proc.pid)
        proc.terminate()
        proc.join(grace_s)
    if proc.is_alive():
        proc.kill()
        proc.join(grace_s)


def stop_with_shared_block(proc: Any, conn: Connection, shm: SharedMemory, grace_s: float, what: str) -> None:
    """Finalizer for a child fed through ``conn`` and a shared block: stop it, close both, free the block."""
    try:
        stop_child(proc, lambda: conn.send(("stop",)), grace_s, what)
    finally:
        conn.close()
        shm.close()
        try:
            shm.unlink()
        except FileNotFoundError:
            pass
