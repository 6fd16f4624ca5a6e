"""Simulated ZED 2i: ray-cast depth (mj_multiRay, no GL) with stereo noise, holes, flying pixels."""

from __future__ import annotations

import functools
import logging
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from hal.errors import NotConnectedError
from hal.lifecycle import ContextLifecycle
from hal.types import FloatArray, PointCloudFrame
from pedipush.scene import CameraSpec
from sim_backend import names

log = logging.getLogger(__name__)

ZED_BASELINE_M = 0.12
MIN_RANGE_M = 0.3
MAX_RANGE_M = 20.0


class _OdomSource(Protocol):
    def odom_T_world(self) -> FloatArray: ...


def focal_px(spec: CameraSpec) -> float:
    """Pinhole focal length (px) from the horizontal field of view."""
    return (spec.resolution[0] / 2) / math.tan(math.radians(spec.hfov_deg) / 2)


def depth_sigma_m(spec: CameraSpec, depth_m: npt.ArrayLike, baseline_m: float = ZED_BASELINE_M) -> FloatArray:
    """Expected stereo depth noise σz = z²·σd / (f·b) for depths ``depth_m``."""
    z = np.asarray(depth_m, dtype=np.float64)
    return z * z * spec.disparity_noise_px / (focal_px(spec) * baseline_m)


