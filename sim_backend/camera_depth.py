"""True depth images of a MuJoCo world from the camera site: GL depth rendering, or ray casting without GL."""

from __future__ import annotations

import functools
import logging
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Literal, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from hal.camera import CameraSpec
from hal.types import FloatArray
from sim_backend import names

log = logging.getLogger(__name__)

#: "auto" renders with OpenGL (``mujoco.Renderer``) when a context can be made, else casts rays;
#: "gl" and "rays" force one ("gl" fails loudly without GL).
DepthMethod = Literal["auto", "gl", "rays"]
DEPTH_METHODS: tuple[str, ...] = ("auto", "gl", "rays")
#: environment variable that sets the default method (auto | gl | rays) for every sim camera
DEPTH_METHOD_ENV = "PEDIPUSH_CAMERA_DEPTH"

MIN_RANGE_M = 0.3  # ZED 2i minimum depth
MAX_RANGE_M = 20.0  # ZED 2i maximum depth
#: Farthest surface seen at all (GL far plane; rays beyond it count as misses). Beyond the ZED's
#: range a pixel is a hole anyway, but the far side of a depth edge still makes flying pixels and
#: draws noise: far enough that a ground plane is seen out to its horizon, as by the ray caster
#: (reverse-Z float depth keeps ~1e-7 relative precision over the whole range).
FAR_M = 1.0e4
#: GL near plane. Smaller than any distance from the lens to the robot's own geoms (so the body in
#: front of the lens still hides what is behind it), large enough for depth precision (reverse-Z).
NEAR_M = 0.005
#: Geom groups the ZED sees: MuJoCo's visible groups 0–2 (the robot is group 1, the world 0).
#: Groups 3–5 are for helpers a real camera cannot see (collision proxies, markers).
VISIBLE_GEOM_GROUPS: tuple[int, ...] = (0, 1, 2)
#: below this many rays a frame is cast on one thread (the pool's overhead is not worth it)
MIN_RAYS_PER_THREAD_SPLIT = 20000
#: No multisampling in the offscreen buffer: one depth sample at each pixel centre, as a ray, and
#: about 1.5× faster with Mesa's software renderer than MuJoCo's default of 4.
OFFSCREEN_SAMPLES = 0
#: GL depth within this fraction of the far plane is "no surface"
FAR_PLANE_TOLERANCE = 1e-3
#: GL draws a plane geom as a box this thick below its surface (see :meth:`GLDepth._update`)
PLANE_BOX_THICKNESS_M = 1e-3

DepthArray = npt.NDArray[np.float32]
GeomIdArray = npt.NDArray[np.int32]


def focal_px(spec: CameraSpec) -> float:
    """Pinhole focal length (px) from the horizontal field of view."""
    return (spec.resolution[0] / 2) / math.tan(math.radians(spec.hfov_deg) / 2)


def pixel_rays(spec: CameraSpec) -> FloatArray:
    """Per pixel (row-major, H·W × 3) the ray direction scaled to unit depth along the optical
    axis, in the camera site's axes (x forward, y left, z up): (1, −(u−cx)/f, −(v−cy)/f).

    Pixel (u, v) sits at its centre; the image edges are at ±hfov/2, as in a GL frustum.
    """
    w, h = spec.resolution
    f = focal_px(spec)
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    return np.column_stack([np.ones(w * h), -(u.ravel() - (w - 1) / 2) / f, -(v.ravel() - (h - 1) / 2) / f])


def site_pose(model: mujoco.MjModel, data: mujoco.MjData, site: int) -> FloatArray:
    """4×4 world_T_site from ``data``'s kinematics."""
    del model
    t = np.eye(4)
    t[:3, :3] = data.site_xmat[site].reshape(3, 3)
    t[:3, 3] = data.site_xpos[site]
    return t


def geom_group_mask() -> npt.NDArray[np.uint8]:
    """MuJoCo's 6-group mask with :data:`VISIBLE_GEOM_GROUPS` on."""
    mask = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
    mask[list(VISIBLE_GEOM_GROUPS)] = 1
    return mask


