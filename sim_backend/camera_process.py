"""The simulated ZED's ray casting in a child process (realtime sim): the run's process keeps its CPU and GIL."""

from __future__ import annotations

import logging
import multiprocessing as mp
import threading
import weakref
from multiprocessing.connection import Connection
from multiprocessing.shared_memory import SharedMemory
from typing import Any

import mujoco
import numpy as np

from hal.errors import BackendError
from hal.types import FloatArray, PointCloudFrame
from pedipush.runtime.child import child_process_init, stop_with_shared_block
from pedipush.scene import CameraSpec

log = logging.getLogger(__name__)

STOP_GRACE_S = 3.0


class CameraProcessError(BackendError):
    """The camera render process died, hung or never started."""


class CameraRenderProcess:
    """Renders frames of a :class:`~sim_backend.camera.SimZedCamera` from a copy of the sim state.

    The child holds its own copy of the MjModel and a SimZedCamera with the same settings (its
    noise stream seeded from ``seed``); ``render`` sends it the state (qpos, mocap poses, stamp,
    odometry) and waits for the points, which come back through shared memory. The caller's
    thread sleeps in the pipe meanwhile (no GIL held), and the casting uses no CPU time of this
    process. ``close`` (idempotent; a finalizer too) stops the child.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, spec: CameraSpec, rate_hz: float,
                 camera_kw: dict[str, Any], seed: int, *, start_method: str = "spawn", nice: int = 5,
                 timeout_s: float = 5.0, start_timeout_s: float = 120.0) -> None:
        w, h = spec.resolution
        self.capacity, self.timeout_s = w * h, timeout_s
        ctx: Any = mp.get_context(start_method)
        self._shm = SharedMemory(create=True, size=self.capacity * 3 * 4)
        parent, child = ctx.Pipe(duplex=True)
        state = (data.qpos.copy(), data.mocap_pos.copy(), data.mocap_quat.copy())
        self._proc: Any = ctx.Process(target=render_main, name="sim-camera", daemon=True,
                                      args=(child, self._shm.name, model, state, spec, rate_hz, camera_kw, seed,
                                            nice, logging.getLogger().getEffectiveLevel()))
        self._proc.start()
        child.close()
        self._conn: Connection = parent
        self._lock = threading.Lock()  # one frame at a time
        self._finalizer = weakref.finalize(self, _shutdown, self._proc, parent, self._shm)
        if not parent.poll(start_timeout_s) or self._recv("starting")[0] != "ready":
            self.close()
            raise CameraProcessError(f"sim camera process not ready after {start_timeout_s:.0f} s")
        log.info("sim camera renders in a child process (pid %d, nice %d)", self._proc.pid, nice)

    @property
    def pid(self) -> int:
        return int(self._proc.pid)

    @property
    def alive(self) -> bool:
        return bool(self._proc.is_alive())

    def render(self, qpos: FloatArray, mocap_pos: FloatArray, mocap_quat: FloatArray, stamp_s: float,
               odom_T_world: FloatArray) -> PointCloudFrame:
        with self._lock:
            if not self._finalizer.alive:
                raise CameraProcessError("sim camera process is closed")
            try:
                self._conn.send(("render", qpos, mocap_pos, mocap_quat, stamp_s, odom_T_world))
            except OSError as e:
                raise CameraProcessError(f"sim camera process gone ({e})") from e
            if not self._conn.poll(self.timeout_s):
                raise CameraProcessError(f"sim camera process has not rendered t={stamp_s:.2f} in "
                                         f"{self.timeout_s:.0f} s (alive: {self.alive})")
            msg = self._recv(f"rendering t={stamp_s:.2f}")
            if msg[0] != "frame":
                raise CameraProcessError(f"sim camera process failed: {msg[-1]}")
            n, pose = msg[1], msg[2]
            pts = np.ndarray((n, 3), np.float32, self._shm.buf).astype(np.float64)
        return PointCloudFrame(stamp_s=stamp_s, points=pts, sensor_pose=pose)

    def close(self) -> None:
        self._finalizer()

    def _recv(self, when: str) -> tuple[Any, ...]:
        try:
            msg: tuple[Any, ...] = self._conn.recv()
        except (EOFError, OSError) as e:
            self._proc.join(0.5)
            raise CameraProcessError(f"sim camera process exited (code {self._proc.exitcode}) {when}") from e
        return msg


def _shutdown(proc: Any, conn: Connection, shm: SharedMemory) -> None:
    stop_with_shared_block(proc, conn, shm, STOP_GRACE_S, "sim camera process")


class _StateWorld:
    """The minimum of SimWorld a SimZedCamera needs, over the child's own MjData (no controllers)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model, self.data = model, mujoco.MjData(model)
        self.lock = threading.RLock()

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def set_state(self, qpos: FloatArray, mocap_pos: FloatArray, mocap_quat: FloatArray, t_s: float) -> None:
        self.data.qpos[:] = qpos
        self.data.mocap_pos[:] = mocap_pos
        self.data.mocap_quat[:] = mocap_quat
        self.data.time = t_s
        mujoco.mj_kinematics(self.model, self.data)


def render_main(conn: Connection, shm_name: str, model: mujoco.MjModel, state: tuple[FloatArray, ...],
                spec: CameraSpec, rate_hz: float, camera_kw: dict[str, Any], seed: int, nice: int,
                log_level: int = logging.WARNING) -> None:
    """The child: a SimZedCamera over its own MjData; one frame per request until told to stop."""
    from sim_backend.camera import SimZedCamera

    child_process_init("sim camera", nice, log_level)
    shm = SharedMemory(name=shm_name)
    try:
        world = _StateWorld(model)
        qpos0, mocap_pos0, mocap_quat0 = state
        world.set_state(qpos0, mocap_pos0, mocap_quat0, 0.0)
        cam = SimZedCamera(world, spec, None, np.random.default_rng(seed), rate_hz, **camera_kw)
        buf = np.ndarray((spec.resolution[0] * spec.resolution[1], 3), np.float32, shm.buf)
        conn.send(("ready",))
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                return
            if msg[0] == "stop":
                return
            _, qpos, mocap_pos, mocap_quat, stamp, o_t_w = msg
            try:
                world.set_state(qpos, mocap_pos, mocap_quat, stamp)
                frame = cam.capture(world.data, stamp, o_t_w)
                n = len(frame)
                buf[:n] = frame.points
                reply: tuple[Any, ...] = ("frame", n, frame.sensor_pose)
            except (ValueError, IndexError, mujoco.FatalError) as e:
                reply = ("error", f"{type(e).__name__}: {e}")
            conn.send(reply)
    finally:
        shm.close()