class SimZedCamera(ContextLifecycle):
    """``DepthCamera`` over a MuJoCo world.

    One ray per pixel from the ``zed_camera`` site (x forward, y left, z up) through a pinhole
    image; every geom is hit, the robot's own body and legs included. The true depth z (along
    the optical axis) becomes a disparity f·b/z, Gaussian noise of ``disparity_noise_px`` is
    added in disparity space (so σz ≈ z²σd/(f·b)), and the point is re-projected along its
    ray. Pixels outside 0.3–20 m or without a hit are holes; ``dropout`` of the rest is lost at
    random; at depth edges a pixel becomes a "flying pixel" between foreground and background
    with probability ``flying_prob``. Points are returned in odom *as the robot believes it*
    (``robot.odom_T_world()``; identity without a robot), stamped with sim time.

    Frames are rendered at ``rate_hz`` by a world controller while someone reads them (a
    ``read_latest`` call within the last ``idle_after_s``), or always with ``always_on``; an
    idle camera renders on demand at the next ``read_latest``. So nobody asking costs nothing.

    With ``on_demand`` (the realtime sim) no world controller is registered: the physics
    thread must not spend 30–80 ms per frame. ``read_latest`` renders in the *caller's*
    thread when the latest frame is older than a camera period: under the world's lock it
    copies the state (qpos, mocap poses, sim time, odometry), then runs ``mj_kinematics`` on
    a private MjData and casts the rays from it with the lock released, so physics keeps
    stepping during the frame. The frame is stamped with the sim time of that copy.
    With ``render_process`` (realtime sim; needs ``on_demand``) the casting and the noise run
    in a child process (:class:`~sim_backend.camera_process.CameraRenderProcess`) on its own
    copy of the model: the caller sleeps in a pipe meanwhile, so the run's process keeps its
    CPU and GIL for the robot (``last_geomid``/``last_valid`` are then not updated here).
    """

    def __init__(self, world: Any, camera_spec: CameraSpec, robot: _OdomSource | None = None,
                 rng: np.random.Generator | None = None, rate_hz: float = 10.0, *,
                 dropout: float = 0.02, flying_prob: float = 0.5, always_on: bool = False,
                 idle_after_s: float = 1.0, baseline_m: float = ZED_BASELINE_M,
                 ray_threads: int | None = None, on_demand: bool = False,
                 render_process: dict[str, Any] | None = None) -> None:
        self.world, self.spec, self.robot = world, camera_spec, robot
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.rate_hz, self.dropout, self.flying_prob = rate_hz, dropout, flying_prob
        self.always_on, self.idle_after_s, self.baseline_m = always_on, idle_after_s, baseline_m
        self.ray_threads = ray_threads if ray_threads is not None else min(2, os.cpu_count() or 1)
        self.model: mujoco.MjModel = world.model
        self.data: mujoco.MjData = world.data
        self.on_demand = on_demand
        #: private MjData for on-demand frames (its kinematics are recomputed per frame)
        self._render_data: mujoco.MjData | None = mujoco.MjData(self.model) if on_demand else None
        self._render_lock = threading.Lock()  # one frame at a time (shared ray buffers, rng)
        self._site = self.model.site(names.CAMERA_SITE).id
        w, h = camera_spec.resolution
        self.width, self.height, self.f = w, h, focal_px(camera_spec)
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        d = np.column_stack([np.ones(w * h), -(u.ravel() - (w - 1) / 2) / self.f,
                             -(v.ravel() - (h - 1) / 2) / self.f])
        self._dirs = d / np.linalg.norm(d, axis=1, keepdims=True)  # unit rays, camera frame
        self._cos = self._dirs[:, 0]  # depth along the optical axis = distance · cos
        self._geomid = np.empty(w * h, dtype=np.int32)
        self._dist = np.empty(w * h, dtype=np.float64)
        self._cast = np.ones(w * h, dtype=bool)  # rays that are cast each frame (see _mask_self)
        #: Per pixel of the last frame: hit geom id (−1 none) and whether it became a point.
        self.last_geomid = np.full(w * h, -1, dtype=np.int32)
        self.last_valid = np.zeros(w * h, dtype=bool)
        self.frames_rendered = 0
        self.connected = False
        self._latest: PointCloudFrame | None = None
        self._last_request_s = -math.inf
        self._mask_self()
        if hasattr(world, "add_controller") and not on_demand:
            world.add_controller(self._tick, rate_hz)
        self._renderer: Any = None
        if render_process is not None:
            if not on_demand:
                raise ValueError("render_process needs on_demand (the realtime sim)")
            from sim_backend.camera_process import CameraRenderProcess

            kw = {"dropout": dropout, "flying_prob": flying_prob, "baseline_m": baseline_m,
                  "ray_threads": self.ray_threads}
            with world.lock:
                self._renderer = CameraRenderProcess(self.model, self.data, camera_spec, rate_hz, kw,
                                                     int(self.rng.integers(2**63)), **render_process)

    # ------------------------------------------------------------------ lifecycle
    def connect(self) -> None:
        self.connected = True

    def disconnect(self) -> None:
        self.connected = False

    def close_renderer(self) -> None:
        """Stop the render process, if any (idempotent; the backend's closers call it)."""
        if self._renderer is not None:
            self._renderer.close()

    # ------------------------------------------------------------------ DepthCamera
    def read_latest(self, max_age_s: float) -> PointCloudFrame | None:
        if not self.connected:
            raise NotConnectedError("simulated ZED camera is not connected")
        now = self._now()
        if self.on_demand:
            latest = self._latest
            if latest is None or now - latest.stamp_s >= 1.0 / self.rate_hz - 1e-9:
                latest = self.capture_snapshot()
            self._last_request_s = now
            return latest if self._now() - latest.stamp_s <= max_age_s + 1e-9 else None
        idle = now - self._last_request_s > self.idle_after_s and not self.always_on
        self._last_request_s = now
        if self._latest is None or idle:
            self._latest = self.capture()
        if now - self._latest.stamp_s > max_age_s + 1e-9:
            return None
        return self._latest

    def _tick(self, t_s: float) -> None:
        if self.connected and (self.always_on or t_s - self._last_request_s <= self.idle_after_s):
            self._latest = self.capture()

    def _now(self) -> float:
        return float(getattr(self.world, "time_s", self.data.time))

    # ------------------------------------------------------------------ rendering
    def world_T_camera(self, data: mujoco.MjData | None = None) -> FloatArray:
        d = self.data if data is None else data
        t = np.eye(4)
        t[:3, :3] = d.site_xmat[self._site].reshape(3, 3)
        t[:3, 3] = d.site_xpos[self._site]
        return t

    def _mask_self(self) -> None:
        """Stop casting rays that hit the camera's own rigid body closer than the minimum range.

        Such a ray is a hole in every frame: the body geom does not move relative to the
        camera, and anything that could come between them would be closer still. Skipping
        these rays is exact and saves their cost (most of the image for a mount that looks
        over the body's front edge).
        """
        self._cast[:] = True
        z = self.true_depth()
        body = int(self.model.site_bodyid[self._site])
        hit = self.last_geomid >= 0
        own = hit & (self.model.geom_bodyid[np.maximum(self.last_geomid, 0)] == body)
        self._cast = ~(own & (z < MIN_RANGE_M))
        self._own_geomid = self.last_geomid.copy()
        self._own_dist = self._dist.copy()
        if body != 0 and (~self._cast).any():
            log.debug("camera: %d of %d rays always hit the camera body below %.1f m; not cast",
                      int((~self._cast).sum()), len(self._cast), MIN_RANGE_M)

    def true_depth(self, data: mujoco.MjData | None = None) -> FloatArray:
        """Noise-free depth along the optical axis (H·W,), +inf where no geom is hit."""
        d = self.data if data is None else data
        w_t_c = self.world_T_camera(d)
        sel = self._cast
        vec = _rotate(self._dirs[sel], w_t_c[:3, :3])
        n = len(vec)
        gid, dist = self._geomid[:n], self._dist[:n]
        self._cast_rays(w_t_c[:3, 3].copy(), vec, gid, dist, d)
        if n == len(sel):
            self.last_geomid = gid.copy()
            dist_all = dist
        else:
            self.last_geomid = self._own_geomid.copy()
            self.last_geomid[sel] = gid
            dist_all = self._own_dist.copy()
            dist_all[sel] = dist
        return np.where(self.last_geomid >= 0, dist_all * self._cos, np.inf)

    def _cast_rays(self, origin: FloatArray, vec: FloatArray, gid: npt.NDArray[np.int32],
                   dist: FloatArray, data: mujoco.MjData) -> None:
        """mj_multiRay over ``vec`` (N, 3), split into ``ray_threads`` chunks (it releases the GIL)."""
        n = len(vec)
        if self.ray_threads <= 1 or n < 20000:
            mujoco.mj_multiRay(self.model, data, origin, vec.ravel(), None, 1, -1, gid, dist,
                               None, n, MAX_RANGE_M / 0.2)
            return
        bounds = np.linspace(0, n, self.ray_threads + 1).astype(int)

        def part(k: int) -> None:
            a, b = bounds[k], bounds[k + 1]
            mujoco.mj_multiRay(self.model, data, origin, vec[a:b].ravel(), None, 1, -1,
                               gid[a:b], dist[a:b], None, int(b - a), MAX_RANGE_M / 0.2)

        list(_pool(self.ray_threads).map(part, range(self.ray_threads)))

    def capture_snapshot(self) -> PointCloudFrame:
        """Render one frame of the current state without holding the world's lock while the
        rays are cast (see the class doc); safe while a physics thread steps the world."""
        rd = self._render_data
        if rd is None:
            rd = self._render_data = mujoco.MjData(self.model)
        with self._render_lock:
            with self.world.lock:
                rd.qpos[:] = self.data.qpos
                rd.mocap_pos[:] = self.data.mocap_pos
                rd.mocap_quat[:] = self.data.mocap_quat
                stamp = self._now()
                o_t_w = self.robot.odom_T_world() if self.robot is not None else np.eye(4)
            if self._renderer is not None:
                frame = self._renderer.render(rd.qpos, rd.mocap_pos, rd.mocap_quat, stamp, o_t_w)
                self.frames_rendered += 1
                self._latest = frame
                return frame
            rd.time = stamp
            mujoco.mj_kinematics(self.model, rd)
            return self.capture(rd, stamp, o_t_w)

    def capture(self, data: mujoco.MjData | None = None, stamp_s: float | None = None,
                odom_T_world: FloatArray | None = None) -> PointCloudFrame:
        """Render one frame now (sim time) and return it (also kept as the latest).

        By default from the world's own MjData, the current sim time and the robot's odometry;
        ``capture_snapshot`` passes a private copy and the values read with it.
        """
        z_true = self.true_depth(data)
        z = self._flying_pixels(z_true)
        valid = (z >= MIN_RANGE_M) & (z <= MAX_RANGE_M)  # inf (no hit) fails the test
        idx = np.flatnonzero(valid)
        disp = self.f * self.baseline_m / z[idx]
        disp += self.rng.normal(0.0, self.spec.disparity_noise_px, len(idx))
        keep = (disp > 0) & (self.rng.random(len(idx)) >= self.dropout)
        idx, disp = idx[keep], disp[keep]
        valid[:] = False
        valid[idx] = True
        z_noisy = self.f * self.baseline_m / disp
        pts_cam = self._dirs[idx] * (z_noisy / self._cos[idx])[:, None]
        w_t_c = self.world_T_camera(data)
        if odom_T_world is not None:
            o_t_w = odom_T_world
        else:
            o_t_w = self.robot.odom_T_world() if self.robot is not None else np.eye(4)
        o_t_c = o_t_w @ w_t_c
        pts_odom = _rotate(pts_cam, o_t_c[:3, :3]) + o_t_c[:3, 3]
        self.last_valid = valid
        self.frames_rendered += 1
        stamp = self._now() if stamp_s is None else stamp_s
        frame = PointCloudFrame(stamp_s=stamp, points=pts_odom, sensor_pose=o_t_c)
        self._latest = frame
        return frame

    def _flying_pixels(self, z_true: FloatArray) -> FloatArray:
        """Move some pixels at depth discontinuities towards their farther neighbour (in
        disparity space, as a stereo matcher would)."""
        if self.flying_prob <= 0:
            return z_true
        img = z_true.reshape(self.height, self.width)
        src = np.where(np.isfinite(img), img, -np.inf)
        far = np.full_like(img, -np.inf)
        for dst, nb in ((far[:, :-1], src[:, 1:]), (far[:, 1:], src[:, :-1]),
                        (far[:-1, :], src[1:, :]), (far[1:, :], src[:-1, :])):
            np.maximum(dst, nb, out=dst)
        jump = (far - img).ravel()
        edge = np.flatnonzero(np.isfinite(img).ravel() & (jump > np.maximum(0.05, 0.05 * img.ravel())))
        fly = edge[self.rng.random(len(edge)) < self.flying_prob]
        # The matching window straddles the edge: the disparity lands between the two surfaces'
        # disparities. Mixes beyond half way fail the ZED's confidence filter, so α ≤ 0.5.
        alpha = 0.5 * self.rng.random(len(fly))
        near, far_z = z_true[fly], z_true[fly] + jump[fly]
        out = z_true.copy()
        out[fly] = 1.0 / ((1 - alpha) / near + alpha / far_z)
        return out


def _rotate(v: FloatArray, rot: FloatArray) -> FloatArray:
    """Rows of ``v`` (N, 3) rotated by ``rot`` (einsum: several times faster than ``v @ rot.T``)."""
    return np.ascontiguousarray(np.einsum("ij,kj->ik", v, rot))


@functools.lru_cache(maxsize=4)
def _pool(workers: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=workers, thread_name_prefix="zed-rays")