class DepthSource(Protocol):
    """Renders the true depth along the optical axis of the camera site's image."""

    method: str

    def depth(self, data: mujoco.MjData, out: DepthArray) -> GeomIdArray | None:
        """Fill ``out`` (H·W,) with depth (m) along the optical axis, 0 where nothing is hit
        (or it is beyond :data:`FAR_M`); return the hit geom per pixel (−1 none) when that
        comes for free, else None."""
        ...

    def geom_ids(self, data: mujoco.MjData) -> GeomIdArray:
        """Hit geom per pixel (H·W,), −1 where none."""
        ...

    def close(self) -> None: ...


class RayDepth:
    """One ``mj_multiRay`` ray per pixel (no GL needed), split over ``threads`` (it releases the GIL).

    Rays that hit the camera's own rigid body closer than :data:`MIN_RANGE_M` in the first
    frame are not cast again (``mask_self``): such a pixel is a hole in every frame (the body
    does not move relative to the camera and anything between them would be closer still).
    """

    method = "rays"

    def __init__(self, model: mujoco.MjModel, spec: CameraSpec, site: int, threads: int = 1) -> None:
        self.model, self.site, self.threads = model, site, max(1, threads)
        rays = pixel_rays(spec)
        self._cos = 1.0 / np.linalg.norm(rays, axis=1)  # depth along the axis = distance · cos
        self._dirs = rays * self._cos[:, None]  # unit rays, camera axes
        n = len(rays)
        self._groups = geom_group_mask()
        self._cast = np.ones(n, dtype=bool)
        self._gid = np.empty(n, dtype=np.int32)
        self._dist = np.empty(n, dtype=np.float64)
        self._fixed: tuple[GeomIdArray, FloatArray] | None = None  # (geom, distance) of uncast rays

    def mask_self(self, data: mujoco.MjData) -> None:
        """Stop casting the rays that hit the camera's own body below the minimum range."""
        self._cast[:] = True
        self._fixed = None
        gid, dist = self._cast_all(data)
        body = int(self.model.site_bodyid[self.site])
        own = (gid >= 0) & (self.model.geom_bodyid[np.maximum(gid, 0)] == body) & (dist * self._cos < MIN_RANGE_M)
        if body != 0 and own.any():
            self._cast = ~own
            self._fixed = (gid.copy(), dist.copy())
            log.debug(
                "camera: %d of %d rays always hit the camera body below %.1f m; not cast",
                int(own.sum()),
                len(own),
                MIN_RANGE_M,
            )

    def _cast_all(self, data: mujoco.MjData) -> tuple[GeomIdArray, FloatArray]:
        w_t_c = site_pose(self.model, data, self.site)
        sel = self._cast
        vec = np.ascontiguousarray(np.einsum("ij,kj->ik", self._dirs[sel], w_t_c[:3, :3]))
        n = len(vec)
        gid, dist = self._gid[:n], self._dist[:n]
        self._cast_rays(w_t_c[:3, 3].copy(), vec, gid, dist, data)
        if self._fixed is None:
            return gid.copy(), dist.copy()
        gid_all, dist_all = self._fixed[0].copy(), self._fixed[1].copy()
        gid_all[sel], dist_all[sel] = gid, dist
        return gid_all, dist_all

    def _cast_rays(
        self, origin: FloatArray, vec: FloatArray, gid: GeomIdArray, dist: FloatArray, data: mujoco.MjData
    ) -> None:
        n = len(vec)
        if self.threads <= 1 or n < MIN_RAYS_PER_THREAD_SPLIT:
            mujoco.mj_multiRay(self.model, data, origin, vec.ravel(), self._groups, 1, -1, gid, dist, None, n, FAR_M)
            return
        bounds = np.linspace(0, n, self.threads + 1).astype(int)

        def part(k: int) -> None:
            a, b = bounds[k], bounds[k + 1]
            mujoco.mj_multiRay(
                self.model,
                data,
                origin,
                vec[a:b].ravel(),
                self._groups,
                1,
                -1,
                gid[a:b],
                dist[a:b],
                None,
                int(b - a),
                FAR_M,
            )

        list(_pool(self.threads).map(part, range(self.threads)))

    def depth(self, data: mujoco.MjData, out: DepthArray) -> GeomIdArray:
        gid, dist = self._cast_all(data)
        np.multiply(dist, self._cos, out=out, casting="same_kind")
        gid[out > FAR_M] = -1  # (mj_multiRay's cutoff only prunes bounding volumes: planes are hit at any range)
        out[gid < 0] = 0.0
        return gid

    def geom_ids(self, data: mujoco.MjData) -> GeomIdArray:
        return self.depth(data, np.empty(len(self._cast), dtype=np.float32))

    def close(self) -> None:
        """Nothing to free (the ray pool is shared and lives with the process)."""


class GLDepth:
    """Depth images from MuJoCo's OpenGL renderer (``mujoco.Renderer``; EGL or OSMesa headless).

    The renderer's fixed cameras cannot sit on a site, so each frame the GL camera is set to the
    site's pose and to the pinhole of :func:`pixel_rays` (vertical field of view from the focal
    length). The z-buffer gives depth along the optical axis, the same quantity the ray caster
    turns its distances into. The model's near/far planes (``vis.map.znear/zfar``, relative to
    ``stat.extent``) are set to :data:`NEAR_M`/:data:`FAR_M`, its offscreen buffer to at least
    the image size and to :data:`OFFSCREEN_SAMPLES` (these apply to every renderer of the model
    made afterwards). Curved geoms are drawn as facets (``vis.quality.numslices``): a cylinder's
    depth is up to ~0.6 % of its radius off the ray caster's exact surface, far below the stereo
    noise. Only :data:`VISIBLE_GEOM_GROUPS` are drawn, no sites, no decorations. Plane geoms are
    drawn as thin boxes with the same top surface (an infinite plane out to :data:`FAR_M`):
    MuJoCo draws a plane as a fine grid of quads, which cost about half of a frame in Mesa.

    A GL context is current in one thread at a time, so each thread that renders gets its own
    renderer (the realtime sim renders in the reader's thread, the lockstep sim in physics).
    """

    method = "gl"

    def __init__(self, model: mujoco.MjModel, spec: CameraSpec, site: int) -> None:
        self.model, self.site = model, site
        self.width, self.height = spec.resolution
        self.f = focal_px(spec)
        extent = float(model.stat.extent)
        model.vis.map.znear = NEAR_M / extent
        model.vis.map.zfar = FAR_M / extent
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), self.width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), self.height)
        model.vis.quality.offsamples = OFFSCREEN_SAMPLES
        self._near = float(np.float32(model.vis.map.znear) * extent)
        self._far = float(np.float32(model.vis.map.zfar) * extent)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = geom_group_mask()
        self._option.sitegroup[:] = 0
        self._option.jointgroup[:] = 0
        self._option.tendongroup[:] = 0
        self._option.actuatorgroup[:] = 0
        self._option.flexgroup[:] = 0
        self._option.skingroup[:] = 0
        self._vcam = mujoco.MjvCamera()
        self._vcam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._local = threading.local()
        self._all: list[Any] = []
        self._lock = threading.Lock()
        self._seg = np.empty((self.height, self.width, 2), dtype=np.int32)
        self._renderer()  # fail here (not at the first frame) when GL is missing

    def _renderer(self) -> Any:
        r = getattr(self._local, "renderer", None)
        if r is None:
            r = mujoco.Renderer(self.model, self.height, self.width)
            for flag in (
                mujoco.mjtRndFlag.mjRND_SHADOW,
                mujoco.mjtRndFlag.mjRND_REFLECTION,
                mujoco.mjtRndFlag.mjRND_SKYBOX,
                mujoco.mjtRndFlag.mjRND_FOG,
                mujoco.mjtRndFlag.mjRND_HAZE,
            ):
                r.scene.flags[flag] = 0
            self._local.renderer = r
            with self._lock:
                self._all.append(r)
        return r

    def _update(self, r: Any, data: mujoco.MjData) -> None:
        r.update_scene(data, self._vcam, self._option)
        rot = data.site_xmat[self.site].reshape(3, 3)
        n = self._near
        half_w, half_h = n * (self.width / 2) / self.f, n * (self.height / 2) / self.f
        for cam in r.scene.camera:  # both stereo eyes (mono rendering averages them)
            cam.pos[:] = data.site_xpos[self.site]
            cam.forward[:] = rot[:, 0]
            cam.up[:] = rot[:, 2]
            cam.frustum_center = 0.0
            cam.frustum_width = half_w
            cam.frustum_bottom, cam.frustum_top = -half_h, half_h
            cam.frustum_near, cam.frustum_far = n, self._far
            cam.orthographic = 0
        scene = r.scene
        for k in range(scene.ngeom):
            g = scene.geoms[k]
            if g.type == mujoco.mjtGeom.mjGEOM_PLANE:
                half = [s if s > 0 else FAR_M for s in g.size[:2]]  # size 0: infinite that way
                normal = g.mat.reshape(3, 3)[:, 2]
                g.type = mujoco.mjtGeom.mjGEOM_BOX
                g.pos[:] = g.pos - normal * (PLANE_BOX_THICKNESS_M / 2)
                g.size[:] = [half[0], half[1], PLANE_BOX_THICKNESS_M / 2]

    def depth(self, data: mujoco.MjData, out: DepthArray) -> GeomIdArray | None:
        r = self._renderer()
        self._update(r, data)
        r.enable_depth_rendering()
        img = out.reshape(self.height, self.width)
        r.render(out=img)
        out[out >= self._far * (1 - FAR_PLANE_TOLERANCE)] = 0.0
        return None

    def geom_ids(self, data: mujoco.MjData) -> GeomIdArray:
        r = self._renderer()
        self._update(r, data)
        r.enable_segmentation_rendering()
        try:
            seg = r.render(out=self._seg)
        finally:
            r.enable_depth_rendering()
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        return ids.astype(np.int32).ravel()

    def close(self) -> None:
        """Free every thread's renderer (a GL context can be freed from any thread)."""
        with self._lock:
            renderers, self._all = self._all, []
        for r in renderers:
            r.close()
        self._local = threading.local()


def default_method() -> str:
    """The method from :data:`DEPTH_METHOD_ENV`, "auto" when unset."""
    value = os.environ.get(DEPTH_METHOD_ENV, "auto").strip().lower() or "auto"
    if value not in DEPTH_METHODS:
        raise ValueError(f"{DEPTH_METHOD_ENV}={value!r}: expected one of {', '.join(DEPTH_METHODS)}")
    return value


_logged: set[str] = set()


def open_depth_source(
    model: mujoco.MjModel, spec: CameraSpec, method: str | None = None, ray_threads: int = 1
) -> DepthSource:
    """A depth source for the camera site of ``model``: GL when ``method`` is "gl" or "auto" and
    a GL context can be made (``MUJOCO_GL=egl`` or ``osmesa``), else rays. Says once per
    process and outcome which is used (INFO)."""
    method = default_method() if method is None else method
    if method not in DEPTH_METHODS:
        raise ValueError(f"camera depth method {method!r}: expected one of {', '.join(DEPTH_METHODS)}")
    site = model.site(names.CAMERA_SITE).id
    if method in ("auto", "gl"):
        try:
            source: DepthSource = GLDepth(model, spec, site)
        except Exception as e:  # any GL start failure (ImportError, RuntimeError, GL errors): logged, rays instead
            if method == "gl":
                raise RuntimeError(
                    f"sim camera: GL depth rendering requested but unavailable "
                    f"(MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}): {e}"
                ) from e
            _say(
                f"rays: {type(e).__name__}: {e}",
                "sim camera: no GL (MUJOCO_GL=%r: %s); casting rays (mj_multiRay, slower)",
                os.environ.get("MUJOCO_GL", ""),
                f"{type(e).__name__}: {e}",
            )
            return RayDepth(model, spec, site, ray_threads)
        _say("gl", "sim camera: depth by GL rendering (MUJOCO_GL=%r)", os.environ.get("MUJOCO_GL", ""))
        return source
    _say("rays-forced", "sim camera: depth by ray casting (mj_multiRay; method 'rays' asked for)")
    return RayDepth(model, spec, site, ray_threads)


def _say(key: str, msg: str, *args: object) -> None:
    if key not in _logged:
        _logged.add(key)
        log.info(msg, *args)


@functools.lru_cache(maxsize=4)
def _pool(workers: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=workers, thread_name_prefix="zed-rays")
